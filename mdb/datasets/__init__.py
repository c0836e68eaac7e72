"""Seeded synthetic trajectories for tests, docs and benchmarks (nothing is downloaded)."""

from __future__ import annotations

from mdb.datasets.trajectories import ellipse, gesture, pause_and_noise, smooth_3d

__all__ = ["ellipse", "gesture", "pause_and_noise", "smooth_3d"]
