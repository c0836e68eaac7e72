"""Every lab's files: the side grammar and wrist conventions, the skeleton fallback, the torso
landmarks, and the readers of ASF/AMC, Vicon Nexus CSV, Motive CSV, Qualisys TSV and MVNX."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mdb.capture import extract_tracks, find_landmarks, read_capture
from mdb.capture.base import Capture
from mdb.capture.labels import readings, side_of
from mdb.capture.registry import reader_for
from mdb.errors import CaptureError, TrackError

DATA = Path(__file__).resolve().parents[1] / "data"


def _capture(
    labels: list[str],
    *,
    parents: tuple[int, ...] | None = None,
    rest: np.ndarray | None = None,
    n: int = 40,
) -> Capture:
    t = np.arange(n) / 100.0
    if rest is None:
        rest = np.arange(len(labels) * 3, dtype=float).reshape(-1, 3) * 0.01
    pos = (
        rest[None, :, :]
        + 0.01 * np.sin(t)[:, None, None] * np.arange(1, len(labels) + 1)[None, :, None]
    )
    return Capture(
        name="lab",
        path=Path("lab.trc"),
        format="trc",
        rate=100.0,
        times=t,
        labels=tuple(labels),
        positions=pos,
        gaps=np.zeros((n, len(labels)), dtype=bool),
        units="m",
        parents=parents,
    )


# -- side grammar and wrist conventions -----------------------------------------------------


@pytest.mark.parametrize(
    ("label", "side"),
    [
        ("RightHand", "R"),
        ("WristRight", "R"),
        ("R_Wrist", "R"),
        ("r_radius_styloid", "R"),
        ("R.Wrist.Med", "R"),
        ("Hand_R", "R"),
        ("hand.l", "L"),
        ("Bip01 L Hand", "L"),
        ("RShoulder", "R"),
        ("RxWrist", "R"),
        ("Subject:LeftArm", "L"),
        ("RWRA", None),  # a bare letter needs the vocabulary to be believed
        ("Lower", None),
        ("Hips", None),
    ],
)
def test_side_of(label: str, side: str | None) -> None:
    assert side_of(label) == side


def test_readings_believe_a_bare_letter_only_as_one_reading() -> None:
    assert ("R", "wra") in readings("Derrick:RWRA")
    assert ("R", "wrist") in readings("RxWrist")
    assert ("R", "wriststudy") not in readings("r_lwrist_study")
    assert ("R", "lwriststudy") in readings("r_lwrist_study")
    assert ("R", "wristout") in readings("x_RWristOut")  # QTM's rig prefix


@pytest.mark.parametrize(
    ("labels", "expected"),
    [
        (["LWRA", "RWRA", "RWRB", "RWRI"], "RWRA+RWRB"),
        (["R.Wrist.Med", "L.Wrist.Med", "R.Wrist.Lat"], "R.Wrist.Med+R.Wrist.Lat"),
        (["LFAradius", "RFAradius", "RFAulna"], "RFAradius+RFAulna"),
        (["R_wrist_radius", "R_wrist_ulna", "L_wrist_ulna"], "R_wrist_radius+R_wrist_ulna"),
        (["r_lwrist_study", "r_mwrist_study", "l_lwrist_study"], "r_lwrist_study+r_mwrist_study"),
        (["ROWR", "RIWR", "LOWR"], "ROWR+RIWR"),
        (["RWRR", "RWRU"], "RWRR+RWRU"),
        (["RxWrist", "LxWrist"], "RxWrist"),
        (["S:STYLr", "S:STYLu", "S:EPICl"], "S:STYLr+S:STYLu"),
        (["r_acromion", "r_radius_styloid"], "r_radius_styloid"),
        (["Hips", "Hand_R", "Hand_L"], "Hand_R"),
        (["mixamorig:Hips", "mixamorig:RightHand"], "mixamorig:RightHand"),
        (["WristLeft", "WristRight", "HandRight"], "WristRight"),
        (["Pelvis", "RightForeArm", "RightHand"], "RightHand"),
        (["x_RWristOut", "x_RWristIn", "x_RHandOut"], "x_RWristOut+x_RWristIn"),
        (["rwra", "rwrb"], "rwra+rwrb"),
        (["Derrick:RWRA", "Derrick:RWRB", "Other:RWRA", "Other:RWRB"], "Derrick:RWRA+Derrick:RWRB"),
    ],
)
def test_wrist_conventions(labels: list[str], expected: str) -> None:
    marks = find_landmarks(_capture(labels), "R")
    assert marks.wrist.name == expected
    assert marks.wrist.how.startswith("convention: ")
    (track,) = extract_tracks(_capture(labels))
    assert track.points == (expected,) and track.found == marks.wrist.how


def test_plug_in_gait_landmarks() -> None:
    labels = ["LFHD", "RFHD", "C7", "T10", "CLAV", "STRN", "RSHO", "LSHO", "RELB", "RWRA"]
    labels += ["RWRB", "RFIN", "LASI", "RASI", "LPSI", "RPSI", "LWRA", "LWRB", "LELB"]
    cap = _capture(labels)
    right = find_landmarks(cap, "R")
    assert right.wrist.labels == ("RWRA", "RWRB") and right.hand.labels == ("RFIN",)
    assert right.elbow.labels == ("RELB",) and right.shoulder.labels == ("RSHO",)
    assert right.other_shoulder.labels == ("LSHO",)
    assert right.neck.labels == ("C7",) and right.chest.labels == ("STRN",)
    assert right.head.labels == ("RFHD", "LFHD") and right.pelvis.labels == ("RASI", "LASI")
    left = find_landmarks(cap, "L")
    assert left.wrist.labels == ("LWRA", "LWRB") and left.other_shoulder.labels == ("RSHO",)
    assert not left.hand  # no LFIN
    assert set(right.as_dict()) == {
        "wrist",
        "hand",
        "elbow",
        "shoulder",
        "other_shoulder",
        "neck",
        "chest",
        "head",
        "pelvis",
    }
    np.testing.assert_allclose(
        cap.positions[:, list(right.wrist.indices)].mean(axis=1),
        extract_tracks(cap)[0].samples,
    )


def test_opensim_and_one_arm_sets() -> None:
    gait = _capture(["R.ASIS", "L.ASIS", "Sternum", "R.Acromium", "L.Acromium", "R.Elbow"])
    gait = _capture([*gait.labels, "R.Wrist.Med", "R.Wrist.Lat", "Top.Head"])
    marks = find_landmarks(gait, "R")
    assert marks.shoulder.labels == ("R.Acromium",) and marks.chest.labels == ("Sternum",)
    assert marks.head.labels == ("Top.Head",) and marks.pelvis.labels == ("R.ASIS", "L.ASIS")
    irsst = _capture(["S:ASISr", "S:ASISl", "S:ACRO_tip", "S:EPICl", "S:EPICm", "S:STYLr"])
    irsst = _capture([*irsst.labels, "S:STYLu", "S:INDEX", "S:T10"])
    marks = find_landmarks(irsst, "R")
    assert "no side in the labels" in marks.wrist.how
    assert marks.elbow.labels == ("S:EPICl", "S:EPICm") and marks.hand.labels == ("S:INDEX",)
    assert marks.shoulder.labels == ("S:ACRO_tip",)
    assert marks.pelvis.labels == ("S:ASISr", "S:ASISl")
    assert not find_landmarks(irsst, "L").wrist  # a one-arm set is the right arm only


def _odd_skeleton() -> tuple[list[str], tuple[int, ...], np.ndarray]:
    """A skeleton whose joint names no convention knows: pelvis, spine, head, and for each
    side a leg from the pelvis and an arm (collar, upper arm, forearm, hand, finger) from the
    chest, in metres, z up, facing +x (right is -y)."""
    labels = ["P0", "S1", "S2", "H3", "H3_End"]
    parents = [-1, 0, 1, 2, 3]
    rest = [[0, 0, 1.0], [0, 0, 1.2], [0, 0, 1.45], [0, 0, 1.6], [0, 0, 1.75]]
    for side, y in (("R", -1.0), ("L", 1.0)):
        base = len(labels)
        labels += [f"{side}_j{k}" for k in range(5)]
        parents += [2, base, base + 1, base + 2, base + 3]
        rest += [
            [0, 0.05 * y, 1.42],
            [0, 0.2 * y, 1.42],
            [0, 0.2 * y, 1.12],
            [0, 0.2 * y, 0.87],
            [0, 0.2 * y, 0.79],
        ]
        leg = len(labels)
        labels += [f"{side}_k{k}" for k in range(3)]
        parents += [0, leg, leg + 1]
        rest += [[0, 0.1 * y, 0.95], [0, 0.1 * y, 0.5], [0, 0.1 * y, 0.05]]
    return labels, tuple(parents), np.array(rest, dtype=float)


def test_skeleton_chain_when_names_do_not_match() -> None:
    labels, parents, rest = _odd_skeleton()
    cap = _capture(labels, parents=parents, rest=rest)
    marks = find_landmarks(cap, "R")
    assert marks.wrist.labels == ("R_j3",)
    assert marks.wrist.how == "skeleton: chain S2>R_j0>R_j1>R_j2>R_j3"
    assert marks.elbow.labels == ("R_j2",) and marks.shoulder.labels == ("R_j1",)
    assert marks.hand.labels == ("R_j4",) and marks.other_shoulder.labels == ("L_j1",)
    assert marks.chest.labels == ("S2",) and marks.neck.labels == ("H3",)
    assert marks.pelvis.labels == ("P0",)
    (track,) = extract_tracks(cap)
    assert track.points == ("R_j3",) and track.found.startswith("skeleton: chain")


def test_no_wrist_lists_conventions_and_closest_labels() -> None:
    cap = _capture(["RWRX", "RWirst", "LKNE", "LANK"])
    with pytest.raises(TrackError) as info:
        extract_tracks(cap)
    text = str(info.value)
    assert text.startswith("no right wrist in lab.trc (tried RWRA+RWRB, R.Wrist.Rad+R.Wrist.Ulna")
    assert "closest labels: RWirst" in text and "\n" not in text
    labels, parents, rest = _odd_skeleton()
    legs = [i for i, lab in enumerate(labels) if "_j" not in lab]
    cap = _capture(
        [labels[i] for i in legs],
        parents=tuple(legs.index(parents[i]) if parents[i] >= 0 else -1 for i in legs),
        rest=rest[legs],
    )
    with pytest.raises(TrackError, match="no arm chain of that side in the hierarchy"):
        extract_tracks(cap)


# -- ASF/AMC ------------------------------------------------------------------------------------


def test_cmu_asf_amc() -> None:
    cap = read_capture(DATA / "asf" / "02_01.amc")
    assert cap.format == "asf" and cap.units == "cmu" and cap.rate == 120.0
    assert cap.n_frames == 40 and cap.parents is not None and len(cap.parents) == cap.n_points
    assert any("120 Hz assumed" in n for n in cap.notes)
    marks = find_landmarks(cap, "R")
    assert marks.wrist.labels == ("rwrist",) and marks.elbow.labels == ("rradius",)
    assert marks.shoulder.labels == ("rhumerus",) and marks.pelvis.labels == ("root",)
    pos = cap.positions
    height = np.median(pos[:, :, 1].max(axis=1) - pos[:, :, 1].min(axis=1))  # CMU: y up
    assert 1.3 < height < 1.9
    elbow, shoulder = cap.labels.index("rradius"), marks.shoulder.indices[0]
    upper = np.linalg.norm(pos[:, elbow] - pos[:, shoulder], axis=1)
    assert np.allclose(upper, upper[0]) and 0.2 < upper[0] < 0.4  # a rigid bone
    wrist = pos[:, marks.wrist.indices[0]]
    assert np.all(wrist[:, 1] < pos[:, marks.shoulder.indices[0], 1])  # a walk: hands hang


def test_amc_finds_its_asf_by_cmu_naming(tmp_path: Path) -> None:
    (tmp_path / "07.asf").write_bytes((DATA / "asf" / "02.asf").read_bytes())
    (tmp_path / "other.asf").write_bytes((DATA / "asf" / "02.asf").read_bytes())
    (tmp_path / "07_12.amc").write_bytes((DATA / "asf" / "02_01.amc").read_bytes())
    assert any("skeleton 07.asf" in n for n in read_capture(tmp_path / "07_12.amc").notes)
    (tmp_path / "lone").mkdir()
    (tmp_path / "lone" / "x_1.amc").write_bytes((DATA / "asf" / "02_01.amc").read_bytes())
    with pytest.raises(CaptureError, match=r"x_1.amc: no ASF skeleton beside it"):
        read_capture(tmp_path / "lone" / "x_1.amc")


# -- Vicon Nexus CSV ----------------------------------------------------------------------------


def test_vicon_nexus_csv_real_export() -> None:
    path = DATA / "vicon" / "pyomeca_markers.csv"
    assert reader_for(path, str(path)).name == "vicon-csv"
    cap = read_capture(path)
    assert cap.format == "vicon-csv" and cap.units == "mm" and cap.rate == 100.0
    assert cap.n_frames == 30 and cap.labels[0] == "boite:gauche_ext"
    assert cap.positions[0, 0, 0] == pytest.approx(0.0441628)
    (track,) = extract_tracks(cap)
    assert track.points == ("Daphnee:STYLr+Daphnee:STYLu",)


def test_vicon_csv_with_devices_first_and_gaps(tmp_path: Path) -> None:
    path = tmp_path / "trial.csv"
    path.write_text(
        "Devices\n1000\n,,Force Plate 1 - Force,,\nFrame,Sub Frame,Fx,Fy,Fz\n,,N,N,N\n"
        "1,0,0,0,0\n\n"
        "Trajectories\n100\n,,Sam:RWRA,,,Sam:RWRB,,,Sam:LWRA,,\n"
        "Frame,Sub Frame,X,Y,Z,X,Y,Z,X,Y,Z\n,,m,m,m,m,m,m,m,m,m\n"
        "1,0,1,2,3,1,2,5,0,0,0\n2,0,1,2,3,,,,0,0,0\n3,0,1,2,3,1,2,5,0,0,0\n"
    )
    cap = read_capture(path)
    assert cap.labels == ("Sam:RWRA", "Sam:RWRB", "Sam:LWRA") and cap.units == "m"
    assert cap.gaps[1, 1] and not cap.gaps[1, 0]
    (track,) = extract_tracks(cap)
    np.testing.assert_allclose(track.samples[:, 2], [4, 4, 4])
    bad = tmp_path / "devices.csv"
    bad.write_text("Devices\n1000\n,,FP,,\nFrame,Sub Frame,Fx,Fy,Fz\n,,N,N,N\n1,0,0,0,0\n")
    with pytest.raises(CaptureError, match=r"devices.csv: Vicon CSV has no Trajectories section"):
        read_capture(bad)


# -- OptiTrack Motive CSV -----------------------------------------------------------------------

MOTIVE = (
    "Format Version,1.23,Take Name,serve,Take Notes,,Capture Frame Rate,120.000000,"
    "Export Frame Rate,120.000000,Capture Start Time,2024-01-01 10.00.00.000 AM,"
    "Total Frames in Take,3,Total Exported Frames,3,Rotation Type,Quaternion,"
    "Length Units,Meters,Coordinate Space,Global\n"
    "\n"
    ",,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone,Bone Marker,Bone Marker,"
    "Bone Marker,Marker,Marker,Marker\n"
    ",,Skel:RHand,Skel:RHand,Skel:RHand,Skel:RHand,Skel:RHand,Skel:RHand,Skel:RHand,"
    "Skel:RFArm,Skel:RFArm,Skel:RFArm,Skel:RFArm,Skel:RFArm,Skel:RWristOut,Skel:RWristOut,"
    "Skel:RWristOut,Skel:RWristIn,Skel:RWristIn,Skel:RWristIn\n"
    ",,1,1,1,1,1,1,1,2,2,2,2,2,3,3,3,4,4,4\n"
    ",,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Rotation,Rotation,"
    "Rotation,Rotation,Position,Position,Position,Position,Position,Position,Position\n"
    "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,X,Y,Z,W,X,X,Y,Z,X,Y,Z\n"
    "0,0.000000,0,0,0,1,0.5,1.0,0.1,0,0,0,1,0.4,9,9,9,0.6,1.1,0.2\n"
    "1,0.008333,0,0,0,1,0.5,1.0,0.1,0,0,0,1,0.4,9,9,9,,,\n"
    "2,0.016667,0,0,0,1,0.5,1.0,0.1,0,0,0,1,0.4,9,9,9,0.6,1.1,0.2\n"
)


def test_motive_csv(tmp_path: Path) -> None:
    path = tmp_path / "take.csv"
    path.write_text(MOTIVE)
    assert reader_for(path, str(path)).name == "motive-csv"
    cap = read_capture(path)
    assert cap.format == "motive-csv" and cap.units == "m" and cap.rate == 120.0
    # Bone Marker columns (expected positions) are left out; the forearm bone's X alone is
    # no point
    assert cap.labels == ("Skel:RHand", "Skel:RWristIn")
    assert cap.gaps[1, 1] and "Motive CSV format 1.23" in cap.notes
    assert find_landmarks(cap, "R").wrist.labels == ("Skel:RWristIn",)
    plain = tmp_path / "plain.csv"
    plain.write_text("time,RWR_x,RWR_y,RWR_z\n0,1,2,3\n0.01,1,2,3\n")
    assert reader_for(plain, str(plain)).name == "csv"


# -- Qualisys TSV -------------------------------------------------------------------------------


def _qtm(tmp_path: Path, *, columns: bool) -> Path:
    head = (
        "NO_OF_FRAMES\t3\nNO_OF_CAMERAS\t8\nNO_OF_MARKERS\t3\nFREQUENCY\t200\nNO_OF_ANALOG\t0\n"
        "ANALOG_FREQUENCY\t0\nDESCRIPTION\t--\nTIME_STAMP\t2022-06-02, 15:49:44.620\t25975.4\n"
        "DATA_INCLUDED\t3D\nMARKER_NAMES\tx_RWristOut\tx_RWristIn\tx_RShoulderTop\n"
        "TRAJECTORY_TYPES\tMeasured\tMeasured\tMeasured\n"
    )
    rows = [
        "1\t0.00000\t100.0\t200.0\t1000.0\t120.0\t200.0\t1000.0\t100.0\t250.0\t1400.0",
        "2\t0.00500\t100.0\t200.0\t1000.0\t0.000\t0.000\t0.000\t100.0\t250.0\t1400.0",
        "3\t0.01000\t100.0\t200.0\t1000.0\t120.0\t200.0\t1000.0\t100.0\t250.0\t1400.0",
    ]
    if columns:
        names = ["x_RWristOut", "x_RWristIn", "x_RShoulderTop"]
        head += "Frame\tTime\t" + "\t".join(f"{n} {a}" for n in names for a in "XYZ") + "\n"
    path = tmp_path / ("cols.tsv" if columns else "old.tsv")
    path.write_text(head + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("columns", [True, False])
def test_qualisys_tsv(tmp_path: Path, columns: bool) -> None:
    cap = read_capture(_qtm(tmp_path, columns=columns))
    assert cap.format == "qualisys" and cap.rate == 200.0 and cap.units == "mm"
    assert cap.labels == ("x_RWristOut", "x_RWristIn", "x_RShoulderTop")
    assert cap.gaps[1, 1] and not cap.gaps[1, 0]  # QTM writes 0 0 0 for a missing marker
    assert cap.positions[0, 2, 2] == pytest.approx(1.4)
    marks = find_landmarks(cap, "R")
    assert marks.wrist.labels == ("x_RWristOut", "x_RWristIn")
    assert marks.shoulder.labels == ("x_RShoulderTop",)


def test_qualisys_6dof_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "body_6D.tsv"
    path.write_text("NO_OF_FRAMES\t1\nFREQUENCY\t100\nDATA_INCLUDED\t6D\nBODY_NAMES\tbat\n1\t2\n")
    with pytest.raises(CaptureError, match=r"body_6D.tsv: not a Qualisys 3D TSV export \(6D\)"):
        read_capture(path)


# -- Xsens MVNX ---------------------------------------------------------------------------------

_SEGMENTS = ["Pelvis", "T8", "Neck", "Head", "RightShoulder", "RightUpperArm", "RightForeArm"]
_SEGMENTS += ["RightHand", "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand"]
_LINKS = [(0, 1), (1, 2), (2, 3), (1, 4), (4, 5), (5, 6), (6, 7), (1, 8), (8, 9), (9, 10)]
_LINKS += [(10, 11)]


def _mvnx(path: Path, frames: int = 4) -> Path:
    """An MVNX laid out as MVN 2018 writes it (calibration frames first, then normal ones)."""
    segs = "".join(
        f'<segment label="{s}" id="{i + 1}"><points><point label="j{s}"><pos_b>0 0 0</pos_b>'
        "</point></points></segment>"
        for i, s in enumerate(_SEGMENTS)
    )
    joints = "".join(
        f'<joint label="j{a}{b}"><connector1>{_SEGMENTS[a]}/jX</connector1>'
        f"<connector2>{_SEGMENTS[b]}/jX</connector2></joint>"
        for a, b in _LINKS
    )
    rest = np.array([[0, 0, 1.0], [0, 0, 1.3], [0, 0, 1.5], [0, 0, 1.6]] + [[0, 0, 0]] * 8)
    rest[4:8] = [[0, -0.05, 1.45], [0, -0.2, 1.45], [0, -0.2, 1.15], [0, -0.2, 0.9]]
    rest[8:12] = rest[4:8] * [1, -1, 1]
    body = ""
    for kind in ("identity", "tpose"):
        body += f'<frame time="0" type="{kind}"><position>{" 0" * 36}</position></frame>'
    for k in range(frames):
        p = rest + [0.01 * k, 0, 0]
        text = " ".join(f"{v:.6f}" for v in p.ravel())
        body += (
            f'<frame time="{round(k * 1000 / 60)}" index="{k}" type="normal">'
            f"<orientation>{' 1 0 0 0' * 12}</orientation><position>{text}</position></frame>"
        )
    path.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<mvnx xmlns="http://www.xsens.com/mvn/mvnx" version="4"><mvn version="2019.0.0"/>'
        f'<subject label="s" frameRate="60" segmentCount="12"><segments>{segs}</segments>'
        f'<sensors></sensors><joints>{joints}</joints><frames segmentCount="12">{body}'
        "</frames></subject></mvnx>\n"
    )
    return path


def test_mvnx(tmp_path: Path) -> None:
    cap = read_capture(_mvnx(tmp_path / "take.mvnx"))
    assert cap.format == "mvnx" and cap.rate == 60.0 and cap.units == "m"
    assert cap.n_frames == 4 and cap.labels == tuple(_SEGMENTS)
    assert cap.parents is not None and cap.parents[7] == 6 and cap.parents[0] == -1
    np.testing.assert_allclose(cap.times, [0, 0.017, 0.033, 0.05])
    marks = find_landmarks(cap, "R")
    assert marks.wrist.labels == ("RightHand",) and marks.shoulder.labels == ("RightUpperArm",)
    assert marks.elbow.labels == ("RightForeArm",) and marks.pelvis.labels == ("Pelvis",)
    np.testing.assert_allclose(cap.positions[3, 7], [0.03, -0.2, 0.9])


def test_mvnx_refuses_entities_and_bad_xml(tmp_path: Path) -> None:
    bomb = tmp_path / "bomb.mvnx"
    bomb.write_text('<?xml version="1.0"?><!DOCTYPE m [<!ENTITY a "aaaa">]><mvnx>&a;</mvnx>')
    with pytest.raises(CaptureError, match=r"bomb.mvnx: MVNX declares XML entities"):
        read_capture(bomb)
    broken = tmp_path / "broken.mvnx"
    broken.write_text("<mvnx><subject")
    with pytest.raises(CaptureError, match=r"broken.mvnx: is not well-formed MVNX XML"):
        read_capture(broken)


def test_unreadable_formats_say_why(tmp_path: Path) -> None:
    fbx = tmp_path / "take.fbx"
    fbx.write_bytes(b"Kaydara FBX Binary  \x00")
    with pytest.raises(CaptureError, match=r"take.fbx: FBX needs Autodesk's proprietary"):
        read_capture(fbx)


def test_a_wrist_labelled_but_never_recorded() -> None:
    cap = _capture(["RWRA", "RWRB", "RSHO"])
    gaps = cap.gaps.copy()
    gaps[:, 1] = True
    pos = cap.positions.copy()
    pos[:, 1] = np.nan
    cap = Capture(**{**cap.__dict__, "gaps": gaps, "positions": pos})
    assert find_landmarks(cap, "R").wrist.labels == ("RWRA",)  # the pair is never whole
    gaps[:, 0] = True
    pos[:, 0] = np.nan
    cap = Capture(**{**cap.__dict__, "gaps": gaps, "positions": pos})
    with pytest.raises(TrackError, match="RWRA\\+RWRB is labelled but never recorded"):
        extract_tracks(cap)


def test_find_landmarks_side_is_checked() -> None:
    from mdb.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="side must be 'R' or 'L'"):
        find_landmarks(_capture(["RWRA"]), "right")


@pytest.mark.parametrize(
    ("labels", "expected"),
    [
        (  # Kinect v2
            ["SpineBase", "SpineMid", "SpineShoulder", "Head", "ShoulderRight", "ElbowRight"]
            + ["WristRight", "HandRight", "HandTipRight", "ShoulderLeft"],
            {
                "wrist": ("WristRight",),
                "hand": ("HandRight",),
                "elbow": ("ElbowRight",),
                "shoulder": ("ShoulderRight",),
                "other_shoulder": ("ShoulderLeft",),
                "neck": ("SpineShoulder",),
                "chest": ("SpineMid",),
                "head": ("Head",),
                "pelvis": ("SpineBase",),
            },
        ),
        (  # Motive skeleton bones
            ["S:Hip", "S:Ab", "S:Chest", "S:Neck", "S:Head", "S:RShoulder", "S:RUArm"]
            + ["S:RFArm", "S:RHand", "S:LUArm"],
            {
                "wrist": ("S:RHand",),
                "elbow": ("S:RFArm",),
                "shoulder": ("S:RShoulder",),
                "other_shoulder": ("S:LUArm",),
                "neck": ("S:Neck",),
                "chest": ("S:Chest",),
                "head": ("S:Head",),
                "pelvis": ("S:Hip",),
            },
        ),
        (  # OpenCap / AddBiomechanics
            ["r.ASIS_study", "L.ASIS_study", "C7_study", "r_shoulder_study", "L_shoulder_study"]
            + ["r_lelbow_study", "r_melbow_study", "r_lwrist_study", "r_mwrist_study"],
            {
                "wrist": ("r_lwrist_study", "r_mwrist_study"),
                "elbow": ("r_lelbow_study", "r_melbow_study"),
                "shoulder": ("r_shoulder_study",),
                "other_shoulder": ("L_shoulder_study",),
                "neck": ("C7_study",),
                "pelvis": ("r.ASIS_study", "L.ASIS_study"),
            },
        ),
    ],
)
def test_marker_sets_give_every_landmark(labels: list[str], expected: dict) -> None:
    marks = find_landmarks(_capture(labels), "R")
    assert {k: tuple(v["points"]) for k, v in marks.as_dict().items()} == expected


@pytest.mark.parametrize(
    ("file", "wrist", "elbow", "shoulder"),
    [
        ("bvh11-cmu131/131_01.bvh", "RightWrist", "RightElbow", "RightShoulder"),
        (
            "bvh-python/test_freebvh.bvh",
            "mixamorig:RightHand",
            "mixamorig:RightForeArm",
            "mixamorig:RightArm",
        ),
        ("PyMO/AV_8Walk_Meredith_HVHA_Rep1.bvh", "RightHand", "RightForeArm", "RightArm"),
    ],
)
def test_chain_on_real_skeletons_with_names_hidden(
    corpus: Path, file: str, wrist: str, elbow: str, shoulder: str
) -> None:
    """Real BVH skeletons whose joint names are replaced by opaque ones that keep only the
    side: the hierarchy finds the same shoulder, elbow and wrist the names give."""
    cap = read_capture(corpus / file)
    hidden = []
    for k, label in enumerate(cap.labels):
        side = side_of(label)
        hidden.append(f"{side}_q{k}" if side else f"q{k}")
    opaque = Capture(**{**cap.__dict__, "labels": tuple(hidden)})
    marks = find_landmarks(opaque, "R")
    assert marks.wrist.how.startswith("skeleton: chain")
    assert cap.labels[marks.wrist.indices[0]] == wrist
    assert cap.labels[marks.elbow.indices[0]] == elbow
    assert cap.labels[marks.shoulder.indices[0]] == shoulder
