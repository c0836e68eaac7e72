"""Where the arm and the torso are in a capture: :func:`find_landmarks`.

For one side, the points of the wrist, the hand beyond it, the elbow, both shoulders and the
torso (neck/upper thorax, lower thorax, head, pelvis), each found first **by convention** (the
labels, read with the side grammar and vocabulary of :mod:`mdb.capture.labels`) and, for
skeletons, **by the hierarchy** (:mod:`mdb.capture.skeleton`) where no label matches. Each
landmark says how it was found, e.g. ``"convention: RWRA+RWRB"`` or ``"skeleton: chain
Chest>RightCollar>RightShoulder>RightElbow>RightWrist"``.

Rules worth knowing:

* Several points of one entry are averaged (``RWRA+RWRB``: the wrist-bar midpoint). An entry
  whose points are never all present together (a marker labelled but not recorded) is passed
  over for the next one (``RWRA`` alone).
* With several subjects (``Derrick:RWRA``, ``Other:RWRA``), the first subject in label order.
* Skeleton shoulders are the upper-arm joint (``RightArm``, ``rhumerus``), not the collar
  (Mixamo's ``RightShoulder`` is a clavicle); a label ``RightShoulder`` counts as the shoulder
  only where the side has no upper-arm joint (CMU BVH names the gleno-humeral joint so).
* A wrist with no side in its label (``STYLr+STYLu``, ``wrist``) is taken as the right wrist
  when no label names a left one (a one-arm marker set), and the ``how`` says so.
* Pelvis markers of both sides are averaged (``RASI+LASI``), so are head markers.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from mdb.capture import labels as vocab
from mdb.capture.base import Capture
from mdb.capture.skeleton import SkeletonArm, find_arm
from mdb.errors import InvalidInputError

_SKELETON_SHOULDER: tuple[tuple[str, ...], ...] = (
    ("arm",),
    ("upperarm",),
    ("humerus",),
    ("uparm",),
    ("shoulder",),
)
_SKELETON_ELBOW: tuple[tuple[str, ...], ...] = (
    ("forearm",),
    ("lowerarm",),
    ("elbow",),
    ("radius",),
    ("elb",),
)
#: The landmark names of :class:`Landmarks`, in order.
LANDMARKS = (
    "wrist",
    "hand",
    "elbow",
    "shoulder",
    "other_shoulder",
    "neck",
    "chest",
    "head",
    "pelvis",
)
_PAIRED_PELVIS = ("asi", "asis", "psi", "psis", "asisstudy", "psisstudy", "hip", "hipjc")
_PAIRED_HEAD = ("fhd", "bhd", "head", "ear")


@dataclass(frozen=True)
class Landmark:
    """One body point of a capture.

    Attributes:
        indices: the capture points averaged for it; ``()`` when it was not found.
        labels: their labels.
        how: ``"convention: <labels>"``, ``"skeleton: <what>"``, or ``""`` when not found.
    """

    indices: tuple[int, ...] = ()
    labels: tuple[str, ...] = ()
    how: str = ""

    def __bool__(self) -> bool:
        return bool(self.indices)

    @property
    def name(self) -> str:
        """The labels joined with ``+`` (a midpoint's name), ``""`` when not found."""
        return "+".join(self.labels)


@dataclass(frozen=True)
class Landmarks:
    """The arm of one side and the torso of a capture (see :func:`find_landmarks`).

    Attributes:
        side: ``"R"`` or ``"L"``.
        wrist: the wrist (marker pair midpoint, single marker, or joint).
        hand: a point beyond the wrist (finger/hand marker, hand joint), if any.
        elbow: the same-side elbow.
        shoulder: the same-side shoulder (acromion marker, upper-arm joint).
        other_shoulder: the other side's shoulder.
        neck: upper thorax and neck: ``C7``, ``CLAV``, a neck joint.
        chest: lower thorax and spine: ``STRN``, ``T10``, ``Sternum``, a spine/chest joint.
        head: head markers (both sides averaged) or the head joint.
        pelvis: pelvis markers (``RASI+LASI``, ``SACR``...) or the root joint.
        considered: the wrist conventions tried, as labels on this side (for messages).
    """

    side: str
    wrist: Landmark
    hand: Landmark
    elbow: Landmark
    shoulder: Landmark
    other_shoulder: Landmark
    neck: Landmark
    chest: Landmark
    head: Landmark
    pelvis: Landmark
    considered: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """``{landmark: {"points": [...], "how": ...}}`` for the found ones (JSON output)."""
        out: dict[str, dict[str, Any]] = {}
        for key in LANDMARKS:
            mark = getattr(self, key)
            if mark:
                out[key] = {"points": list(mark.labels), "how": mark.how}
        return out


def _mark(capture: Capture, indices: Sequence[int], how: str) -> Landmark:
    labels = tuple(capture.labels[i] for i in indices)
    return Landmark(tuple(indices), labels, how.replace("{}", "+".join(labels)))


def _by_convention(
    capture: Capture,
    index: dict[tuple[str | None, str], list[int]],
    vocabulary: Sequence[tuple[str, ...]],
    side: str | None,
    *,
    avoid: Sequence[int] = (),
) -> Landmark:
    entries = list(vocabulary)
    while entries:
        found = vocab.match(capture.labels, entries, side, index=index)
        if found is None:
            return Landmark()
        indices, entry = found
        seen = ~capture.gaps[:, list(indices)].any(axis=1)
        if not set(indices) & set(avoid) and (seen.any() or capture.n_frames == 0):
            return _mark(capture, indices, "convention: {}")
        entries = entries[entries.index(entry) + 1 :]  # used, or never seen: the next one
    return Landmark()


def _both_sides(
    capture: Capture, index: dict[tuple[str | None, str], list[int]], cores: Sequence[str]
) -> Landmark:
    for core in cores:
        found = [index[(s, core)][0] for s in ("R", "L") if index.get((s, core))]
        if not found:  # a side letter stuck behind: "ASISr", "ASISl"
            found = [index[(None, core + s)][0] for s in "rl" if index.get((None, core + s))]
        if found:
            return _mark(capture, found, "convention: {}")
    return Landmark()


def _chain_text(capture: Capture, arm: SkeletonArm, upto: int) -> str:
    chain = list(arm.chain)
    stop = chain.index(upto) + 1 if upto in chain else len(chain)
    spine = [arm.spine[0]] if arm.spine else []
    return "skeleton: chain " + ">".join(capture.labels[j] for j in spine + chain[:stop])


def _skeleton_mark(capture: Capture, arm: SkeletonArm | None, point: int, what: str) -> Landmark:
    if arm is None or point < 0:
        return Landmark()
    how = _chain_text(capture, arm, point) if what == "chain" else f"skeleton: {what}"
    return _mark(capture, [point], how)


#: The wrist conventions an error message lists, spelled as real right-side labels.
CONSIDERED: tuple[str, ...] = (
    "RWRA+RWRB",
    "R.Wrist.Rad+R.Wrist.Ulna",
    "R.Wrist.Med+R.Wrist.Lat",
    "RFAradius+RFAulna",
    "R_wrist_radius+R_wrist_ulna",
    "r_lwrist_study+r_mwrist_study",
    "ROWR+RIWR",
    "RWRR+RWRU",
    "STYLr+STYLu",
    "r_radius_styloid",
    "RWRI",
    "RWR",
    "RWrist",
    "RightWrist",
    "WristRight",
    "RxWrist",
    "Hand_R",
    "RightHand",
)


def considered_wrists(side: str) -> tuple[str, ...]:
    """:data:`CONSIDERED` spelled for ``side``."""
    if side == "R":
        return CONSIDERED
    swap = {"Right": "Left", "R": "L", "r": "l"}
    out = []
    for text in CONSIDERED:
        for a, b in swap.items():
            if text.startswith(a) and (a != "R" or not text.startswith("Right")):
                text = b + text[len(a) :]
                break
        text = text.replace("+R", "+L").replace("+r_", "+l_").replace("Right", "Left")
        text = text.replace("_R", "_L")
        out.append(text)
    return tuple(out)


def closest_labels(capture: Capture, side: str, n: int = 3) -> list[str]:
    """The capture labels most like a wrist of ``side`` (difflib), for error messages."""
    return list(_closest_labels(tuple(capture.labels), side, n))


@lru_cache(maxsize=256)
def _closest_labels(labels: tuple[str, ...], side: str, n: int) -> tuple[str, ...]:
    """:func:`closest_labels`, kept per marker set: the files of a collection that have no
    wrist mostly share one."""
    names = {vocab.bare(label).lower(): label for label in labels}
    probes = ["rwra", "rwrist", "rightwrist", "r_wrist", "righthand"]
    if side == "L":
        probes = ["lwra", "lwrist", "leftwrist", "l_wrist", "lefthand"]
    scores: dict[str, float] = {}
    matcher = difflib.SequenceMatcher(None)
    for low, label in names.items():
        matcher.set_seq2(low)  # difflib indexes the second sequence: once per label
        score = 0.0
        for p in probes:
            matcher.set_seq1(p)
            # the quick ratios bound ratio() from above: a probe under 0.5 there cannot
            # give a score this function returns, so ratio() is only computed for the rest
            if matcher.real_quick_ratio() >= 0.5 and matcher.quick_ratio() >= 0.5:
                score = max(score, matcher.ratio())
        scores[label] = score
    ranked = sorted(scores, key=lambda k: -scores[k])
    return tuple(k for k in ranked[:n] if scores[k] >= 0.5)


def find_landmarks(capture: Capture, side: str) -> Landmarks:
    """Find the arm of ``side`` and the torso in ``capture`` (module docstring for the rules).

    Args:
        capture: any capture; skeleton captures (``capture.parents`` set) also get the
            hierarchy fallback.
        side: ``"R"`` or ``"L"``.

    Returns:
        The :class:`Landmarks`; a landmark not found has empty ``indices`` (it is falsy).
        Positions of a landmark: ``capture.positions[:, mark.indices].mean(axis=1)``,
        ``(n_frames, 3)`` metres, NaN where any of its points is missing.

    Raises:
        InvalidInputError: ``side`` is not "R" or "L".
    """
    if side not in ("R", "L"):
        raise InvalidInputError(f"side must be 'R' or 'L', not {side!r}")
    index = vocab.index_cores(capture.labels)
    skeleton = capture.parents is not None
    arm = find_arm(capture, side) if skeleton else None

    wrist = _by_convention(capture, index, vocab.WRIST, side)
    arm_side: str | None = side  # the side the arm's labels carry (None: a one-arm set)
    if not wrist and side == "R" and not vocab.match(capture.labels, vocab.WRIST, "L", index=index):
        loose = _by_convention(capture, index, vocab.WRIST[:-1], None)
        if loose:
            wrist = Landmark(
                loose.indices, loose.labels, loose.how + " (no side in the labels: the right)"
            )
            arm_side = None
    if not wrist and arm is not None:
        wrist = _skeleton_mark(capture, arm, arm.wrist, "chain")

    hand = _by_convention(capture, index, vocab.HAND, arm_side, avoid=wrist.indices)
    if not hand and skeleton and len(wrist.indices) == 1:
        child = _hand_child(capture, wrist.indices[0])
        if child >= 0:
            hand = _mark(capture, [child], f"skeleton: child of {wrist.labels[0]}")

    elbow = _by_convention(
        capture, index, _SKELETON_ELBOW + vocab.ELBOW if skeleton else vocab.ELBOW, arm_side
    )
    if not elbow and arm is not None:
        elbow = _skeleton_mark(capture, arm, arm.elbow, "chain")

    def shoulder_of(s: str, found_arm: SkeletonArm | None) -> Landmark:
        words = _SKELETON_SHOULDER + vocab.SHOULDER if skeleton else vocab.SHOULDER
        mark = _by_convention(capture, index, words, s)
        if not mark and found_arm is not None:
            mark = _skeleton_mark(capture, found_arm, found_arm.shoulder, "chain")
        return mark

    shoulder = shoulder_of(side, arm)
    if not shoulder and arm_side is None:
        shoulder = _by_convention(capture, index, vocab.SHOULDER, None)
    other = vocab.other(side)
    other_shoulder = shoulder_of(other, find_arm(capture, other) if skeleton else None)

    neck, chest, head, pelvis = _torso(capture, index, arm)
    return Landmarks(
        side=side,
        wrist=wrist,
        hand=hand,
        elbow=elbow,
        shoulder=shoulder,
        other_shoulder=other_shoulder,
        neck=neck,
        chest=chest,
        head=head,
        pelvis=pelvis,
        considered=considered_wrists(side),
    )


def _torso(
    capture: Capture,
    index: dict[tuple[str | None, str], list[int]],
    arm: SkeletonArm | None,
) -> tuple[Landmark, Landmark, Landmark, Landmark]:
    """The neck, chest, head and pelvis: by convention, then (skeletons) by the hierarchy."""
    skeleton = capture.parents is not None
    neck = _by_convention(capture, index, vocab.NECK, None)
    if not neck and arm is not None and arm.neck >= 0:
        neck = _skeleton_mark(capture, arm, arm.neck, "the branch beside the arms")
    chest = _by_convention(capture, index, vocab.CHEST, None)
    if not chest and arm is not None and arm.spine:
        chest = _skeleton_mark(capture, arm, arm.spine[0], "the arm's attachment")
    head = _by_convention(capture, index, vocab.HEAD, None) or _both_sides(
        capture, index, _PAIRED_HEAD
    )
    if not head and arm is not None and arm.head >= 0:
        head = _skeleton_mark(capture, arm, arm.head, "the end of the branch beside the arms")
    if skeleton:  # the root joint, or a side-less pelvis joint, before the hip joints
        pelvis = _by_convention(capture, index, vocab.PELVIS[8:], None)
    else:
        pelvis = _by_convention(capture, index, vocab.PELVIS[:4], None) or _both_sides(
            capture, index, _PAIRED_PELVIS
        )
        pelvis = pelvis or _by_convention(capture, index, vocab.PELVIS[4:], None)
    if not pelvis and capture.parents is not None:
        roots = [i for i, p in enumerate(capture.parents) if p < 0]
        if roots:
            pelvis = _mark(capture, roots[:1], "skeleton: root joint")
    return neck, chest, head, pelvis


def _hand_child(capture: Capture, wrist: int) -> int:
    """The child of a wrist joint that leads furthest (the hand or the middle of the fingers);
    -1 when the wrist is a leaf. Coinciding children are skipped for their own children."""
    parents = capture.parents
    if parents is None:
        return -1
    kids = [i for i, p in enumerate(parents) if p == wrist]
    if not kids:
        return -1
    sizes = {k: sum(1 for i in range(len(parents)) if _under(parents, i, k)) for k in kids}
    return max(kids, key=lambda k: sizes[k])


def _under(parents: tuple[int, ...], i: int, top: int) -> bool:
    steps = 0
    while i >= 0 and steps <= len(parents):
        if i == top:
            return True
        i = parents[i]
        steps += 1
    return False
