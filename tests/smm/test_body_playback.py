"""Body-frame clips play at about the person's size, relative to the arm's shoulder."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from mdb.compose import compose_items
from mdb.ingest import IngestOptions, ingest
from mdb.smm.player import clip_tracks, play_clip
from mdb.store import Store
from mdb.targets import path_at

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "captures"


@pytest.fixture(scope="module")
def body_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("captures")
    for name in ("pig_motion.c3d", "131_01.bvh", "131_03.bvh"):
        shutil.copy(EXAMPLES / name, folder)
    db = folder / "db.sqlite"
    with Store(db) as store:
        ingest(store, [folder], IngestOptions(workers=1))
    return db


def test_a_body_frame_clip_plays_at_its_real_size(body_db: Path, cache_dir: Path) -> None:
    with Store(body_db) as store:
        assert store.clip("pig_motion").frame == "body"
        (track,) = clip_tracks(store, "pig_motion", both=False)
        assert track.shoulder is not None and not track.shoulder.any()  # the origin
        result = play_clip(store, "pig_motion", cache_dir=cache_dir)
    (arm,) = result.arms
    assert arm.retargeting.kind == "shoulder"
    assert 0.7 <= arm.retargeting.scale <= 1.4  # about the person's size, not a 0.15 m ball
    assert arm.unreachable_fraction == 0.0
    # in the arm's space the wrist stays an arm's length from the shoulder at most
    reach = np.linalg.norm(arm.desired - np.array([0.0, -0.19, 1.4]), axis=1)
    assert reach.max() < 0.57 and np.ptp(arm.desired, axis=0).max() > 0.1
    assert arm.rms / arm.retargeting.scale < 5e-3  # at the capture's size


def test_body_frame_pieces_join_as_postures(body_db: Path) -> None:
    with Store(body_db) as store:
        whole = compose_items(store, ["131_01", "131_03"], cut=0.0)
        comp = compose_items(store, ["131_01", "131_03"])
        a, b = store.targets_of("131_01"), store.targets_of("131_03")
    assert comp.placement == whole.placement == "body"
    (uncut,) = whole.joins
    # nothing is translated: the gap is the change of posture between the two clips
    assert uncut.gap_after == pytest.approx(uncut.gap_before)
    uncut_gap = float(np.linalg.norm(b.coords[0, :3] - a.coords[-1, :3]))
    assert uncut.gap_before == pytest.approx(uncut_gap, abs=1e-9)
    assert uncut.gap_before < 1.0  # about an arm's length at most, not metres across a room
    assert uncut.trim_before == uncut.trim_after == 0.0
    # by default the join leaves 131_01 and enters 131_03 where the arm postures are close
    (join,) = comp.joins
    assert uncut_gap > 0.5 and join.gap_whole == pytest.approx(uncut_gap)
    assert join.gap_before < 0.5 and join.gap_after == pytest.approx(join.gap_before)
    assert 0 < join.trim_before <= 2.0 and 0 < join.trim_after <= 2.0
    end = path_at(a.times, a.coords[:, :3], np.array([a.end - join.trim_before]))[0]
    start = path_at(b.times, b.coords[:, :3], np.array([b.start + join.trim_after]))[0]
    assert join.gap_before == pytest.approx(float(np.linalg.norm(start - end)), abs=1e-9)
    assert comp.spans[1][1] == pytest.approx(
        a.end - a.start + b.end - b.start - join.trim_before - join.trim_after
    )
    for j in (join, uncut):
        assert j.velocity_jump_after < j.clip_dv_p99


def test_a_body_frame_composition_plays_at_real_size(body_db: Path, cache_dir: Path) -> None:
    from mdb.compose.figure import play_composition

    with Store(body_db) as store:
        comp = compose_items(store, ["pig_motion", "pig_motion"])
    assert comp.placement == "body"
    (arm,) = play_composition(comp, cache_dir=cache_dir).arms
    assert arm.retargeting.kind == "shoulder" and 0.7 <= arm.retargeting.scale <= 1.4
    assert arm.unreachable_fraction == 0.0
