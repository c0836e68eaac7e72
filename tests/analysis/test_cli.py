"""``mdb analyze`` on a tiny store holding one ellipse."""

from __future__ import annotations

import json
import subprocess
import sys

import jsonschema
import pytest

from mdb.cli import main
from mdb.datasets import ellipse
from mdb.ingest import IngestOptions, ingest
from mdb.store import Store
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    folder = tmp_path_factory.mktemp("analyze")
    t, X = ellipse(450)
    rows = "\n".join(
        f"{ti:.4f},{x * 1000:.5f},{y * 1000:.5f},0" for ti, (x, y) in zip(t, X, strict=True)
    )
    csv = folder / "loop.csv"
    csv.write_text("time,W_x,W_y,W_z\n" + rows + "\n")
    path = folder / "mdb.sqlite"
    with Store(path) as store:
        summary = ingest(store, [csv], IngestOptions(workers=1))
        assert not summary.failed, summary.failed
    return path


def test_default_prints_a_table(runner, db):
    result = runner.invoke(main, ["--db", str(db), "analyze", "loop"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0] == "loop: 450 frames at 100 Hz"
    assert [ln.split()[0] for ln in lines[2:5]] == ["0.65", "0.75", "0.85"]
    assert lines[5].split()[:2] == ["beta", "0.333"]


def test_json_matches_the_schema(runner, db):
    result = runner.invoke(
        main, ["--db", str(db), "analyze", "loop", "--json", "--rates", "0.7,0.85"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    schema = json.loads((ROOT / "schemas" / "analyze.schema.json").read_text())
    jsonschema.validate(data, schema)
    assert [r["rate"] for r in data["rates"]] == [0.7, 0.85]
    assert [r["targets"] for r in data["rates"]] == [135, 68]
    assert data["beta"]["exponent"] == pytest.approx(1 / 3, abs=2e-3)
    assert data["gamma"]["rate"] == 0.85
    assert data["rates"][1]["correlation"]["r"] > 0.8


@pytest.mark.parametrize("change", ["missing key", "extra key"])
def test_schema_rejects_a_wrong_document(db, runner, change):
    result = runner.invoke(main, ["--db", str(db), "analyze", "loop", "--json", "--rates", "0.85"])
    data = json.loads(result.output)
    if change == "missing key":
        del data["rates"][0]["correlation"]
    else:
        data["beta"]["rate"] = 0.85
    schema = json.loads((ROOT / "schemas" / "analyze.schema.json").read_text())
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, schema)


def test_plot_writes_a_png(runner, db, tmp_path):
    out = tmp_path / "fig.png"
    result = runner.invoke(
        main, ["--db", str(db), "analyze", "loop", "--rates", "0.85", "--plot", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert result.output.splitlines()[-1] == f"  figure {out}"


def test_unknown_clip_is_one_line_exit_1(runner, db):
    result = runner.invoke(main, ["--db", str(db), "analyze", "lop"])
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == ["Error: no clip 'lop'; did you mean loop?"]


@pytest.mark.parametrize(
    ("rates", "message"),
    [
        ("1.5", "compression rates must be in [0, 1); got 1.5"),
        ("0.5,-0.1", "compression rates must be in [0, 1); got -0.1"),
        ("abc", "'abc' is not a comma-separated list of numbers"),
        ("0.5,,0.6", "is not a comma-separated list of numbers"),
        ("0.5,0.5", "'0.5,0.5' repeats a rate"),
    ],
)
def test_bad_rates_are_a_usage_error(runner, db, rates, message):
    result = runner.invoke(main, ["--db", str(db), "analyze", "loop", "--rates", rates])
    assert result.exit_code == 2
    assert "Invalid value for '--rates'" in result.output
    assert message in result.output


def test_help(runner):
    result = runner.invoke(main, ["analyze", "--help"])
    assert result.exit_code == 0
    assert "--rates" in result.output and "--plot" in result.output


def test_module_imports_nothing_heavy():
    code = (
        "import sys; import mdb.cli.analyze; "
        "print(','.join(m for m in ('scipy', 'matplotlib', 'numba') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
