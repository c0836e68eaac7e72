"""The paper's layered recursion, kept as the reference the fast solver is checked against."""

from __future__ import annotations

from numpy.typing import ArrayLike

from mdb.dppla.approximation import Approximation, squared_error
from mdb.dppla.solve import resolve_band, resolve_n_targets, validate
from mdb.errors import InvalidInputError


def layered_reference(
    X: ArrayLike,
    *,
    n_targets: int | None = None,
    rate: float | None = None,
    band: int | None = None,
) -> Approximation:
    """The classic O(K n band) recursion with O(K n) back-pointers.

    Same problem and arguments as :func:`mdb.dppla.approximate` (no tolerance or window).
    Slow and memory-hungry by design: it is the benchmark baseline and a test oracle.
    """
    from mdb.dppla import _kernels as kr

    Xa = validate(X)
    n = Xa.shape[0]
    K = resolve_n_targets(n, n_targets=n_targets, rate=rate)
    B = resolve_band(n, K, band)
    if B >= 32767:
        raise InvalidInputError(f"the layered reference supports bands below 32767; got {B}")
    C = kr.cost_table(Xa - Xa.mean(axis=0), B)
    _, idx = kr.layered(C, K - 1)
    return Approximation(idx, Xa[idx], n, squared_error(Xa, idx), B, "layered")
