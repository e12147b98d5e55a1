"""What a command imports and what importing the package changes (issues 11.1, 12.6):
no JAX for `viscoroll steady`, no matplotlib for `viscoroll run`, and importing the
package (JAX parts included) sets no environment variable and no JAX option."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import transient

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str, drop: tuple = ()) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("EQX_ON_ERROR", "JAX_ENABLE_X64", *drop)}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


HEAVY = ("scipy.optimize", "scipy.linalg", "h5py", "jax", "equinox", "diffrax", "matplotlib")


def _cli_modules(argv: list[str]) -> dict:
    """Exit status of `viscoroll ARGV` (transient.cli.main) in a fresh process and which
    of HEAVY it left in sys.modules."""
    return _python("import sys, json, contextlib, io\n"
                   "from transient.cli import main\n"
                   "with contextlib.redirect_stdout(io.StringIO()):\n"
                   "    try:\n"
                   f"        rc = main({argv!r})\n"
                   "    except SystemExit as e:\n"
                   "        rc = e.code\n"
                   f"print(json.dumps(dict(rc=rc, mods=[m for m in {HEAVY!r} if m in sys.modules])))")


def test_steady_does_not_import_jax():
    """The bench_process case (Carter, shear at 800 cells) and a Maxwell layer: numpy and
    scipy.linalg only (the normal solve's LU, reused for Newton's derivative; no
    scipy.optimize, h5py, JAX or matplotlib: issue 11.1)."""
    carter = ["steady", "--K", "0", "--C", "0", "--W", "1e-3", "--mu", "0.3", "--T-ratio", "0.5",
              "--shear-n", "800"]
    assert _cli_modules(carter) == dict(rc=0, mods=["scipy.linalg"])
    layer = ["steady", "--K", "1", "--C", "0.1", "--W", "1e-3", "--mu", "0.3", "--C1", "0.1",
             "--K1", "1", "--T-ratio", "0.5", "--shear-n", "200"]
    assert _cli_modules(layer) == dict(rc=0, mods=["scipy.linalg"])


def test_help_and_import_are_light():
    """`viscoroll --help` registers every subcommand and imports none of HEAVY;
    `import transient` imports not even numpy (its names load on first use)."""
    assert _cli_modules(["--help"]) == dict(rc=0, mods=[])
    r = _python("import sys, json; import transient, steady\n"
                "light = [m for m in ('numpy', 'transient.scenario', 'steady.params') if m in sys.modules]\n"
                "from transient import load_scenario, __version__\n"
                "from steady import solve_shear, reference, Problem\n"
                "print(json.dumps(dict(light=light, v=__version__, names=[load_scenario.__module__,"
                " solve_shear.__module__, reference.__name__, Problem.__module__])))")
    assert r["light"] == [] and r["v"]
    assert r["names"] == ["transient.scenario", "steady.shear", "steady.reference", "steady.params"]


def test_run_does_not_import_matplotlib(tmp_path):
    scn = ROOT / "scenarios" / "start-up.toml"
    r = _python("import sys, json, contextlib, io\n"
                "from transient.cli import main\n"
                "with contextlib.redirect_stdout(io.StringIO()):\n"
                f"    rc = main(['run', {str(scn)!r}, '--dry-run'])\n"
                "print(json.dumps(dict(rc=rc, mpl='matplotlib' in sys.modules,"
                " opt='scipy.optimize' in sys.modules, jax='jax' in sys.modules)))")
    # scipy.optimize: 0.5 s of imports, once needed by the dwell estimate (validity)
    assert r == dict(rc=0, mpl=False, opt=False, jax=True)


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


_XLA_CASE = (
    "import os, json, transient\n"
    "import jax, jax.numpy as jnp\n"
    "from importlib.metadata import version\n"
    "tested = tuple(int(x) for x in version('jaxlib').split('.')[:2]) in transient._XLA_TESTED\n"
    "{before}\n"
    "env0 = os.environ.get('XLA_FLAGS', '')\n"
    "on = transient.configure_xla()\n"
    "env1 = os.environ.get('XLA_FLAGS', '')\n"
    "hlo = jax.jit(lambda x: x.sum()).lower(jnp.ones(1000)).compile().as_text()\n"
    "print(json.dumps(dict(tested=tested, on=on, env0=env0, env1=env1,"
    " tree='reduce-window' in hlo, viscoroll_xla=os.environ.get('VISCOROLL_XLA_FLAGS'))))")


def test_configure_xla_sets_the_cpu_options_before_the_backend_starts():
    """`transient.configure_xla` adds XLA's CPU options before JAX's backend starts, and
    they take effect: the compiled sum of 1000 values has no windowed partial sums (XLA's
    tree-reduction rewriter off); a user's own setting of an option wins."""
    drop = ("XLA_FLAGS", "VISCOROLL_XLA_FLAGS")
    r = _python(_XLA_CASE.format(before=""), drop)
    if not r["tested"]:
        assert not r["on"] and r["env1"] == "" and r["tree"]
        pytest.skip("XLA's CPU options are not tested with this jaxlib: XLA's defaults")
    assert r["on"] and r["env1"].split() == list(transient.XLA_CPU_FLAGS)
    assert not r["tree"]
    own = "--xla_cpu_enable_concurrency_optimized_scheduler=true"
    r = _python(_XLA_CASE.format(before=f"os.environ['XLA_FLAGS'] = {own!r}"), drop)
    assert r["on"] and r["env1"].split() == [own, *transient.XLA_CPU_FLAGS[1:]] and not r["tree"]


def test_configure_xla_merges_a_users_list_of_disabled_passes():
    """A user's own --xla_disable_hlo_passes=... gets the tree-reduction rewriter added to
    its list (it blocked ours and configure_xla still said yes: an independent review)."""
    own = "--xla_disable_hlo_passes=constant_folding"
    r = _python(_XLA_CASE.format(before=f"os.environ['XLA_FLAGS'] = {own!r}"),
                ("XLA_FLAGS", "VISCOROLL_XLA_FLAGS"))
    if not r["tested"]:
        pytest.skip("XLA's CPU options are not tested with this jaxlib")
    assert r["on"] and not r["tree"]
    assert r["env1"].split() == [own + ",tree_reduction_rewriter", transient.XLA_CPU_FLAGS[0],
                                 *transient.XLA_CPU_FLAGS[2:]]


def test_a_process_on_xla_defaults_starts_its_children_on_them():
    """A process whose backend started before configure_xla (a notebook that used JAX
    first) runs XLA's defaults; it says so in VISCOROLL_XLA_FLAGS, so that a sweep's
    spawned workers run them too (they set the options themselves before: other floats
    than the in-process sweep's, an independent review). A task sent with the options on
    turns them on in a fresh worker."""
    code = ("import os, json, subprocess, sys, transient\n"
            "import jax.numpy as jnp\n"
            "jnp.ones(2).block_until_ready()\n"
            "parent = transient.configure_xla()\n"
            "child = 'import os, json, transient; print(json.dumps([transient.configure_xla(), "
            "transient.configure_xla(True), os.environ.get(\"XLA_FLAGS\", \"\")]))'\n"
            "out = subprocess.run([sys.executable, '-c', child], capture_output=True, text=True,"
            " check=True).stdout\n"
            "print(json.dumps(dict(parent=parent, env=os.environ.get('VISCOROLL_XLA_FLAGS'),"
            " child=json.loads(out))))")
    r = _python(code, ("XLA_FLAGS", "VISCOROLL_XLA_FLAGS"))
    assert r["parent"] is False and r["env"] == "off"
    default, turned_on, flags = r["child"]
    assert default is False                    # inherits the parent's choice: defaults
    if turned_on:                              # (a tested jaxlib) a task with them on
        assert flags.split() == list(transient.XLA_CPU_FLAGS)


@pytest.mark.parametrize("before", ["jnp.ones(2).block_until_ready()",   # the backend started
                                    "os.environ['VISCOROLL_XLA_FLAGS'] = 'off'"])
def test_configure_xla_leaves_xla_as_it_is_when_too_late_or_off(before):
    """After JAX's backend has started the options would not apply: nothing is set, and
    the answer says so (the compiled-program cache keys on what is in effect); likewise
    with VISCOROLL_XLA_FLAGS=off. XLA's tree-reduction rewriter then works as default."""
    r = _python(_XLA_CASE.format(before=before), ("XLA_FLAGS", "VISCOROLL_XLA_FLAGS"))
    assert not r["on"] and r["env1"] == r["env0"] == "" and r["tree"]
    assert r["viscoroll_xla"] == "off"   # and the processes it starts do as it does


def test_every_public_name_resolves():
    """Lazy re-exports (PEP 562): each name of `__all__` is found, from its module."""
    import steady
    import transient

    for pkg in (steady, transient):
        for name in pkg.__all__:
            assert getattr(pkg, name) is not None, f"{pkg.__name__}.{name}"
        assert set(pkg.__all__) <= set(dir(pkg))
    assert steady.solve_shear is __import__("steady.shear").shear.solve_shear
