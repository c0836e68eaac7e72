"""mdb._numba: numba's BLAS check passes without importing the whole of scipy.linalg, and
nothing of scipy or numba behaves otherwise afterwards. Each case runs in a fresh
interpreter (this one has imported both long ago)."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def run(code: str) -> None:
    subprocess.run([sys.executable, "-c", textwrap.dedent(code)], check=True, timeout=120)


def test_the_kernels_load_without_scipy_linalg():
    run(
        """
        import sys
        import numpy as np
        from mdb.dppla import approximate
        from mdb.ingest.workers import load_compiled

        load_compiled()
        X = np.cumsum(np.random.default_rng(0).normal(size=(300, 3)), axis=0)
        assert approximate(X, rate=0.85).solver != "small"  # a compiled kernel ran
        import numba.np.arraymath
        assert numba.np.arraymath._HAVE_BLAS  # numba's check passed
        assert "scipy.linalg" not in sys.modules
        assert "scipy.linalg.cython_blas" not in sys.modules  # listed only during the check
        """
    )


def test_blas_and_scipy_linalg_work_as_usual_afterwards():
    run(
        """
        import numpy as np
        import mdb._numba
        from mdb._numba import njit

        @njit
        def dot(a, b):
            return np.dot(a, b)  # BLAS through scipy.linalg.cython_blas

        a = np.arange(6.0).reshape(2, 3)
        assert np.allclose(dot(a, a.T), a @ a.T)

        import scipy.linalg
        import scipy.linalg.cython_blas
        assert scipy.linalg.cython_blas.__pyx_capi__  # the attribute, and the module's table
        assert np.allclose(scipy.linalg.solve([[2.0, 0.0], [0.0, 1.0]], [1.0, 1.0]), [0.5, 1])
        """
    )


def test_nothing_is_done_where_scipy_linalg_is_imported_first():
    run(
        """
        import scipy.linalg
        blas = scipy.linalg.cython_blas
        import mdb._numba
        import sys
        assert sys.modules["scipy.linalg.cython_blas"] is blas
        assert "numba.np.arraymath" not in sys.modules  # left to numba, on its first compile
        """
    )


def test_nothing_is_done_where_another_thread_runs():
    run(
        """
        import sys, threading
        stop = threading.Event()
        t = threading.Thread(target=stop.wait)
        t.start()
        import mdb._numba
        stop.set()
        t.join()
        assert "numba.np.arraymath" not in sys.modules  # left to numba, on its first compile
        """
    )
