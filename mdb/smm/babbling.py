"""Motor babbling: random postures and small joint displacements, and the wrist's response.

The arm is placed at a random posture ``q`` drawn uniformly over its position joints' ranges
(the whole reachable workspace: a real arm motion played at its real size goes anywhere the
arm reaches, not only near the chest), displaced by a small random ``dq``, and the wrist's
displacement ``dx`` is sensed. Postures and displacements involve the arm's position joints
only (the others stay at rest). The set is cached as an ``.npz`` keyed by the model's hash,
the side, the seed and the size, so playback does not wait for it.
"""

from __future__ import annotations

import logging
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError
from mdb.smm.model import Arm

if TYPE_CHECKING:
    import mujoco

log = logging.getLogger(__name__)

#: Standard deviation of a babbling joint displacement, radians.
STEP = 0.03
#: The babbling algorithm's version, part of the cache key (v3: postures over the whole joint
#: ranges, no longer only those whose wrist lies near the workspace ball).
VERSION = "v3"


@dataclass(frozen=True, eq=False)
class Samples:
    """Sensory-motor samples of one arm (m position joints).

    Attributes:
        q: ``(N, m)`` float64 postures, radians.
        dq: ``(N, m)`` float64 joint displacements, radians.
        dx: ``(N, 3)`` float64 wrist displacements, metres.
        x: ``(N, 3)`` float64 wrist positions at ``q``, metres.
    """

    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    dx: NDArray[np.float64]
    x: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.q.shape[0])


def default_cache_dir() -> Path:
    """``$MDB_CACHE/smm``, else ``$XDG_CACHE_HOME/mdb/smm``, else ``~/.cache/mdb/smm``."""
    if os.environ.get("MDB_CACHE"):
        return Path(os.environ["MDB_CACHE"]) / "smm"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mdb" / "smm"


def babble(model: mujoco.MjModel, arm: Arm, *, n: int, seed: int, step: float = STEP) -> Samples:
    """Babble ``n`` samples (seeded, deterministic).

    Args:
        model: the compiled model.
        arm: the arm to babble with.
        n: number of samples, >= 8.
        seed: the random seed.
        step: standard deviation of each joint displacement, radians.
    """
    import mujoco

    if n < 8:
        raise InvalidInputError(f"a babbling set needs at least 8 samples, not {n}")
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    data.qpos[arm.qpos] = arm.rest
    cols = arm.qpos[arm.position]
    lo, hi = arm.lower[arm.position], arm.upper[arm.position]
    if not np.all(hi > lo):
        raise InvalidInputError(f"arm {arm.side!r}: a position joint has an empty range")
    site = arm.site
    q_all = rng.uniform(lo, hi, size=(n, cols.size))
    x_all = np.empty((n, 3))
    for i, q in enumerate(q_all):
        data.qpos[cols] = q
        mujoco.mj_kinematics(model, data)
        x_all[i] = data.site_xpos[site]
    dq_all = np.clip(q_all + rng.normal(0.0, step, size=q_all.shape), lo, hi) - q_all
    dx_all = np.empty((n, 3))
    for i, q in enumerate(q_all + dq_all):
        data.qpos[cols] = q
        mujoco.mj_kinematics(model, data)
        dx_all[i] = data.site_xpos[site]
    dx_all -= x_all
    return Samples(q_all, dq_all, dx_all, x_all)


def cached_babble(
    model: mujoco.MjModel,
    arm: Arm,
    *,
    xml_hash: str,
    n: int,
    seed: int,
    cache_dir: Path | None = None,
) -> tuple[Samples, bool]:
    """:func:`babble`, read from or written to the cache.

    Args:
        xml_hash: :func:`mdb.smm.model.model_hash` of the model's MJCF.
        cache_dir: the cache folder (default :func:`default_cache_dir`).

    Returns:
        The samples, and whether they came from the cache.
    """
    folder = default_cache_dir() if cache_dir is None else Path(cache_dir)
    file = folder / f"babble-{VERSION}-{xml_hash[:16]}-{arm.side}-s{seed}-n{n}-{STEP:g}.npz"
    if file.is_file():
        try:
            with np.load(file) as z:
                return Samples(z["q"], z["dq"], z["dx"], z["x"]), True
        except (OSError, KeyError, ValueError) as exc:
            log.warning("ignoring an unreadable babbling cache %s: %s", file, exc)
    samples = babble(model, arm, n=n, seed=seed)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".npz")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, q=samples.q, dq=samples.dq, dx=samples.dx, x=samples.x)
        os.replace(tmp, file)
    except OSError as exc:  # a read-only cache costs time, not correctness
        log.warning("could not write the babbling cache %s: %s", file, exc)
    return samples, False
