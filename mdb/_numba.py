"""numba, as mdb's compiled kernels import it: ``from mdb._numba import njit``.

numba's first compilation (or cache load) checks that BLAS is there by importing
``scipy.linalg.cython_blas``, and so runs the import of the whole ``scipy.linalg`` package:
about 0.17 s of the 0.6 s start-up, paid by every ingest, in the process that forks the
workers or in each spawned worker (mdb's kernels call no BLAS, and the ingest uses no other
part of ``scipy.linalg``). The extension module alone loads in about 0.015 s. So before numba
checks, :func:`_check_blas_cheaply` loads it by itself and lists it under its name while numba's
check runs, then takes it off the list: a later ``import scipy.linalg`` (numba's own, should a
kernel call BLAS) goes the usual way and finds that same module. Where any of this fails, it
does nothing and numba checks the usual way; so too where another thread runs.
"""

from __future__ import annotations

import contextlib
import importlib.machinery
import importlib.util
import sys
import threading

_BLAS = "scipy.linalg.cython_blas"


def _check_blas_cheaply() -> None:
    """Have numba's BLAS check (run on ``numba.np.arraymath``'s import) pass without the
    import of the whole ``scipy.linalg`` package, where neither has run yet and no other
    thread runs (one that imported ``scipy.linalg`` meanwhile could find the module listed
    before it is loaded)."""
    if "scipy.linalg" in sys.modules or "numba.np.arraymath" in sys.modules:
        return
    if threading.active_count() > 1:
        return
    try:
        import scipy
    except ImportError:  # numba's check then says it is missing, as usual
        return
    spec = importlib.machinery.PathFinder.find_spec(_BLAS, [f"{scipy.__path__[0]}/linalg"])
    if spec is None or spec.loader is None:
        return
    try:
        with contextlib.suppress(Exception):  # a layout this does not know: the usual check
            sys.modules[_BLAS] = module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            import numba.np.arraymath  # noqa: F401  (its import runs the check)
    finally:
        sys.modules.pop(_BLAS, None)


_check_blas_cheaply()

from numba import njit  # noqa: E402

__all__ = ["njit"]
