"""The desired wrist path: the interpolation of timed targets."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mdb.errors import InvalidInputError

PROFILES = ("linear", "minjerk")


def desired_path(
    target_times: NDArray[np.float64],
    targets: NDArray[np.float64],
    t: NDArray[np.float64],
    *,
    profile: str = "linear",
) -> NDArray[np.float64]:
    """The targets' interpolation at times ``t``.

    Args:
        target_times: ``(K,)`` strictly increasing, seconds.
        targets: ``(K, 3)`` metres.
        t: ``(n,)`` seconds; clamped to the targets' span.
        profile: ``"linear"`` (constant velocity between targets, as the paper) or
            ``"minjerk"`` (rest-to-rest minimum jerk on every segment).

    Returns:
        ``(n, 3)`` float64 metres.
    """
    if profile not in PROFILES:
        raise InvalidInputError(f"profile must be one of {', '.join(PROFILES)}, not {profile!r}")
    k = target_times.shape[0]
    if k == 1:
        return np.repeat(targets[:1], t.shape[0], axis=0)
    tc = np.clip(t, target_times[0], target_times[-1])
    seg = np.clip(np.searchsorted(target_times, tc, side="right") - 1, 0, k - 2)
    t0, t1 = target_times[seg], target_times[seg + 1]
    s = (tc - t0) / (t1 - t0)
    if profile == "minjerk":
        s = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
    return targets[seg] + s[:, None] * (targets[seg + 1] - targets[seg])
