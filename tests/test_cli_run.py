"""`viscoroll run` input handling (issue 6.1, 6.3): one line per problem and exit 2,
warnings on stderr, --dry-run, --overwrite; a property test of malformed and extreme
scenarios through the command line (in-process, --dry-run: nothing is compiled)."""

from __future__ import annotations

import math
import re
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from transient.cli import main
from transient.scenario import ScenarioError, load_scenario
from transient_cases import toml_dump as _dump, write_scenario
from transient_cases import doc_with as _doc

def _run(tmp_path, doc_or_text, *extra, name="s.toml"):
    return main(["run", str(write_scenario(tmp_path, doc_or_text, name)), *extra])


def test_every_problem_one_line_exit_2(tmp_path, capsys):
    doc = _doc(cylinder__radius_m=-1.0, layer__thickness_m=None,
               motion__slip_velocity_m_per_s=[0.0, 0.0, 0.0], numerics__bogus=1)
    doc["motion"]["time_s"] = [0.0, 0.01, 0.005]
    text = _dump(doc)
    with pytest.raises(ScenarioError) as info:
        load_scenario(text)
    expected = info.value.problems
    assert len(expected) == 4  # radius, missing key, both tangential, unknown key
    rc = _run(tmp_path, text, "--out", str(tmp_path / "r.h5"))
    err = capsys.readouterr().err
    assert rc == 2
    assert "Traceback" not in err
    assert err.splitlines() == [f"viscoroll run: error: {p}" for p in expected]
    assert not (tmp_path / "r.h5").exists()


def test_dry_run_prints_discretisation_and_warnings(tmp_path, capsys):
    # |Q| = 3e4 > mu w = 2.7e4 at the last entry: accepted but reported
    doc = _doc(motion__tangential_force_N_per_m=[0.0, 0.0, 3e4])
    rc = _run(tmp_path, doc, "--dry-run")
    out, err = capsys.readouterr()
    assert rc == 0
    assert ("viscoroll run: warning: motion.tangential_force_N_per_m: |Q| exceeds mu w "
            "(full sliding: the cylinder slides or skids) at 1 of 3 table times, first at "
            "t = 0.02 s: |Q| = 30000 N/m > mu w = 27000 N/m") in err.splitlines()
    from transient.model import build_model
    disc = build_model(load_scenario(_dump(doc)))[1]
    assert f"{disc.n_steps} steps of {disc.dt_s:.4g} s" in out
    assert f"{disc.n_grid} cells" in out and f"(window {disc.n_win} cells)" in out
    assert list(tmp_path.iterdir()) == [tmp_path / "s.toml"]  # nothing written


def test_out_required_without_dry_run(tmp_path, capsys):
    assert _run(tmp_path, _doc()) == 2
    assert capsys.readouterr().err == ("viscoroll run: error: --out: required (the output "
                                       "HDF5 file) unless --dry-run\n")


def test_existing_file_needs_overwrite(tmp_path, capsys):
    out = tmp_path / "r.h5"
    out.write_bytes(b"not yours")
    assert _run(tmp_path, _doc(), "--out", str(out)) == 2
    err = capsys.readouterr().err
    assert err.startswith("viscoroll run: error: ") and "pass --overwrite" in err
    assert len(err.splitlines()) == 1
    assert out.read_bytes() == b"not yours"


@pytest.mark.parametrize("key", ["normal_viscosity_Pa_s", "shear_modulus_Pa"])
def test_layer_constant_that_underflows_is_an_input_error(tmp_path, capsys, key):
    """A layer modulus or viscosity so small that R x it underflows to 0 (valid alone:
    > 0) is reported, not a ZeroDivisionError (found by the property test below)."""
    assert _run(tmp_path, _doc(**{f"layer__{key}": 5e-324}), "--dry-run") == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith(f"viscoroll run: error: layer.{key} = "
                                                     "4.94066e-324"), err
    assert "gives the scaled group" in err


def test_oversized_window_is_an_input_error(tmp_path, capsys):
    doc = _doc(numerics__cells_per_contact=65536, numerics__window_contact_widths=2.0)
    assert _run(tmp_path, doc, "--dry-run") == 2
    err = capsys.readouterr().err
    assert err.startswith("viscoroll run: error: numerics: the active window would have at "
                          "least 131072 cells") and "256 GiB" in err


# --- property: malformed and extreme scenarios through the CLI ---------------------

_EXTREME = st.one_of(
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e-30, 1e-9, 1e-3, 0.5, 1.0, 3.0, 1e3, 1e9,
                     1e30, 1e300, math.inf, -math.inf, math.nan, 5e-324]),
    st.floats(min_value=1e-12, max_value=1e12),
    st.integers(min_value=-(2**66), max_value=2**66),
    st.sampled_from(["inf", "x", "", True, [1.0], [0.0, 1.0, 2.0]]),
)


@st.composite
def _scenarios(draw):
    doc = _doc()
    for _ in range(draw(st.integers(1, 4))):
        sec = draw(st.sampled_from(sorted(doc)))
        table = doc[sec]
        key = draw(st.sampled_from(sorted(table) + ["unknown_key"]))
        action = draw(st.sampled_from(["scalar", "scale", "delete", "entry"]))
        if action == "delete":
            table.pop(key, None)
        elif action == "scale" and isinstance(table.get(key), (int, float, list)):
            f = draw(st.sampled_from([1e-6, 1e-3, 0.1, 10.0, 1e3, 1e6, -1.0]))
            v = table[key]
            # (a list may hold a non-number an earlier "entry" put there: left as it is;
            # scaling it raised inside the generator, a rare failure of this test itself)
            num = lambda x: isinstance(x, (int, float)) and not isinstance(x, bool)
            table[key] = ([x * f if num(x) else x for x in v] if isinstance(v, list)
                          else (type(v)(v * f) if isinstance(v, int) else v * f))
        elif action == "entry" and isinstance(table.get(key), list):
            v = list(table[key])
            v[draw(st.integers(0, len(v) - 1))] = draw(_EXTREME)
            table[key] = v
        else:
            table[key] = draw(_EXTREME)
    return doc


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(_scenarios())
def test_property_dry_run_accepts_or_reports(tmp_path, capsys, doc):
    text = _dump(doc)
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return
    rc = _run(tmp_path, text, "--dry-run")  # any unhandled exception fails the test
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    lines = err.splitlines()
    if rc == 0:
        assert all(ln.startswith("viscoroll run: warning: ") for ln in lines), lines
        assert " steps of " in out and " cells of " in out
    else:
        assert rc == 2, (rc, err)
        errors = [ln for ln in lines if ln.startswith("viscoroll run: error: ")]
        assert errors and all(ln.startswith(("viscoroll run: error: ", "viscoroll run: warning: "))
                              for ln in lines), lines
        # each error line names what it is about: a key path (section first) or the option
        for ln in errors:
            assert _NAMED.match(ln[len("viscoroll run: error: "):]), ln


_NAMED = re.compile(r"^(\[?(cylinder|base|layer|friction|motion|numerics|output)\b|unknown_key"
                    r"|<string>|--out|/|the run (file )?would )")  # (the last: too big to fit)


# --- --resume refusals (6.3): no traceback, one line, exit 2 -------------------------

def _started_file(path, text):
    """A run file as a run killed before its first checkpoint leaves it."""
    import numpy as np

    from transient.output import RunWriter

    w = RunWriter(path, scenario_text=text, version="test", groups={},
                  x_m=np.linspace(-0.01, 0.01, 50))
    w.close(complete=False)


@pytest.mark.parametrize("case", ["missing", "no_checkpoint", "other_scenario"])
def test_resume_refusals(tmp_path, capsys, case):
    text = _dump(_doc())
    out = tmp_path / "r.h5"
    if case == "no_checkpoint":
        _started_file(out, text)
    elif case == "other_scenario":
        _started_file(out, text.replace("chunk_steps = 20", "chunk_steps = 21"))
    before = out.read_bytes() if out.exists() else None
    rc = _run(tmp_path, text, "--out", str(out), "--resume")
    err = capsys.readouterr().err
    assert rc == 2 and len(err.splitlines()) == 1 and "Traceback" not in err
    expected = {"missing": "cannot open the run file to resume",
                "no_checkpoint": "no checkpoint to resume from; pass --overwrite",
                "other_scenario": "written for a different scenario text"}[case]
    assert err.startswith(f"viscoroll run: error: {out}: ") and expected in err, err
    assert (out.read_bytes() if out.exists() else None) == before


def test_resume_on_another_grid_layout_is_refused(tmp_path, capsys):
    """A checkpoint on cells other than this version's layout of the scenario (the same
    cell count, 4 cells apart: fig2.toml's file from before the window's rounding,
    found by an independent review) is refused, one line, exit 2, the file kept; it
    resumed silently on shifted cells (mu_R off by 8.6 %)."""
    import h5py

    text = _dump(_doc())
    out = tmp_path / "r.h5"
    assert _run(tmp_path, text, "--out", str(out), "--quiet") == 0
    capsys.readouterr()
    with h5py.File(out, "r+") as f:     # as a run stopped after its last checkpoint
        f.attrs["complete"] = False
    good = out.read_bytes()
    with h5py.File(out, "r+") as f:
        x = f["x_m"][()]
        f["x_m"][...] = x - 4 * (x[1] - x[0])
    before = out.read_bytes()
    assert _run(tmp_path, text, "--out", str(out), "--resume", "--quiet") == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "cell centres x_m differs" in err and "--overwrite" in err, err
    assert out.read_bytes() == before
    out.write_bytes(good)                # the same layout: resumed (the check can pass)
    assert _run(tmp_path, text, "--out", str(out), "--resume", "--quiet") == 0, capsys.readouterr().err


def test_out_that_is_the_scenario_itself_is_refused(tmp_path, capsys):
    """`viscoroll run s.toml --out s.toml --overwrite` would replace the scenario with
    the run file (a new-user finding): exit 2, one line, the scenario kept."""
    from pathlib import Path

    scn = tmp_path / "s.toml"
    scn.write_text((Path(__file__).resolve().parents[1] / "scenarios" / "start-up.toml").read_text())
    text = scn.read_text()
    assert main(["run", str(scn), "--out", str(scn), "--overwrite", "--quiet"]) == 2
    assert "is the scenario file itself" in capsys.readouterr().err
    assert scn.read_text() == text


def test_an_existing_out_is_refused_at_once(tmp_path):
    """An existing --out without --overwrite or --resume: exit 2 before JAX is even
    imported (a new user waited 3 s for this refusal)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "r.h5"
    out.write_bytes(b"")
    code = ("import sys; from transient.cli import main; s = main(sys.argv[1:]); "
            "print('jax' in sys.modules); sys.exit(s)")
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    res = subprocess.run([sys.executable, "-c", code, "run", str(root / "scenarios" / "start-up.toml"),
                          "--out", str(out)], capture_output=True, text=True, env=env, timeout=120)
    assert res.returncode == 2 and "run file exists" in res.stderr, res.stderr
    assert res.stdout.strip() == "False"


def test_out_in_a_folder_where_no_file_can_be_made(tmp_path, capsys, monkeypatch):
    """A folder that passes the permission test but takes no file (as root: /proc, a
    read-only mount) is refused at once, naming it (a run said "0 B free" and a sweep
    printed HDF5's raw message: a new user's finding)."""
    import errno
    import tempfile

    def no_file(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkstemp", no_file)
    out = tmp_path / "r.h5"
    assert _run(tmp_path, _doc(), "--out", str(out)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"viscoroll run: error: --out {out}: cannot create a file in the folder "
                   f"{tmp_path}: Read-only file system"], err


def test_a_slow_roll_warns_of_its_long_step_and_its_short_stretch(tmp_path, capsys):
    """At 1 mm/s the step (set from the peak speed) is longer than the load ramp, and the
    last stretch rolls a fiftieth of a contact width: both warned before the run (a new
    user's run silently swallowed the ramp and failed its closing check, exit 0)."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "scenarios" / "start-up.toml").read_text()
    text = re.sub(r"(?m)^velocity_m_per_s\s*=.*$",
                  "velocity_m_per_s = [0.0, 0.0, 0.0, 0.001, 0.001]", text)
    assert _run(tmp_path, text, "--dry-run") == 0
    err = capsys.readouterr().err
    assert "warning: time step longer than a segment of the motion table: dt = 0.0483 s" in err, err
    assert "warning: the last constant stretch rolls 0.018 contact widths" in err, err
    scn = str(Path(__file__).resolve().parents[1] / "scenarios" / "start-up.toml")
    assert main(["run", scn, "--dry-run"]) == 0          # the bundled start-up: neither
    err = capsys.readouterr().err
    assert "segment of the motion table" not in err and "constant stretch rolls" not in err


@pytest.mark.parametrize("command", [["plot", "run.h5"], ["figures"], ["study", "convergence", "s.toml"]])
def test_output_folders_are_checked_first_naming_out(tmp_path, capsys, monkeypatch, command):
    """plot, figures and study --out DIR: a file in the way, or a folder that takes no
    file, is one line naming --out, exit 2, before any work and creating nothing (they
    printed "[Errno 2] No such file or directory" without the option: a new user)."""
    import errno
    import tempfile

    blocker = tmp_path / "afile"
    blocker.write_text("x")
    assert main([*command, "--out", str(blocker / "plots")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"viscoroll {command[0]}: error: --out {blocker / 'plots'}: cannot create the "
                   f"folder: Not a directory ({blocker} is a file)"], err

    def no_file(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkstemp", no_file)
    assert main([*command, "--out", str(tmp_path / "new" / "plots")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"viscoroll {command[0]}: error: --out {tmp_path / 'new' / 'plots'}: cannot "
                   f"create files in {tmp_path}: Read-only file system"], err
    assert not (tmp_path / "new").exists()
