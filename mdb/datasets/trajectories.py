"""Synthetic end-effector paths: smooth reaching-like motion, ellipses, gestures.

All generators take a ``seed`` and return float64 arrays in metres sampled at ``rate`` Hz.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

GESTURES = ("circle", "figure8", "zigzag", "reach", "spiral")


def smooth_3d(
    n: int, *, rate: float = 100.0, seed: int = 0, noise: float = 0.0
) -> NDArray[np.float64]:
    """A smooth 3-D wrist-like path: a sum of random sinusoids, 2-8 s periods, ~0.3 m span.

    Args:
        n: number of samples.
        rate: sampling rate, Hz.
        seed: random seed.
        noise: standard deviation of added white noise, metres.

    Returns:
        ``(n, 3)`` float64, metres.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n)[:, None] / rate
    X = np.zeros((n, 3))
    for _ in range(4):
        period = rng.uniform(2.0, 8.0, 3)
        X += rng.uniform(0.02, 0.1, 3) * np.sin(2 * np.pi * t / period + rng.uniform(0, 6, 3))
    return X + rng.normal(scale=noise, size=X.shape) if noise else X


def ellipse(
    n: int,
    *,
    rate: float = 100.0,
    a: float = 0.15,
    b: float = 0.08,
    period: float = 1.5,
    beta: float = 1.0 / 3.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """An ellipse traced with speed ``v = k r**beta`` (beta = 1/3: the two-thirds power law).

    With ``beta = 1/3`` the path is traced at constant phase speed (``x = a cos wt``,
    ``y = b sin wt``), which obeys the law exactly. Other betas re-time the same path.

    Returns:
        ``(times (n,), positions (n, 2))``, seconds and metres.
    """
    t = np.arange(n) / rate
    if abs(beta - 1.0 / 3.0) < 1e-12:
        phase = 2 * np.pi * t / period
    else:
        # dphi/dt proportional to r(phi)**beta / |dX/dphi|, normalised to one lap per period
        phi = np.linspace(0, 2 * np.pi, 4097)
        speed_phi = np.hypot(a * np.sin(phi), b * np.cos(phi))
        radius = speed_phi**3 / (a * b)
        dphi_dt = radius**beta / speed_phi
        lap_time = np.trapezoid(1.0 / dphi_dt, phi)
        tau = np.concatenate([[0], np.cumsum(np.diff(phi) / (0.5 * (dphi_dt[1:] + dphi_dt[:-1])))])
        phase = np.interp(np.mod(t, period) / period * lap_time, tau, phi) + 2 * np.pi * (
            t // period
        )
    return t, np.column_stack([a * np.cos(phase), b * np.sin(phase)])


def pause_and_noise(
    n: int, *, rate: float = 100.0, seed: int = 0, noise: float = 5e-4
) -> NDArray[np.float64]:
    """A smooth path interrupted by pauses (the wrist at rest), with sensor noise: ``(n, 3)`` m.

    The case where the paper's band costs accuracy: a pause wants one long segment.
    """
    rng = np.random.default_rng(seed)
    X = smooth_3d(n, rate=rate, seed=seed)
    start = 0
    while start < n:
        move = int(rng.uniform(1.0, 3.0) * rate)
        rest = int(rng.uniform(0.5, 2.0) * rate)
        a, b = min(n, start + move), min(n, start + move + rest)
        if b < n:
            X[b:] += X[a] - X[b]  # the motion resumes from where it paused
        X[a:b] = X[a] if a < n else X[a:b]
        start = b
    return X + rng.normal(scale=noise, size=X.shape)


def gesture(
    kind: str,
    *,
    n: int = 300,
    rate: float = 100.0,
    size: float = 0.2,
    seed: int = 0,
    noise: float = 0.0,
) -> NDArray[np.float64]:
    """One of the gesture families (``GESTURES``), in 3-D, ``(n, 3)`` metres.

    Args:
        kind: "circle", "figure8", "zigzag", "reach" or "spiral".
        n: samples; duration is ``n / rate``.
        size: overall extent, metres.
        seed: seeds the small random variations of shape and the noise.
        noise: white noise, metres.
    """
    if kind not in GESTURES:
        raise ValueError(f"unknown gesture {kind!r}; choose one of {', '.join(GESTURES)}")
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, n)
    w = 2 * np.pi * s
    if kind == "circle":
        xy = np.column_stack([np.cos(w), np.sin(w)])
    elif kind == "figure8":
        xy = np.column_stack([np.sin(w), np.sin(2 * w) / 2])
    elif kind == "zigzag":
        xy = np.column_stack([2 * s - 1, 2 * np.abs(((4 * s) % 2) - 1) - 1])
    elif kind == "reach":
        ease = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum jerk
        xy = np.column_stack([2 * ease - 1, 0.2 * np.sin(np.pi * ease)])
    else:
        xy = s[:, None] * np.column_stack([np.cos(3 * w), np.sin(3 * w)])
    xy = xy * (1 + rng.normal(scale=0.05, size=2))
    X = np.column_stack([xy, 0.05 * np.sin(w + rng.uniform(0, 6))]) * size / 2
    return X + rng.normal(scale=noise, size=X.shape) if noise else X
