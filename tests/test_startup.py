"""What a command imports and what importing the package changes (issues 11.1, 12.6):
no JAX for `viscoroll steady`, no matplotlib for `viscoroll run`, and importing the
package (JAX parts included) sets no environment variable and no JAX option."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("EQX_ON_ERROR", "JAX_ENABLE_X64")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_steady_does_not_import_jax():
    r = _python("import sys, json, contextlib, io\n"
                "from transient.cli import main\n"
                "with contextlib.redirect_stdout(io.StringIO()):\n"
                "    rc = main(['steady', '--K', '0', '--C', '0', '--W', '1e-3', '--mu', '0.3',"
                " '--T-ratio', '0.5'])\n"
                "print(json.dumps(dict(rc=rc, mods=sorted(m for m in ('jax', 'equinox', 'diffrax',"
                " 'matplotlib') if m in sys.modules))))")
    assert r == dict(rc=0, mods=[])


def test_run_does_not_import_matplotlib(tmp_path):
    scn = ROOT / "scenarios" / "start-up.toml"
    r = _python("import sys, json, contextlib, io\n"
                "from transient.cli import main\n"
                "with contextlib.redirect_stdout(io.StringIO()):\n"
                f"    rc = main(['run', {str(scn)!r}, '--dry-run'])\n"
                "print(json.dumps(dict(rc=rc, mpl='matplotlib' in sys.modules,"
                " jax='jax' in sys.modules)))")
    assert r == dict(rc=0, mpl=False, jax=True)


def test_importing_the_package_changes_nothing_global():
    r = _python("import os, sys, json\n"
                "env = dict(os.environ)\n"
                "import transient, transient.model, transient.core.stepper, transient.runner\n"
                "import jax\n"
                "same_env = dict(os.environ) == env\n"
                "x64 = bool(jax.config.jax_enable_x64)\n"
                "cache = jax.config.jax_compilation_cache_dir\n"
                "transient.configure_jax()\n"
                "print(json.dumps(dict(same_env=same_env, x64=x64, cache=cache,"
                " x64_after=bool(jax.config.jax_enable_x64),"
                " eqx=os.environ.get('EQX_ON_ERROR'))))")
    assert r["same_env"] and not r["x64"] and r["cache"] is None
    assert r["x64_after"] and r["eqx"] == "nan"  # configure_jax sets them, explicitly
