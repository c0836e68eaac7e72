"""Point labels: the side grammar, and the body-part vocabulary of marker sets and skeletons.

A label is read as ``(side, core)``: any ``Subject:`` (or ``mixamorig:``) prefix is dropped, the
side is taken from a prefix or suffix, and the core is what is left, lower case, without
separators. Side forms (any case): ``Right``/``Left`` in front or behind (``RightHand``,
``WristRight``), a separated one-letter token in front, behind or inside (``R_Wrist``, ``R.Wrist``,
``r-wrist``, ``Hand_R``, ``Hand.r``, ``Bip01 R Hand``), a capital letter stuck behind a word
(``RadialStyloidR``, ``HandL``), and a bare one-letter prefix, optionally followed by ``x``
(``RWRA``, ``rwra``, ``RxWrist``). A bare prefix is only believed when the rest
is a core of the vocabulary (``RWRA`` is ``R`` + ``wra``; ``Lower`` is not ``L`` + ``ower``),
so :func:`readings` returns every way a label can be read and the matcher picks the one the
vocabulary knows.

The vocabulary (:data:`WRIST`, :data:`ELBOW`, ...) lists cores, most preferred first; an entry of
several cores is averaged (``("wra", "wrb")``: the midpoint of the two wrist-bar markers).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from functools import lru_cache

_SEPARATORS = re.compile(r"[\s_.\-]+")
_WORD = re.compile(r"^(right|left)(.*)$")
_WORD_END = re.compile(r"^(.*?)(right|left)$")
_SIDES = {"r": "R", "l": "L", "right": "R", "left": "L"}

#: Wrist cores, most preferred first: pairs (averaged) from Plug-in Gait, OpenSim (gait2354/2392,
#: Rajagopal/Hamner/Arnold, arm26), OpenCap/AddBiomechanics and its augmenter, IRSST and others;
#: then single markers; then skeleton joints that sit at the wrist.
WRIST: tuple[tuple[str, ...], ...] = (
    ("wra", "wrb"),
    ("wristrad", "wristulna"),
    ("wristrad", "wristuln"),
    ("wristmed", "wristlat"),
    ("wristradius", "wristulna"),
    ("wristradial", "wristulnar"),
    ("faradius", "faulna"),
    ("lwriststudy", "mwriststudy"),
    ("owr", "iwr"),
    ("wrr", "wru"),
    ("stylr", "stylu"),
    ("wristout", "wristin"),
    ("radiusstyloid", "ulnastyloid"),
    ("radialstyloid", "ulnarstyloid"),
    ("rsp", "usp"),
    ("wri",),
    ("wr",),
    ("wjc",),
    ("wra",),
    ("wrb",),
    ("wrist",),
    ("wristjc",),
    ("wristrad",),
    ("wristradius",),
    ("wristulna",),
    ("wristuln",),
    ("wristmed",),
    ("wristlat",),
    ("faradius",),
    ("faulna",),
    ("lwriststudy",),
    ("mwriststudy",),
    ("owr",),
    ("iwr",),
    ("wrr",),
    ("wru",),
    ("stylr",),
    ("stylu",),
    ("radiusstyloid",),
    ("ulnastyloid",),
    ("radialstyloid",),
    ("ulnarstyloid",),
    ("wristout",),
    ("wristin",),
    ("hand",),
)

#: Cores of a point beyond the wrist: finger and hand markers, hand joints.
HAND: tuple[tuple[str, ...], ...] = (
    ("fin",),
    ("handout", "handin"),
    ("mcp2", "mcp5"),
    ("hle",),
    ("hand",),
    ("handtip",),
    ("hnd",),
    ("fingerbase",),
    ("fingers",),
    ("middle1",),
    ("handmiddle1",),
    ("handindex1",),
    ("index1",),
    ("mh2", "mh5"),
    ("mcp3",),
    ("knuckle",),
    ("index",),
    ("handout",),
)

#: Elbow cores: lateral/medial pairs, single markers, joints.
ELBOW: tuple[tuple[str, ...], ...] = (
    ("lel", "mel"),
    ("epicl", "epicm"),
    ("lateralepicondyle", "medialepicondyle"),
    ("elbowlat", "elbowmed"),
    ("elbow", "melbow"),
    ("lelbowstudy", "melbowstudy"),
    ("lelbstudy", "melbstudy"),
    ("humlat", "hummed"),
    ("elb",),
    ("elbow",),
    ("lel",),
    ("elbowlat",),
    ("humerusepicondyle",),
    ("lateralepicondyle",),
    ("lelbowstudy",),
    ("lelbstudy",),
    ("epl",),
    ("elbowout",),
    ("epicl",),
    ("forearm",),
    ("lowerarm",),
    ("radius",),
    ("farm",),
)

#: Shoulder cores: acromion markers and the upper-arm joint (which sits at the shoulder).
SHOULDER: tuple[tuple[str, ...], ...] = (
    ("sho",),
    ("shoulder",),
    ("acromion",),
    ("acromium",),
    ("acr",),
    ("sha",),
    ("shoulderstudy",),
    ("acromionstudy",),
    ("gh",),
    ("shouldertop",),
    ("acrotip",),
    ("acro",),
    ("arm",),
    ("upperarm",),
    ("humerus",),
    ("uparm",),
    ("shoulderjc",),
    ("uarm",),
)

#: Skeleton joints that are the collar (the clavicle), not the shoulder: skipped for shoulders
#: where an upper-arm joint exists.
COLLAR: tuple[str, ...] = ("shoulder", "collar", "clavicle", "clav")

#: Torso cores (no side): neck and upper thorax, lower thorax, head, pelvis.
NECK: tuple[tuple[str, ...], ...] = (
    ("c7",),
    ("clav",),
    ("neck",),
    ("neck1",),
    ("c7study",),
    ("vc7",),
    ("upperneck",),
    ("spine3",),
    ("t1",),
    ("spineshoulder",),
)
CHEST: tuple[tuple[str, ...], ...] = (
    ("strn",),
    ("sternum",),
    ("t10",),
    ("t8",),
    ("xiphoid",),
    ("ster",),
    ("xiph",),
    ("chest",),
    ("spine2",),
    ("spine1",),
    ("spine",),
    ("thorax",),
    ("upperback",),
    ("t8jc",),
    ("l5",),
    ("lowerback",),
    ("spinemid",),
    ("ab",),
)
HEAD: tuple[tuple[str, ...], ...] = (
    ("head",),
    ("tophead",),
    ("headtop",),
    ("headfront",),
    ("headend",),
    ("head1",),
)
PELVIS: tuple[tuple[str, ...], ...] = (
    ("asi",),
    ("asis",),
    ("psi",),
    ("psis",),
    ("sacr",),
    ("vsacral",),
    ("sacral",),
    ("s2",),
    ("hips",),
    ("hip",),
    ("pelvis",),
    ("root",),
    ("reference",),
    ("spinebase",),
)


def bare(label: str) -> str:
    """The label without any ``Subject:`` prefix, stripped."""
    return label.rsplit(":", 1)[-1].strip()


def _core(text: str) -> str:
    return _SEPARATORS.sub("", text).lower()


def readings(label: str) -> list[tuple[str | None, str]]:
    """Every ``(side, core)`` reading of a label; side ``"R"``, ``"L"`` or None (no side).

    The no-side reading (the whole core) always comes last, so that a sided reading wins where
    both are in the vocabulary.
    """
    return list(_readings(label))


@lru_cache(maxsize=4096)
def _readings(label: str) -> tuple[tuple[str | None, str], ...]:
    """:func:`readings`, kept: the captures of a collection share their marker set, so most
    labels of an ingest were read before (about 100 per Plug-in Gait file)."""
    text = bare(label)
    head = _SEPARATORS.split(text, maxsplit=1)
    if len(head) == 2 and len(head[0]) == 1 and head[0].lower() not in _SIDES and head[1]:
        text = head[1]  # a rig prefix such as QTM's "x_RWristOut"
    low = text.lower()
    out: list[tuple[str | None, str]] = []
    tokens = [t for t in _SEPARATORS.split(low) if t]
    if len(tokens) >= 2:
        if tokens[0] in _SIDES:
            out.append((_SIDES[tokens[0]], "".join(tokens[1:])))
        if tokens[-1] in _SIDES:
            out.append((_SIDES[tokens[-1]], "".join(tokens[:-1])))
        for k in range(1, len(tokens) - 1):  # "Bip01 R Hand"
            if tokens[k] in ("r", "l"):
                out.append((_SIDES[tokens[k]], "".join(tokens[k + 1 :])))
    core = _core(text)
    match = _WORD.match(core)
    if match and match[2]:
        out.append((_SIDES[match[1]], match[2]))
    match = _WORD_END.match(core)
    if match and match[1]:
        out.append((_SIDES[match[2]], match[1]))
    if len(text) >= 3 and text[-1] in "RL" and text[-2].islower():  # "RadialStyloidR"
        out.append((_SIDES[text[-1].lower()], _core(text[:-1])))
    if len(core) >= 2 and core[0] in "rl":
        out.append((_SIDES[core[0]], core[1:]))
        if len(core) >= 3 and core[1] == "x":  # "RxWrist"
            out.append((_SIDES[core[0]], core[2:]))
    out.append((None, core))
    return tuple(out)


@lru_cache(maxsize=4096)
def side_of(label: str) -> str | None:
    """The side a label names explicitly, else None: a word (``RightArm``, ``WristRight``), a
    separated letter (``R_Wrist``, ``Hand.L``, ``Bip01 R Hand``) or a capital letter before a
    capitalised word (``RShoulder``, ``RxWrist``). A bare prefix like ``RWRA`` is not counted:
    without a vocabulary it cannot be told from a word that starts with R or L."""
    text = bare(label)
    tokens = [t for t in _SEPARATORS.split(text.lower()) if t]
    if len(tokens) >= 2:
        for token in (tokens[0], tokens[-1], *tokens[1:-1]):
            if token in _SIDES:
                return _SIDES[token]
    core = _core(text)
    for pattern, group in ((_WORD, 1), (_WORD_END, 2)):
        found = pattern.match(core)
        if found and len(found[0]) > len(found[group]):
            return _SIDES[found[group]]
    if len(text) >= 3 and text[-1] in "RL" and text[-2].islower():
        return _SIDES[text[-1].lower()]
    rest = text[2:] if text[1:2] == "x" else text[1:]
    if text[:1] in ("R", "L") and len(rest) >= 2 and rest[0].isupper() and rest[1].islower():
        return _SIDES[text[0].lower()]
    return None


def other(side: str) -> str:
    """The other side: ``"L"`` for ``"R"`` and back."""
    return "L" if side == "R" else "R"


def index_cores(labels: Sequence[str]) -> dict[tuple[str | None, str], list[int]]:
    """Point indices by ``(side, core)`` reading, in label order (a label can have several)."""
    out: dict[tuple[str | None, str], list[int]] = {}
    for i, label in enumerate(labels):
        for key in _readings(label):
            out.setdefault(key, []).append(i)
    return out


def match(
    labels: Sequence[str],
    vocabulary: Sequence[tuple[str, ...]],
    side: str | None,
    *,
    index: dict[tuple[str | None, str], list[int]] | None = None,
    exclude: frozenset[str] = frozenset(),
) -> tuple[tuple[int, ...], tuple[str, ...]] | None:
    """The first vocabulary entry whose every core is present on ``side``.

    Args:
        labels: the capture's labels.
        vocabulary: entries of cores, most preferred first.
        side: ``"R"``, ``"L"``, or None for the side-less torso points.
        index: :func:`index_cores` of ``labels``, if already computed.
        exclude: cores not to use (e.g. the collar joint for shoulders).

    Returns:
        ``(indices, cores)`` of the matched points (one per core; the first subject's), or None.
    """
    index = index_cores(labels) if index is None else index
    prefix = _subject_prefix(labels)
    for entry in vocabulary:
        if any(c in exclude for c in entry):
            continue
        found = []
        for c in entry:
            hits = index.get((side, c))
            if not hits:
                break
            same = [i for i in hits if _prefix(labels[i]) == prefix] if prefix else hits
            found.append(min(same or hits))
        else:
            return tuple(found), entry
    return None


def _prefix(label: str) -> str:
    return label.rsplit(":", 1)[0] if ":" in label else ""


def _subject_prefix(labels: Sequence[str]) -> str:
    """The first subject prefix in label order ("" when labels have none)."""
    if ":" not in "".join(labels):
        return ""  # the usual case, found without a Python loop over the labels
    for label in labels:
        if ":" in label:
            return _prefix(label)
    return ""
