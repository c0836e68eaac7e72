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


FAST = ["--resamples", "20"]


def test_default_prints_a_table(runner, db):
    result = runner.invoke(main, ["--db", str(db), "analyze", "loop", *FAST])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0] == "loop: 450 frames at 100 Hz"
    assert lines[1].startswith("  intervals: 95%, moving-block bootstrap (20 resamples, seed 0")
    assert lines[2].split()[:2] == ["beta", "0.333"]
    heads = [ln.split(":")[0] for ln in lines if ln.startswith("rate ")]
    assert heads == ["rate 0.65", "rate 0.75", "rate 0.85"]
    assert sum(ln.startswith("  time ") for ln in lines) == 3
    assert sum(ln.startswith("  length ") for ln in lines) == 3
    warnings = [ln for ln in lines if ln.startswith("  warning: ")]
    assert len(warnings) == 1 and "1 / (1 - 0.75) = 4 samples" in warnings[0]


def _json(runner, db, *args):
    result = runner.invoke(main, ["--db", str(db), "analyze", "loop", "--json", *FAST, *args])
    assert result.exit_code == 0, result.output
    return json.loads(result.output)


SCHEMA = json.loads((ROOT / "schemas" / "analyze.schema.json").read_text())


def test_json_matches_the_schema(runner, db):
    data = _json(runner, db, "--rates", "0.7,0.85")
    jsonschema.validate(data, SCHEMA)
    assert [r["rate"] for r in data["rates"]] == [0.7, 0.85]
    assert [r["targets"] for r in data["rates"]] == [135, 68]
    assert data["beta"]["exponent"] == pytest.approx(1 / 3, abs=2e-3)
    assert data["uncertainty"]["method"] == "moving-block bootstrap, percentile interval"
    assert data["uncertainty"]["resamples"] == 20
    top = data["rates"][1]["readings"]
    assert set(top) == {"time", "length"}
    assert top["time"]["unit"] == "targets per second"
    assert top["length"]["unit"] == "targets per metre"
    assert top["time"]["curvature"]["pearson"]["value"] > 0.8
    assert abs(top["time"]["control"]["curvature"]["pearson"]["value"]) < 0.5
    assert set(top["time"]["control"]) == {
        "density_cv",
        "curvature",
        "acceleration",
        "alpha",
        "gamma",
    }
    # evenly timed targets: flat per time but for the rounding of the gaps
    assert top["time"]["control"]["density_cv"] < 0.01 < top["time"]["density_cv"]
    assert top["time"]["gamma_definition"].startswith("1/D_s = segment duration")
    assert top["length"]["gamma_definition"].startswith("1/D_s = chord length")


def test_every_option_reaches_the_json(runner, db):
    data = _json(
        runner,
        db,
        "--rates",
        "0.85",
        "--density",
        "spacing",
        "--density",
        "at-targets",
        "--curvature",
        "smoothed",
        "--corr",
        "loglog",
        "--window",
        "0.15",
        "--trim-still",
        "0",
        "--bandwidth",
        "1.5",
        "--seed",
        "7",
    )
    jsonschema.validate(data, SCHEMA)
    s = data["settings"]
    assert s["readings"] == ["spacing", "at-targets"]
    assert (s["curvature"], s["correlations"]) == ("smoothed", ["loglog"])
    assert (s["window_s"], s["mask_speed"], s["bandwidth_spacings"]) == (0.15, 0.0, 1.5)
    assert data["uncertainty"]["seed"] == 7
    at = data["rates"][0]["readings"]["at-targets"]
    assert set(at["curvature"]) == {"loglog"}
    assert at["curvature"]["loglog"]["n"] <= data["rates"][0]["targets"]


def test_the_cli_offers_the_library_choices():
    from mdb.analysis import CORRELATIONS, CURVATURE_FORMS, READINGS
    from mdb.cli import analyze

    assert analyze._READINGS == READINGS
    assert analyze._CURVATURE == CURVATURE_FORMS
    assert analyze._CORRELATIONS == CORRELATIONS


@pytest.mark.parametrize("change", ["missing key", "extra key"])
def test_schema_rejects_a_wrong_document(db, runner, change):
    data = _json(runner, db, "--rates", "0.85")
    if change == "missing key":
        del data["rates"][0]["readings"]["time"]["control"]["alpha"]
    else:
        data["rates"][0]["readings"]["length"]["control"]["unit"] = "targets per metre"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, SCHEMA)


def test_plot_writes_a_png(runner, db, tmp_path):
    out = tmp_path / "fig.png"
    result = runner.invoke(
        main, ["--db", str(db), "analyze", "loop", "--rates", "0.85", *FAST, "--plot", str(out)]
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


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--density", "area"], "Invalid value for '--density'"),
        (["--corr", "kendall"], "Invalid value for '--corr'"),
        (["--curvature", "median"], "Invalid value for '--curvature'"),
        (["--window", "0"], "Invalid value for '--window'"),
        (["--trim-still", "1"], "Invalid value for '--trim-still'"),
        (["--resamples", "-1"], "Invalid value for '--resamples'"),
    ],
)
def test_bad_options_are_a_usage_error(runner, db, args, message):
    result = runner.invoke(main, ["--db", str(db), "analyze", "loop", *args])
    assert result.exit_code == 2
    assert message in result.output


def test_help(runner):
    result = runner.invoke(main, ["analyze", "--help"])
    assert result.exit_code == 0
    for option in ("--rates", "--plot", "--density", "--curvature", "--corr", "--trim-still"):
        assert option in result.output


def test_module_imports_nothing_heavy():
    code = (
        "import sys; import mdb.cli.analyze; "
        "print(','.join(m for m in ('scipy', 'matplotlib', 'numba') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
