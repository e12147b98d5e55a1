"""The HDF5 run file (transient/output.py; issue 4.3, 6.3, 6.5)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from transient.output import FIELDS, SERIES, RunExistsError, RunWriter, read_run

ROOT = Path(__file__).resolve().parents[1]
N_GRID = 257
ROWS = 40  # series rows per chunk
GROUPS = dict(K=1.5, C=0.1, K1=2.0, C1=0.3, beta=0.0, W=1e-3, mu=0.3)
TOML = "[cylinder]\nradius_m = 0.05\n"


def chunk(c: int, rows: int = ROWS, n_grid: int = N_GRID):
    """Deterministic data of chunk c: every series and one field snapshot."""
    t = (c * rows + np.arange(rows)) * 1e-3
    ser = {n: np.sin(t * (j + 1)) for j, n in enumerate(SERIES) if SERIES[n][1] == "f8"}
    ser["time_s"] = t
    ser["iterations_normal"] = (np.arange(rows) + c) % 7
    ser["iterations_tangential"] = np.full(rows, c)
    x = np.linspace(-1, 1, n_grid)
    fields = {n: np.cos(x * (j + 1) + c)[None, :] for j, n in enumerate(FIELDS)
              if FIELDS[n][1] == "f8"}
    fields["stick_mask"] = (np.cos(x + c) > 0)[None, :]
    state = dict(z_n=np.cos(x + c), tau=np.sin(x * c), step=np.int64(c))
    return t, ser, t[:1], fields, state


def write(path, n_chunks: int, *, checkpoint=True, start=0, writer=None):
    w = writer or RunWriter(path, scenario_text=TOML, version="0.1.0", groups=GROUPS,
                            x_m=np.linspace(-1, 1, N_GRID), attrs=dict(grid="uniform"))
    for c in range(start, start + n_chunks):
        t, ser, ft, fields, state = chunk(c)
        w.append_series(ser)
        w.append_fields(ft, fields)
        if checkpoint:
            w.write_checkpoint(c, float(t[-1]), state)
        else:
            w.flush()
    return w


def expected(n_chunks: int):
    parts = [chunk(c) for c in range(n_chunks)]
    ser = {n: np.concatenate([p[1][n] for p in parts]) for n in parts[0][1]}
    fld = {n: np.concatenate([p[3][n] for p in parts]) for n in parts[0][3]}
    return ser, np.concatenate([p[2] for p in parts]), fld


def assert_run_equals(run, n_chunks: int):
    ser, ft, fld = expected(n_chunks)
    np.testing.assert_array_equal(run.time_s, ser.pop("time_s"))
    assert set(run.series) == set(ser)
    for n in ser:
        np.testing.assert_array_equal(run.series[n], ser[n], err_msg=n)
        assert run.series[n].dtype == np.dtype(SERIES[n][1])
    np.testing.assert_array_equal(run.field_time_s, ft)
    for n in fld:
        np.testing.assert_array_equal(run.fields[n], fld[n].astype(FIELDS[n][1]), err_msg=n)


def test_round_trip(tmp_path):
    p = tmp_path / "run.h5"
    w = write(p, 2)
    t, ser, ft, fields, state = chunk(2)
    # integral floats are accepted for integer series (cast exactly)
    w.append_series(dict(ser, iterations_tangential=ser["iterations_tangential"] * 1.0))
    w.append_fields(ft, fields)
    w.write_checkpoint(2, float(t[-1]), state)
    w.close(complete=True)
    run = read_run(p)
    assert_run_equals(run, 3)
    np.testing.assert_array_equal(run.x_m, np.linspace(-1, 1, N_GRID))
    assert run.complete and run.scenario_text == TOML and run.version == "0.1.0"
    assert run.groups == GROUPS and run.attrs["grid"] == "uniform"
    assert run.checkpoint_step == 2
    with h5py.File(p) as f:  # every dataset describes itself
        for n, d in f.items():
            if isinstance(d, h5py.Dataset):
                assert d.attrs["units"] and d.attrs["description"], n


def test_opens_with_xarray(tmp_path):
    xr = pytest.importorskip("xarray")
    p = tmp_path / "run.h5"
    write(p, 2).close(complete=True)
    for kw in ({}, {"phony_dims": "sort"}):
        with xr.open_dataset(p, engine="h5netcdf", **kw) as ds:
            assert ds["pressure_Pa"].dims == ("field_time_s", "x_m")
            assert ds["position_m"].dims == ("time_s",)
            assert ds.sizes["time_s"] == 2 * ROWS and ds.sizes["x_m"] == N_GRID
            assert ds["moment_N"].attrs["units"] == "N m/m"
            np.testing.assert_array_equal(ds["x_m"].values, np.linspace(-1, 1, N_GRID))
            np.testing.assert_array_equal(ds["velocity_m_per_s"].values,
                                          expected(2)[0]["velocity_m_per_s"])
            assert bool(ds.attrs["complete"]) and ds.attrs["groups_K"] == 1.5


def test_nan_and_bad_appends_refused(tmp_path):
    p = tmp_path / "run.h5"
    w = write(p, 1)
    t, ser, ft, fields, state = chunk(1)
    bad = dict(ser, approach_m=ser["approach_m"].copy())
    bad["approach_m"][7] = np.nan
    with pytest.raises(ValueError, match=r"series 'approach_m': non-finite value at row 47"):
        w.append_series(bad)
    bad_f = dict(fields, shear_Pa=fields["shear_Pa"].copy())
    bad_f["shear_Pa"][0, 3] = np.inf
    with pytest.raises(ValueError, match=r"fields 'shear_Pa': non-finite value at row 1"):
        w.append_fields(ft, bad_f)
    with pytest.raises(ValueError, match=r"checkpoint 'z_n': non-finite"):
        w.write_checkpoint(1, 0.1, dict(state, z_n=np.full(3, np.nan)))
    with pytest.raises(ValueError, match=r"unknown name\(s\) \['speed'\]"):
        w.append_series(dict(ser, speed=ser["time_s"]))
    with pytest.raises(ValueError, match=r"missing \['moment_N'\]"):
        w.append_series({k: v for k, v in ser.items() if k != "moment_N"})
    with pytest.raises(ValueError, match=r"'iterations_normal': integer data expected; row 2"):
        w.append_series(dict(ser, iterations_normal=np.array([1.0, 2.0, 2.5] + [0.0] * 37)))
    with pytest.raises(ValueError, match="strictly increasing"):
        w.append_series(chunk(0)[1])
    with pytest.raises(ValueError, match=r"shape \(1, 3\), expected \(1, 257\)"):
        w.append_fields(ft, {n: a[:, :3] for n, a in fields.items()})
    w.close(complete=False)
    run = read_run(p)  # nothing of the refused appends was written
    assert_run_equals(run, 1)
    assert not run.complete


def test_overwrite_refused_unless_asked(tmp_path):
    p = tmp_path / "run.h5"
    write(p, 1).close(complete=True)
    with pytest.raises(RunExistsError, match="--overwrite .* --resume"):
        write(p, 1)
    assert isinstance(RunExistsError("x"), ValueError)  # the CLI turns it into exit 2
    assert_run_equals(read_run(p), 1)
    # an overwrite that wrote nothing leaves the finished file as it was (issue 13.1)
    RunWriter(p, scenario_text=TOML, version="0", groups={}, x_m=[0.0, 1.0],
              overwrite=True).close(complete=False)
    assert_run_equals(read_run(p), 1) and read_run(p).complete
    assert sorted(os.listdir(tmp_path)) == ["run.h5"]  # no temporary or lock file left
    # one that wrote rows replaces it, complete or not
    w = RunWriter(p, scenario_text=TOML, version="0", groups={}, x_m=[0.0, 1.0], overwrite=True)
    w.append_series({"time_s": np.array([0.5])})
    assert read_run(p).complete  # the old file until the new one is closed or checkpointed
    w.close(complete=False)
    r = read_run(p)
    assert len(r.time_s) == 1 and not r.complete
    assert sorted(os.listdir(tmp_path)) == ["run.h5"]


def test_resume_truncates_to_checkpoint_and_continues_identically(tmp_path):
    ref = tmp_path / "ref.h5"
    write(ref, 5).close(complete=True)
    p = tmp_path / "run.h5"
    w = write(p, 3)  # checkpoint after chunk 2
    t, ser, ft, fields, _ = chunk(3)  # chunk 3 appended and flushed, no checkpoint
    w.append_series(ser)
    w.append_fields(ft, fields)
    w.close(complete=False)
    assert len(read_run(p).time_s) == 4 * ROWS
    with pytest.raises(ValueError, match="different scenario"):
        RunWriter.resume(p, scenario_text="other")
    w, state, step, t_ck = RunWriter.resume(p, scenario_text=TOML)
    assert step == 2 and t_ck == chunk(2)[0][-1]
    for n, v in chunk(2)[4].items():
        np.testing.assert_array_equal(state[n], v)
    assert (w.series_rows, w.field_rows) == (3 * ROWS, 3)
    write(p, 2, start=3, writer=w).close(complete=True)
    a, b = read_run(ref), read_run(p)
    assert_run_equals(b, 5)
    with pytest.raises(ValueError, match="run is complete"):
        RunWriter.resume(p)


def test_resume_rebuilds_a_file_whose_checkpoint_links_are_broken(tmp_path, monkeypatch):
    """A SIGKILL inside a link update (an older version's checkpoint swap) can leave
    HDF5's group index inconsistent (seen: "Couldn't delete link (record is not in
    B-tree)", "Link iteration failed"). Resume reads the links before any edit and then
    rebuilds the file from its valid rows and checkpoint; the run ends identical."""
    p = tmp_path / "run.h5"
    w = write(p, 3)
    t, ser, ft, fields, _ = chunk(3)  # flushed but not checkpointed: must be dropped
    w.append_series(ser)
    w.append_fields(ft, fields)
    w.close(complete=False)
    with h5py.File(p, "r") as f:  # the group the next checkpoint goes into (the older)
        older = min(("checkpoint", "checkpoint_new"), key=lambda n: int(f[n].attrs["step"]))
    real_iter = h5py.Group.__iter__

    def broken(self):
        if self.name == "/" + older:
            raise RuntimeError("Link iteration failed (incorrect metadata checksum)")
        return real_iter(self)

    monkeypatch.setattr(h5py.Group, "__iter__", broken)
    w, state, step, _ = RunWriter.resume(p, scenario_text=TOML)
    monkeypatch.setattr(h5py.Group, "__iter__", real_iter)
    assert step == 2 and (w.series_rows, w.field_rows) == (3 * ROWS, 3)
    write(p, 2, start=3, writer=w).close(complete=True)
    run = read_run(p)
    assert_run_equals(run, 5)
    assert run.attrs["grid"] == "uniform" and run.groups == GROUPS


def test_checkpoints_change_no_link_after_the_first(tmp_path):
    """The two checkpoint groups take the checkpoints in turn, rewritten in place: after
    the first, which makes both, no link of the file is created or removed (a kill inside the old
    delete-and-rename left the root's link index unreadable, every dataset with it: CI,
    test_sigkill_leaves_a_readable_resumable_file). Each is valid after its write, the
    newer holds the latest step, and resume takes it."""
    p = tmp_path / "run.h5"
    w = write(p, 1)
    created = []
    real_create, real_del = h5py.Group.create_group, h5py.Group.__delitem__
    h5py.Group.create_group = lambda self, *a, **k: created.append(a[0]) or real_create(self, *a, **k)
    h5py.Group.__delitem__ = lambda self, n: created.append(("del", n)) or real_del(self, n)
    try:
        write(p, 4, start=1, writer=w)
    finally:
        h5py.Group.create_group, h5py.Group.__delitem__ = real_create, real_del
    assert created == [], created
    w.close(complete=False)
    with h5py.File(p, "r") as f:
        steps = {n: (int(f[n].attrs["step"]), bool(f[n].attrs["valid"]))
                 for n in ("checkpoint", "checkpoint_new")}
    assert sorted(steps.values()) == [(3, True), (4, True)], steps
    assert read_run(p).checkpoint_step == 4
    assert RunWriter.resume(p, scenario_text=TOML)[2] == 4


@pytest.mark.parametrize("overwrite", [False, True])
def test_a_checkpoint_whose_link_update_fails_rebuilds_the_file(tmp_path, monkeypatch, overwrite):
    """Broken metadata met by a checkpoint's in-place write (as a kill can leave it,
    seen once in test_sigkill_at_many_moments): the checkpoint's arrays are in hand, so
    the writer rebuilds its file from its rows and that checkpoint and goes on writing;
    also while an overwrite's new file waits beside the old one."""
    p = tmp_path / "run.h5"
    if overwrite:
        write(p, 1).close(complete=True)
        w = RunWriter(p, scenario_text=TOML, version="0.1.0", groups=GROUPS,
                      x_m=np.linspace(-1, 1, N_GRID), attrs=dict(grid="uniform"), overwrite=True)
        w = write(p, 2, writer=w)
    else:
        w = write(p, 2)
    real_set, calls = h5py.Dataset.__setitem__, []

    def broken(self, key, value):
        if self.name.startswith("/checkpoint") and not calls:
            calls.append(self.name)
            raise RuntimeError("Can't write data (incorrect metadata checksum)")
        return real_set(self, key, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", broken)
    write(p, 1, start=2, writer=w)
    assert calls, "the injected failure was not met"
    assert w.has_checkpoint and (w.series_rows, w.field_rows) == (3 * ROWS, 3)
    write(p, 2, start=3, writer=w).close(complete=True)
    run = read_run(p)
    assert_run_equals(run, 5)
    assert run.checkpoint_step == 4 and run.attrs["grid"] == "uniform" and run.groups == GROUPS
    assert sorted(os.listdir(tmp_path)) == ["run.h5"], os.listdir(tmp_path)


def test_a_failed_rebuild_leaves_no_copy_and_the_file_resumable(tmp_path, monkeypatch):
    """The rebuild itself failing (a full disk, say) leaves no half-written copy or lock
    file, raises, and the run file resumes from its last checkpoint (an independent
    review of the rebuild fallback)."""
    p = tmp_path / "run.h5"
    w = write(p, 2)
    real_set, real_append = h5py.Dataset.__setitem__, RunWriter.append_series

    def broken(self, key, value):
        if self.name.startswith("/checkpoint") and not self.file.filename.endswith(".rebuild"):
            raise RuntimeError("Can't write data (incorrect metadata checksum)")
        return real_set(self, key, value)

    def full_disk(self, data):
        if self.path.endswith(".rebuild"):
            raise OSError(28, "No space left on device")
        return real_append(self, data)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", broken)
    monkeypatch.setattr(RunWriter, "append_series", full_disk)
    with pytest.raises(OSError, match="No space left"):
        write(p, 1, start=2, writer=w)
    monkeypatch.setattr(h5py.Dataset, "__setitem__", real_set)
    monkeypatch.setattr(RunWriter, "append_series", real_append)
    w.close(complete=False)
    assert sorted(os.listdir(tmp_path)) == ["run.h5"], os.listdir(tmp_path)
    w, state, step, _ = RunWriter.resume(p, scenario_text=TOML)
    assert step >= 1
    write(p, 5 - (step + 1), start=step + 1, writer=w).close(complete=True)
    assert_run_equals(read_run(p), 5)


def test_resume_without_checkpoint_refused(tmp_path):
    p = tmp_path / "run.h5"
    write(p, 2, checkpoint=False).close(complete=False)
    with pytest.raises(ValueError, match="no checkpoint"):
        RunWriter.resume(p)


def test_deterministic_contents(tmp_path):
    paths = [tmp_path / "a.h5", tmp_path / "b.h5"]
    for p in paths:
        write(p, 2).close(complete=True)
        time.sleep(0.01)
    with h5py.File(paths[0]) as f, h5py.File(paths[1]) as g:
        assert sorted(f) == sorted(g)
        a = {k: v for k, v in f.attrs.items() if k != "created_utc"}
        b = {k: v for k, v in g.attrs.items() if k != "created_utc"}
        assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                other = g[name]
                assert obj.dtype == other.dtype and obj[()].tobytes() == other[()].tobytes(), name
                assert dict(obj.attrs).keys() == dict(other.attrs).keys()
        f.visititems(visit)


_KILL_WRITER = r"""
import sys
sys.path.insert(0, {root!r}); sys.path.insert(0, {tests!r})
import test_output as T
w = T.write({path!r}, 0)
c = 0
while True:
    t, ser, ft, fields, state = T.chunk(c)
    w.append_series(ser)
    w.append_fields(ft, fields)
    w.write_checkpoint(c, float(t[-1]), state)
    print(c, flush=True)
    c += 1
"""


def kill_mid_run(path: Path, min_chunks: int, delay_s: float) -> int:
    """Start a writer, let it flush >= min_chunks chunks, SIGKILL it delay_s later.

    Returns the number of chunks it reported flushed before the kill.
    """
    code = _KILL_WRITER.format(root=str(ROOT), tests=str(ROOT / "tests"), path=str(path))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    done = -1
    try:
        while done + 1 < min_chunks:
            line = proc.stdout.readline()
            assert line, "writer died"
            done = int(line)
        time.sleep(delay_s)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    for line in proc.stdout.read().split():  # reported after the delay, before the kill
        done = int(line)
    proc.stdout.close()
    return done + 1


def check_killed_file(path: Path, flushed: int):
    run = read_run(path)
    n = len(run.time_s) // ROWS
    # every flushed chunk is there; at most the one being written beyond
    assert flushed <= n <= flushed + 1, (flushed, n)
    assert len(run.time_s) == n * ROWS and len(run.field_time_s) == n
    assert_run_equals(run, n)
    assert not run.complete
    w, state, step, _ = RunWriter.resume(path)
    assert step >= flushed - 1
    np.testing.assert_array_equal(state["z_n"], chunk(step)[4]["z_n"])
    write(path, 2, start=step + 1, writer=w).close(complete=True)
    assert_run_equals(read_run(path), step + 3)


@pytest.mark.parametrize("delay_s", [0.0, 0.013])
def test_sigkill_leaves_a_readable_resumable_file(tmp_path, delay_s):
    p = tmp_path / "killed.h5"
    flushed = kill_mid_run(p, 3, delay_s)
    check_killed_file(p, flushed)


@pytest.mark.slow
def test_sigkill_at_many_moments(tmp_path):
    rng = np.random.default_rng(0)
    for i in range(60):
        p = tmp_path / f"killed{i}.h5"
        flushed = kill_mid_run(p, 2, float(rng.uniform(0, 0.05)))
        check_killed_file(p, flushed)


def test_docs_list_every_series_and_field():
    doc = (ROOT / "docs" / "formats.md").read_text()
    for n, (units, dtype, _) in {**SERIES, **FIELDS}.items():
        assert f"| `{n}` | {units} | {dtype} |" in doc, n
