"""Issue 13 (acceptance run): output paths that cannot be written, `viscoroll check`'s
tolerances and exit status, the exact dwell, the contact-vs-radius warning with the
layer, CLI details (help texts, resume). Runs are tiny (12 cells per contact)."""

from __future__ import annotations

import json
import math
import os
import re

import numpy as np
import pytest

from transient.cli import main
from transient.scenario import parse_scenario
from transient.validity import dwell_time_s

from transient_cases import R, load_of, scenario_text
from transient_cases import doc_with as _doc
from transient_cases import toml_dump as _dump


# --- item 4: the dwell from the motion table exactly -----------------------------------

def _constant(V, t_end, a_table=None):
    return parse_scenario(scenario_text(time_s=[0.0, t_end], load_W=[1e-5, 1e-5],
                                        velocity=[V, V], tangential=[0, 0], C=0.1, K=10.0,
                                        V_ref=abs(V) or 0.1))


@pytest.mark.parametrize("t_end", [0.02, 10.0])
def test_dwell_at_constant_speed_is_4a_over_3V_whatever_the_run_length(t_end):
    # one pass at constant V: int (1 - (V t/a)^2)_+ dt = (4/3) a/V exactly; the sampled
    # estimate (1500 samples) gave 6.7 ms for a 10 s run instead of 0.67 ms
    s, a = _constant(0.1, t_end), 5e-5
    assert dwell_time_s(s, a) == pytest.approx(4 / 3 * a / 0.1, rel=1e-9)


def _G(c):
    """int (1 - (c - u^2)^2) du over u^2 < 1 + c, for 0 <= c <= 1 (a parabolic approach
    X_c = X* - A s^2 seen from X = X* - c a, in units of s0 = sqrt(a/A))."""
    r = np.sqrt(1 + c)
    return 2 * ((1 - c * c) * r + 2 * c * r**3 / 3 - r**5 / 5)


def test_dwell_of_a_deceleration_to_rest_is_exact():
    # V falls linearly 0.1 -> 0 over 5 ms (X_c = X* - 10 s^2 before the stop), then rests
    # 3 ms at X*: F(X* - c a) = 3 ms (1 - c^2) + s0 G(c)/2, s0 = sqrt(a/10); its maximum
    # lies behind X* (c > 0)
    T = [0.0, 0.005, 0.008]
    s = parse_scenario(scenario_text(time_s=T, load_W=[1e-5] * 3, velocity=[0.1, 0.0, 0.0],
                                     tangential=[0] * 3, C=0.1, K=10.0, V_ref=0.1))
    a = 2e-5
    c = np.linspace(0.0, 1.0, 1_000_001)
    F = 0.003 * (1 - c * c) + math.sqrt(a / 10.0) * _G(c) / 2
    assert F.argmax() > 0
    assert dwell_time_s(s, a) == pytest.approx(F.max(), rel=1e-6)


def test_dwell_of_a_reversal_finds_the_turning_point():
    # V = 0.1 -> -0.1 over 2 ms: the turning point at t = 1 ms, X* = 0.1 * 1e-3 / 2;
    # near it X_c = X* - 50 (t - 1 ms)^2. With X = X* - c a and s0 = sqrt(a/50):
    # F = s0 G(c), G(c) = int (1 - (c - u^2)^2) du over u^2 < 1 + c (c >= 0)
    #   = 2 [(1 - c^2) r + 2 c r^3/3 - r^5/5], r = sqrt(1 + c); G(0) = 8/5 at X* itself
    s = parse_scenario(scenario_text(time_s=[0.0, 0.002], load_W=[1e-5] * 2,
                                     velocity=[0.1, -0.1], tangential=[0] * 2, C=0.1, K=10.0,
                                     V_ref=0.1))
    a = 1e-6
    G = _G(np.linspace(0.0, 1.0, 1_000_001))
    assert G[0] == pytest.approx(1.6) and G.max() > 1.2 * G[0]
    assert dwell_time_s(s, a) == pytest.approx(math.sqrt(a / 50.0) * G.max(), rel=1e-6)


# --- item 5: the contact with the layer against the radius -----------------------------

def test_soft_layer_warns_that_the_contact_is_not_small_against_the_radius():
    from transient.model import build_model
    from transient.validity import validity_warnings

    def warnings_for(modulus):
        doc = _doc(layer__normal_modulus_Pa=modulus, cylinder__radius_m=0.02)
        s = parse_scenario(_dump(doc))
        model, disc = build_model(s)
        return [w for w in validity_warnings(s, model, disc) if "against the radius" in w], disc

    w, disc = warnings_for(10.0)  # a layer modulus in the wrong unit (10 Pa, not GPa)
    assert len(w) == 1, w
    a = max(disc.a_est_m, disc.a_max_m)
    assert a > 0.1 * 0.02
    assert f"a = {a:.3g} m = {a / 0.02:.3g} R" in w[0]
    assert warnings_for(3.6e9)[0] == []  # the intended 3.6 GPa: a/R = 0.02


# --- item 3: `viscoroll check`: tolerances, pass/fail, exit status -----------------------

@pytest.fixture(scope="module")
def elastic_run(tmp_path_factory):
    """A free-rolling run over an elastic layer (no dashpots): steady mu_R = 0."""
    d = tmp_path_factory.mktemp("check")
    doc = _doc(layer__normal_viscosity_Pa_s=math.inf, layer__shear_viscosity_Pa_s=math.inf,
               motion__tangential_force_N_per_m=[0.0, 0.0, 0.0],
               motion__time_s=[0.0, 0.005, 0.03])
    (d / "s.toml").write_text(_dump(doc))
    assert main(["run", str(d / "s.toml"), "--out", str(d / "r.h5"), "--quiet"]) == 0
    return d / "r.h5"


def test_check_uses_absolute_measures_where_steady_is_zero(elastic_run, capsys):
    capsys.readouterr()
    rc = main(["check", str(elastic_run), "--json"])
    v = json.loads(capsys.readouterr().out)
    assert rc == 0 and v["passed"] is True
    assert abs(v["mu_R_steady"]) < 1e-12          # elastic: symmetric pressure
    assert v["mu_R_rel"] is None                  # no relative error of ~0 (was 8e10)
    assert v["mu_R_err"] == pytest.approx(abs(v["mu_R_abs"]) / v["D_steady"])
    assert v["mu_R_err"] < 1e-3 and v["mu_R_pass"] is True
    for q in ("D", "L", "delta_max", "mu_R", "pressure_L2", "creepage"):
        assert set(f"{q}_{k}" for k in ("err", "tol", "pass")) <= set(v), q
        assert v[f"{q}_pass"] == (v[f"{q}_err"] <= v[f"{q}_tol"])
    # the old keys stay; the creepage is `creepage_*`, `delta_*` kept (deprecated)
    for k in ("D_rel", "L_abs", "delta_max_rel", "pressure_L2_rel", "delta_abs"):
        assert k in v
    assert v["delta_abs"] == v["creepage_abs"] and "delta_max_transient" in v


def test_check_fails_with_exit_1_and_names_the_figure(elastic_run, tmp_path, capsys):
    import shutil

    import h5py

    bad = tmp_path / "bad.h5"
    shutil.copy(elastic_run, bad)
    with h5py.File(bad, "r+") as f:   # a moment 1% of D w R off: mu_R fails
        w = f["normal_load_N_per_m"][-1]
        D = json.loads(_check_json(elastic_run, capsys))["D_steady"]
        f["moment_N"][:] = f["moment_N"][:] + 0.02 * D * w * R_of(f)
    capsys.readouterr()
    assert main(["check", str(bad)]) == 1
    out = capsys.readouterr().out
    row = [ln for ln in out.splitlines() if ln.startswith("mu_R")]
    assert len(row) == 1 and row[0].endswith("FAIL"), out
    assert "FAILED: mu_R" in out
    assert "Delta_max, layer penetration" in out and "creepage (V - omega R)/V" in out
    assert main(["check", str(bad), "--json"]) == 1
    v = json.loads(capsys.readouterr().out)
    assert v["passed"] is False and v["mu_R_pass"] is False and v["D_pass"] is True


def _check_json(path, capsys) -> str:
    capsys.readouterr()
    main(["check", str(path), "--json"])
    return capsys.readouterr().out


def R_of(f) -> float:
    return parse_scenario(str(f.attrs["scenario_toml"])).problem.radius_m


# --- item 2: output paths that cannot be written: exit 2, one line ---------------------

def _one_error_line(capsys, command, path):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"viscoroll {command}: error: ") and str(path) in lines[0], err
    assert "Traceback" not in err and "flags" not in err
    return lines[0]


def test_unwritable_outputs_exit_2_with_one_line(elastic_run, tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    bad = blocker / "sub"                       # a file used as a folder
    scen = tmp_path / "s.toml"
    scen.write_text(_dump(_doc()))
    capsys.readouterr()
    assert main(["run", str(scen), "--out", str(bad / "r.h5"), "--quiet"]) == 2
    assert "Not a directory" in _one_error_line(capsys, "run", bad)
    assert main(["plot", str(elastic_run), "--out", str(bad)]) == 2
    assert "Not a directory" in _one_error_line(capsys, "plot", bad)
    assert main(["figures", "--out", str(bad), "--only", "fig2_pressure"]) == 2
    assert "Not a directory" in _one_error_line(capsys, "figures", bad)
    assert main(["study", "convergence", str(scen), "--out", str(bad)]) == 2
    assert "Not a directory" in _one_error_line(capsys, "study", bad)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_exit_2(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    scen = tmp_path / "s.toml"
    scen.write_text(_dump(_doc()))
    try:
        capsys.readouterr()
        assert main(["run", str(scen), "--out", str(ro / "r.h5"), "--quiet"]) == 2
        assert "permission denied" in _one_error_line(capsys, "run", ro).lower()
    finally:
        ro.chmod(0o700)


def test_run_creates_a_missing_output_folder_like_plot(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text(_dump(_doc(motion__time_s=[0.0, 0.005, 0.01])))
    out = tmp_path / "new" / "deeper" / "r.h5"
    assert main(["run", str(scen), "--out", str(out), "--quiet"]) == 0
    assert out.is_file()


# --- item 6: one step's quantities at one time (a locked, decelerating cylinder) --------

def test_locked_cylinder_has_zero_surface_speed_and_unit_creepage(tmp_path):
    from transient.runner import simulate

    # free rolling, then the cylinder locks (V - omega R = V) and decelerates to rest
    V = [0.1, 0.1, 0.1, 0.05, 0.0, 0.0]
    T = [0.0, 0.002, 0.004, 0.006, 0.008, 0.009]
    text = scenario_text(time_s=T, load_W=[0.0] + [1e-5] * 5, velocity=V,
                         slip=[0.0, 0.0, 0.1, 0.05, 0.0, 0.0], C=0.1, K=10.0, C1=0.26,
                         K1=26.0, numerics=dict(cells_per_contact=12),
                         output=dict(chunk_steps=64, field_interval_s=0.009))
    res = simulate(parse_scenario(text))
    s, t = res.series, res.series["time_s"]
    locked = (t >= 0.004 - 1e-12)
    assert np.all(s["omega_R_m_per_s"][locked] == 0.0)   # was -a dt/2 = -1.2e-4 m/s
    moving = locked & (s["velocity_m_per_s"] > 0)
    assert moving.sum() >= 5
    creep = s["slip_velocity_m_per_s"][moving] / s["velocity_m_per_s"][moving]
    np.testing.assert_allclose(creep, 1.0, rtol=1e-12)   # no spike at the last moving step
    np.testing.assert_allclose(s["velocity_m_per_s"], np.interp(t, T, V), rtol=0, atol=1e-15)


# --- item 8: CLI and format details ------------------------------------------------------

def _help(capsys, *argv) -> str:
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main([*argv, "--help"])
    return capsys.readouterr().out


def test_help_texts(capsys):
    from steady.figures import FIGURES
    from steady.normal import DEFAULT_N

    assert "%%" not in _help(capsys, "study", "convergence")
    h = _help(capsys, "steady")
    assert "DEFAULT_N" not in h and f"(default {DEFAULT_N})" in h
    h = " ".join(_help(capsys, "figures").split())
    assert all(n in h for n in FIGURES)
    h = _help(capsys, "check")
    assert "exit status 0 when all pass, 1 when one fails" in " ".join(h.split())


def test_datasets_have_long_names_and_checkpoint_units(elastic_run):
    import h5py

    with h5py.File(elastic_run, "r") as f:
        for name, d in f.items():
            if isinstance(d, h5py.Dataset):
                assert d.attrs.get("long_name"), name
                assert len(d.attrs["long_name"]) <= 40, name
        assert "checkpoint" in f
        for name, d in f["checkpoint"].items():
            assert d.attrs.get("units") and d.attrs.get("description"), name


def test_resume_ignores_comments_and_says_where_it_resumes(tmp_path, capsys):
    from test_reliability import KILL_TEXT  # noqa: F401 (same module layout)
    from transient.output import RunWriter, read_run

    doc = _doc(motion__time_s=[0.0, 0.005, 0.02], motion__tangential_force_N_per_m=[0.0] * 3)
    text = _dump(doc)
    scn = tmp_path / "s.toml"
    scn.write_text(text)
    out = tmp_path / "r.h5"
    capsys.readouterr()
    assert main(["run", str(scn), "--out", str(out), "--quiet"]) == 0
    fresh = capsys.readouterr().out
    table = fresh[fresh.index("steady state vs `steady`"):]
    with __import__("h5py").File(out, "r+") as f:   # as if interrupted after a checkpoint
        f.attrs["complete"] = False
        step = int(f["checkpoint"].attrs["step"])
    scn.write_text("# a comment added after the run\n" + text.replace("\n[", "\n# more\n[", 1))
    assert main(["run", str(scn), "--out", str(out), "--resume", "--quiet"]) == 0
    cap = capsys.readouterr()
    assert f"resuming {out} at step {step} of " in cap.err
    assert read_run(out).complete
    # the resumed run ends with the check of the whole file, as a fresh run does (a new
    # user's resumed run printed none): the same history, the same table
    assert cap.out[cap.out.index("steady state vs `steady`"):] == table


def test_interrupt_message_on_its_own_line(tmp_path, capsys, monkeypatch):
    import transient.runner as runner

    def interrupted(*a, **k):
        import sys
        sys.stderr.write("\r[####      ]  13.0%  step 5/40")   # the progress bar's line
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "simulate", interrupted)
    scn = tmp_path / "s.toml"
    scn.write_text(_dump(_doc()))
    capsys.readouterr()
    assert main(["run", str(scn), "--out", str(tmp_path / "r.h5")]) == 130
    err = capsys.readouterr().err
    last = err.split("\r")[-1].splitlines()
    assert last[0].startswith("[") and last[1].startswith("viscoroll run: interrupted"), err


def test_study_law_text_says_why_instead_of_none():
    from transient.study import law_text

    none = dict(De=[0.5], s=[3.0], s0=None, s1=None, slope=None)
    assert "None" not in law_text(none) and "two are needed" in law_text(none)
    one = dict(De=[0.5, 0.5], s=[3.0, 3.0], s0=3.0, s1=0.0, slope=None)
    assert "None" not in law_text(one) and "not defined" in law_text(one)
    ok = dict(De=[0.5, 2.0], s=[3.0, 6.0], s0=2.0, s1=2.0, slope=0.5)
    assert "log-log slope 0.5" in law_text(ok)


# --- item 7: snapshot times from the motion table, --at ----------------------------------

def _bundled(name):
    from pathlib import Path

    from transient.scenario import load_scenario
    return load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / f"{name}.toml")


def test_motion_events_and_default_snapshot_times():
    from transient.plot import _default_times, motion_events

    su = _bundled("start-up")   # load ramp 0-5 ms at rest, dwell to 10 ms, accelerate to 20 ms
    ev = motion_events(su)
    assert ev["full-load"] == [0.005] and ev["dwell-end"] == [0.010]
    assert ev["rolling-start"] == [0.020] and ev["steady-end"] == [0.145]
    t = _default_times(su, 6)
    # the dwell (its start and end) and the approach (the acceleration's middle and end),
    # not only times on the steady line
    assert {0.005, 0.010, 0.015, 0.020, 0.145} <= set(t) and len(t) <= 6
    br = _bundled("braking")
    assert motion_events(br)["steady-end"] == [0.1]        # the free rolling before the brake
    assert set(_default_times(br, 6)) == {0.006, 0.1, 0.125, 0.135, 0.185, 0.195}


def test_at_parses_times_and_events_and_names_bad_values():
    from transient.plot import parse_at

    su = _bundled("start-up")
    assert parse_at("0.003, dwell-end,end", su) == [0.003, 0.010, 0.145]
    with pytest.raises(ValueError, match=r"--at 'bogus': not a time \[s\] or an event"):
        parse_at("bogus", su)
    with pytest.raises(ValueError, match=r"--at 9: time 9 s outside the run, 0 to 0.145 s"):
        parse_at("9", su)
    # every bad item named, not the first alone (a new user's finding)
    with pytest.raises(ValueError) as exc:
        parse_at("bogus, 0.01, 9, dwell-end, -1", su)
    assert len(exc.value.problems) == 3
    assert ["'bogus'" in exc.value.problems[0], "9 s" in exc.value.problems[1],
            "-1 s" in exc.value.problems[2]] == [True] * 3


@pytest.fixture
def interactive_sigint():
    """SIGINT with Python's default handler, as in a terminal: a test run started in the
    background by a shell without job control (CI scripts, nohup) inherits SIGINT
    ignored, and then neither Ctrl-C nor these tests' SIGINT does anything."""
    import signal

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def test_ctrl_c_during_a_chunk_finishes_that_chunk_and_stops_there(tmp_path, monkeypatch,
                                                                    interactive_sigint):
    # a Ctrl-C (SIGINT) while the second chunk's series is being written: the run
    # finishes that chunk (its series, fields and checkpoint) and then stops with
    # RunInterrupted; the file ends on the checkpoint's step and resumes from it.
    # Python's own handler raised inside whatever ran when the signal landed (here the
    # writer: the second chunk was lost; inside a finaliser the exception was only
    # printed as "ignored" and the run went on: the new-user finding)
    import signal

    from transient.output import RunWriter, read_run
    from transient.runner import RunInterrupted, run_to_file

    calls = []
    orig = RunWriter.append_series

    def append(self, si):
        calls.append(len(si["time_s"]))
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)
        return orig(self, si)

    monkeypatch.setattr(RunWriter, "append_series", append)
    scn = parse_scenario(_dump(_doc()))
    out = tmp_path / "r.h5"
    with pytest.raises(RunInterrupted) as info:
        run_to_file(scn, out, check=False)
    assert info.value.has_checkpoint
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    assert len(calls) == 2
    r = read_run(out)
    assert not r.complete
    assert len(r.time_s) == sum(calls) == r.checkpoint_step
    monkeypatch.setattr(RunWriter, "append_series", orig)
    run_to_file(scn, out, resume=True, check=False)
    assert read_run(out).complete


@pytest.mark.slow
def test_ctrl_c_in_a_real_process_stops_the_run_at_a_chunk_boundary(tmp_path):
    # the new-user run: SIGINT to `viscoroll run` in the middle of its chunks; it must
    # stop (exit 130, not run on to the end) and leave a file that ends on its checkpoint
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from test_reliability import KILL_TEXT
    from transient.output import read_run

    root = Path(__file__).resolve().parents[1]
    scn, out = tmp_path / "s.toml", tmp_path / "r.h5"
    scn.write_text(KILL_TEXT)
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    # Python's SIGINT handler in the child, as in a terminal (a test run started in the
    # background inherits SIGINT ignored, and so would the child)
    code = ("import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
            "from transient.cli import console; console()")
    proc = subprocess.Popen([sys.executable, "-c", code, "run", str(scn), "--out", str(out)],
                            cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    buf, t0 = b"", time.monotonic()
    try:
        while not re.search(rb"step (\d+)/", buf):
            assert time.monotonic() - t0 < 300, "no progress"
            chunk = os.read(proc.stderr.fileno(), 4096)
            assert chunk, f"the run ended before the interrupt: {buf[-500:]!r}"
            buf += chunk
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=120)
    finally:
        proc.kill()
    err = (buf + rest).decode()
    assert proc.returncode == 130, err[-800:]
    assert "stopping after this chunk" in err and "interrupted; resume with --resume" in err
    r = read_run(out)
    assert not r.complete and len(r.time_s) == r.checkpoint_step
    steps = [int(m) for m in re.findall(r"step (\d+)/(\d+)", err)[-1]]
    assert steps[0] < steps[1]


@pytest.mark.parametrize("command", ["check", "plot"])
def test_unreadable_input_file_is_one_plain_line(tmp_path, capsys, command):
    # a missing file, a folder, a text file: exit 2 and one line that says which, with
    # none of HDF5's error stack ("Unable to synchronously open file", flags, errno)
    cases = {"missing.h5": "no such file", "folder.h5": "is a folder",
             "text.h5": "not an HDF5 file"}
    (tmp_path / "folder.h5").mkdir()
    (tmp_path / "text.h5").write_text("hello\n")
    for name, why in cases.items():
        argv = [command, str(tmp_path / name)]
        if command == "plot":
            argv += ["--out", str(tmp_path / "pics")]
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and why in err[0] and name in err[0], err
        assert "synchronously" not in err[0] and "flags" not in err[0], err


def test_resume_of_a_file_on_another_grid_is_refused_in_one_line(tmp_path, capsys, monkeypatch):
    # a run file whose checkpoint lies on another grid (a version before the grid's
    # shape buckets, here imitated by another bucket): one line and exit 2, not a
    # shape error from inside JAX; the file is left as it was (incomplete, resumable
    # by the version that wrote it)
    import h5py

    import transient.model as tmodel
    from transient.output import read_run

    scn = tmp_path / "s.toml"
    scn.write_text(_dump(_doc()))
    out = tmp_path / "r.h5"
    assert main(["run", str(scn), "--out", str(out), "--quiet"]) == 0
    with h5py.File(out, "r+") as f:   # as if interrupted after a checkpoint
        f.attrs["complete"] = False
    before = read_run(out)
    monkeypatch.setattr(tmodel, "bucket", lambda n: n + 8)
    capsys.readouterr()
    assert main(["run", str(scn), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cells" in err[0] and "--overwrite" in err[0], err
    after = read_run(out)
    assert not after.complete and after.checkpoint_step == before.checkpoint_step
    assert np.array_equal(after.time_s, before.time_s[: len(after.time_s)])
