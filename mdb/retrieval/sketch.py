"""A path drawn by hand (a mouse or a finger on a screen) as a query.

The stroke's points are screen pixels (x right, y down) with the times they were drawn at;
the drawing is put in one of the room's coordinate planes, scaled to a size in metres,
sampled at :data:`RATE` Hz as a capture would be, and compressed by DPPLA exactly as ingest
compresses a track (the database's usual compression rate): the targets are then searched
like any clip's (:func:`mdb.retrieval.query.search_targets`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mdb.errors import InvalidInputError
from mdb.targets import TargetPath

if TYPE_CHECKING:
    from mdb.store import Store

#: The planes a drawing can be put in: name -> (the axis screen-right runs along, the axis
#: screen-up runs along); the third coordinate is 0.
PLANES: dict[str, tuple[int, int]] = {"xz": (0, 2), "yz": (1, 2), "xy": (0, 1)}
#: Samples per second of the drawn path (pointer events come at uneven times).
RATE = 100.0
#: A drawing must last at least this long (s) and hold this many distinct points ...
MIN_SECONDS = 0.2
MIN_POINTS = 5
#: ... and at most this many (a minute of 60 Hz pointer events, with room to spare).
MAX_POINTS = 10_000
#: Longest drawing, seconds.
MAX_SECONDS = 120.0


def sketch_samples(
    points: ArrayLike,
    times: ArrayLike,
    *,
    plane: str = "xz",
    size: float = 0.5,
    rate: float = RATE,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A drawn stroke as a sampled 3-D path.

    Args:
        points: ``(m, 2)`` screen positions, pixels, x to the right and y down.
        times: ``(m,)`` when each point was drawn, seconds (any origin), not decreasing;
            points drawn at the same time as the one before are dropped.
        plane: one of :data:`PLANES`: ``"xz"`` puts screen-right along x and screen-up
            along z (an upright drawing in z-up captures), ``"xy"`` flat on the floor.
        size: metres that the drawing's larger extent (width or height) spans.
        rate: samples per second of the result.

    Returns:
        ``times`` ``(n,)`` seconds from 0 and ``samples`` ``(n, 3)`` metres, centred on the
        drawing's middle, linear between the drawn points.

    Raises:
        InvalidInputError: a malformed, too short, too long or still drawing, a bad plane or
            size (one line, saying which).
    """
    if plane not in PLANES:
        raise InvalidInputError(f"plane must be one of {', '.join(PLANES)}, not {plane!r}")
    if not (np.isfinite(size) and 0.01 <= size <= 10.0):
        raise InvalidInputError(f"the drawing's size must be 0.01-10 m, not {size}")
    try:
        P = np.asarray(points, dtype=np.float64)
        t = np.asarray(times, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError("a drawing is a list of [x, y] points and their times") from None
    if P.ndim != 2 or P.shape[1] != 2 or t.shape != (len(P),):
        raise InvalidInputError(
            f"a drawing needs (m, 2) points and m times, not {P.shape} and {t.shape}"
        )
    if len(P) > MAX_POINTS:
        raise InvalidInputError(f"the drawing has {len(P)} points; at most {MAX_POINTS}")
    if not (np.isfinite(P).all() and np.isfinite(t).all()):
        raise InvalidInputError("the drawing holds a point or time that is not a finite number")
    if np.any(np.diff(t) < 0):
        raise InvalidInputError("the drawing's times must not decrease")
    keep = np.concatenate([[True], np.diff(t) > 0])
    P, t = P[keep], t[keep] - t[0]
    if len(P) < MIN_POINTS or t[-1] < MIN_SECONDS:
        raise InvalidInputError(
            f"the drawing is too short ({len(P)} points over {t[-1]:.2f} s): draw for at "
            f"least {MIN_SECONDS:g} s"
        )
    if t[-1] > MAX_SECONDS:
        raise InvalidInputError(f"the drawing lasts {t[-1]:.1f} s; at most {MAX_SECONDS:g} s")
    low, high = P.min(axis=0), P.max(axis=0)
    extent = float(np.max(high - low))
    if not extent > 0:
        raise InvalidInputError("the drawing does not move: draw a path, not a dot")
    flat = (P - (low + high) / 2) * (size / extent)
    right, up = PLANES[plane]
    X = np.zeros((len(P), 3))
    X[:, right] = flat[:, 0]
    X[:, up] = -flat[:, 1]  # screen y runs down
    n = int(np.floor(t[-1] * rate)) + 1
    grid = np.arange(n, dtype=np.float64) / rate
    samples = np.column_stack([np.interp(grid, t, X[:, k]) for k in range(3)])
    return grid, samples


def sketch_targets(
    store: Store,
    points: ArrayLike,
    times: ArrayLike,
    *,
    plane: str = "xz",
    size: float = 0.5,
) -> TargetPath:
    """The DPPLA targets of a drawn stroke (:func:`sketch_samples`), made as ingest makes a
    track's in ``store`` (its usual compression rate or tolerance)."""
    from mdb.ingest import options_of

    grid, samples = sketch_samples(points, times, plane=plane, size=size)
    approx = options_of(store).approximate(samples)
    return TargetPath(grid[approx.indices], samples[approx.indices])
