"""BLAS on one thread for `steady`'s dense solves.

The solves are of a few hundred unknowns (steady.normal: N = 272 at the default
resolution), a fraction of a millisecond each on one BLAS thread. With OpenBLAS's
default threads they are slower on this 2-core machine, and beside JAX's threads in one
process (a notebook that calls `transient.build_model` or `transient.simulate`, a
transient sweep's references) much slower: measured, scipy's LU of N = 301 took 44 ms
instead of 0.35 ms (2 BLAS threads against XLA's), and `build_model`'s sizing solve
0.4-1.3 s instead of 0.013 s. `one_blas_thread` limits numpy's and scipy's BLAS
(threadpoolctl) to one thread for the duration of a solve and restores the process's
setting after it; the `viscoroll` command sets ``OPENBLAS_NUM_THREADS``,
``MKL_NUM_THREADS`` and ``OMP_NUM_THREADS`` to 1 before numpy loads, and then nothing
is done here. `solve_normal`, `solve_layer_normal` and `solve_shear` run under it.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from importlib import import_module

__all__ = ["one_blas_thread", "on_one_blas_thread"]

_CONTROLLER: list = []
_STATE = {"depth": 0}   # nesting in the main thread
# the environment of a process that starts with one thread for each BLAS (the command
# line sets these before numpy loads): nothing to limit
_ONE_THREAD_ENV = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")


@contextlib.contextmanager
def one_blas_thread():
    """A context in which numpy's and scipy's BLAS run on one thread (module
    docstring); re-entrant; about 10 us a call once set up (2.6 ms the first time).

    In the main thread only: BLAS's thread count is process-wide, and OpenBLAS's partly
    per thread, so that a limit set and restored from other threads left the process on
    one thread, or a solve on two, whatever the locking (measured; an independent review).
    From another thread nothing is changed: a sweep's Dask workers run their tasks on a
    thread, with one BLAS thread from their environment (Dask's nanny sets
    ``OPENBLAS_NUM_THREADS=1`` and the like), as the command line does."""
    if (threading.current_thread() is not threading.main_thread()
            or (not _CONTROLLER and all(os.environ.get(k) == "1" for k in _ONE_THREAD_ENV))):
        yield   # another thread's, or one thread already (the command line): nothing to do
        return
    if not _CONTROLLER:
        import_module("scipy.linalg")  # its BLAS loaded, so that the controller sees it
        from threadpoolctl import ThreadpoolController

        _CONTROLLER.append(ThreadpoolController())
    outer = _STATE["depth"] == 0
    limiter = _CONTROLLER[0].limit(limits=1, user_api="blas") if outer else None
    _STATE["depth"] += 1
    try:
        yield
    finally:
        _STATE["depth"] -= 1
        if outer:
            limiter.restore_original_limits()


def on_one_blas_thread(func):
    """Decorator: ``func`` runs inside `one_blas_thread`."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with one_blas_thread():
            return func(*args, **kwargs)
    return wrapper
