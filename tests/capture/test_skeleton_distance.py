"""The skeleton's joint distance against numpy's own norm and median (the reference)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mdb.capture.skeleton import distance


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.floats(0.0, 0.6))
def test_distance_is_the_median_of_the_per_frame_norms(seed: int, n: int, missing: float) -> None:
    rng = np.random.default_rng(seed)
    sample = rng.normal(0.0, 0.3, (n, 3, 3))
    sample[rng.random((n, 3)) < missing] = np.nan  # joints not seen in some frames
    d = np.linalg.norm(sample[:, 2] - sample[:, 0], axis=1)
    d = d[np.isfinite(d)]
    expected = float(np.median(d)) if d.size else 0.0
    assert distance(sample, 0, 2) == expected
