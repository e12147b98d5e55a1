"""`steady.blas`: the steady solves run on one BLAS thread, whatever the process's
setting, and leave that setting as they found it (beside JAX's threads a solve on
OpenBLAS's default threads was 100 times slower: steady/blas.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

_CASE = """
import json, threadpoolctl
import steady.normal as sn, steady.shear as sh

def blas():
    return max(d["num_threads"] for d in threadpoolctl.threadpool_info() if d["user_api"] == "blas")

import scipy.linalg
threadpoolctl.threadpool_limits(2)   # the user's own setting, before any solve
user = blas()
seen = []
for mod, name in ((sn, "_find_D"), (sh, "_solve_general")):
    orig = getattr(mod, name)
    def spy(*a, _orig=orig, **k):
        seen.append(blas())
        return _orig(*a, **k)
    setattr(mod, name, spy)
sol = sn.solve_normal(1.0, 0.1, 1e-3)
sh.solve_shear(sh.hertz_profile(1e-3), C1=0.0, K1=0.0, mu=0.3, T=0.5 * 0.3 * 1e-3, n=100)
print(json.dumps(dict(user=user, seen=seen, after=blas())))
"""


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: OpenBLAS runs one thread anyway")
def test_steady_solves_run_on_one_blas_thread_and_restore_the_setting():
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", _CASE], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["user"] == 2                      # the setting the solves must not keep
    assert r["seen"] and set(r["seen"]) == {1}  # inside solve_normal and solve_shear
    assert r["after"] == 2


_THREADS = """
import json, threading, threadpoolctl, scipy.linalg
import steady.normal as sn

def blas():
    return max(d["num_threads"] for d in threadpoolctl.threadpool_info() if d["user_api"] == "blas")

user = blas()   # the process's default (the cores)
def work():
    for j in range(25):
        sn.solve_normal(1.0, 0.1 + 0.001 * j, 1e-3)
ts = [threading.Thread(target=work) for _ in range(2)]
[t.start() for t in ts]
[t.join() for t in ts]
mid = blas()
sol = sn.solve_normal(1.0, 0.1, 1e-3)   # and the main thread's limit still works after
print(json.dumps(dict(user=user, mid=mid, after=blas(), D=sol.D)))
"""


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: OpenBLAS runs one thread anyway")
def test_solves_on_threads_leave_the_process_setting_alone():
    """Solves on two threads at once change nothing of the process's BLAS setting (limits
    set and restored from threads left the process on one thread: OpenBLAS keeps part
    of its count per thread; an independent review), and the main thread's limit works
    after them."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    for _ in range(3):   # a race: a few tries
        out = subprocess.run([sys.executable, "-c", _THREADS], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        r = json.loads(out.stdout.strip().splitlines()[-1])
        assert r["user"] > 1 and r["mid"] == r["after"] == r["user"], r
