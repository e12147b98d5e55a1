"""BLAS on one thread for `steady`'s dense solves.

The solves are of a few hundred unknowns (steady.normal: N = 272 at the default
resolution), a fraction of a millisecond each on one BLAS thread. With OpenBLAS's
default threads they are slower on this 2-core machine, and beside JAX's threads in
one process (a notebook running `transient.simulate`, a transient sweep's references)
much slower: measured, scipy's LU of N = 301 took 44 ms instead of 0.35 ms (2 BLAS
threads against XLA's), and `transient.simulate` of the start-up 5.2 s instead of
0.4 s. `one_blas_thread` limits numpy's and scipy's OpenBLAS (threadpoolctl) to one
thread for the duration of a solve and restores the user's setting after it; the
`viscoroll` command sets ``OPENBLAS_NUM_THREADS=1`` before numpy loads, and then
nothing is done here. `solve_normal`, `solve_layer_normal` and `solve_shear` run
under it.
"""

from __future__ import annotations

import contextlib
import functools
import os

__all__ = ["one_blas_thread", "on_one_blas_thread"]

_CONTROLLER: list = []


@contextlib.contextmanager
def one_blas_thread():
    """A context in which numpy's and scipy's BLAS run on one thread (module
    docstring); re-entrant; about 10 us once set up (2.6 ms the first time)."""
    if os.environ.get("OPENBLAS_NUM_THREADS") == "1" and not _CONTROLLER:
        yield   # set before numpy loaded (the command line): nothing to limit
        return
    if not _CONTROLLER:
        import scipy.linalg  # noqa: F401  (its BLAS loaded, so that the controller sees it)
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    with _CONTROLLER[0].limit(limits=1, user_api="blas"):
        yield


def on_one_blas_thread(func):
    """Decorator: ``func`` runs inside `one_blas_thread`."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with one_blas_thread():
            return func(*args, **kwargs)
    return wrapper
