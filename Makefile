# mdb: `make demo` runs the main job on the bundled samples, `make test` runs the whole suite.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | cksum | cut -d' ' -f1)

.PHONY: install test lint typecheck pytest demo serve bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	rm -f $(VENV)/.installed-*
	touch $@

install: $(STAMP)

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: install
	$(BIN)/mypy mdb scripts tests

pytest: install
	$(BIN)/pytest -q

test: lint typecheck pytest

DEMO_DB := mdb.sqlite

demo: install
	rm -f $(DEMO_DB) $(DEMO_DB)-wal $(DEMO_DB)-shm $(DEMO_DB).*.faiss $(DEMO_DB).*.faiss.json
	$(BIN)/mdb --db $(DEMO_DB) ingest examples/captures
	$(BIN)/mdb --db $(DEMO_DB) ls
	mkdir -p demo-out
	$(BIN)/mdb --db $(DEMO_DB) show tennis_serve --plot demo-out/tennis_serve-fig2.png
	$(BIN)/mdb --db $(DEMO_DB) query --like 131_01 -k 3
	$(BIN)/mdb --db $(DEMO_DB) query --like 131_03:2-4 -k 3
	$(BIN)/mdb --db $(DEMO_DB) play 131_03 --one-arm --render demo-out/131_03.mp4
	$(BIN)/mdb --db $(DEMO_DB) compose 131_01 like:131_01 tennis_serve:1-5 \
	    --out demo-out/composed.c3d --plot demo-out/composed.png --render demo-out/composed.mp4

# After `make demo`: look at the demo database in a browser (http://127.0.0.1:8765/clips).
serve: install
	$(BIN)/mdb --db $(DEMO_DB) serve

# Every benchmark (scripts/bench_*.py), each rewriting its section of docs/; slow (tens of
# minutes on 2 cores). The evaluations (scripts/eval_*.py, reproduce_paper.py) run the same way.
BENCHMARKS := $(sort $(wildcard scripts/bench_*.py))

bench: install
	set -e; for b in $(BENCHMARKS); do echo "== $$b"; $(BIN)/python $$b; done

clean:
	rm -rf $(VENV) .mypy_cache .ruff_cache .pytest_cache .hypothesis
