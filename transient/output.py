"""The run file: a transient run's time history in HDF5 (writer, reader, resume).

Layout (docs/formats.md is the reference; SI units, names that other tools rely on):

    /                     root attributes: scenario_toml, viscoroll_version,
                          groups_<name> (K, C, K1, C1, beta, W, mu, ...), complete,
                          series_rows, field_rows, format, format_version,
                          created_utc (the only non-deterministic attribute), extras
    /time_s               (n_steps,)   dimension scale [s]
    /<series>             (n_steps,)   on time_s: position_m, velocity_m_per_s, ...
    /x_m                  (n_grid,)    dimension scale: base material points [m], fixed frame
    /field_time_s         (n_snap,)    dimension scale [s]
    /<field>              (n_snap, n_grid) on (field_time_s, x_m): pressure_Pa, ...
    /checkpoint           group: the simulator's state at the last checkpoint

Every dataset carries ``units`` and ``description`` attributes, taken from the
tables `SERIES` and `FIELDS` below (a name missing from them is an error: the file
stays self-describing). The dimension scales are netCDF-4 style, so the file opens
with ``xarray.open_dataset(path, engine="h5netcdf")``.

Robustness (issue 6.3): datasets are chunked and resizable; `RunWriter.flush`
(after every chunk of steps) first flushes the data, then records the row counts in
the root attributes ``series_rows``/``field_rows`` and flushes again. A reader of an
incomplete file trusts only those committed rows. The file is written with HDF5's
default (earliest) file format, whose superblock has no "open for writing" flag, so
a file left by a killed writer opens without h5clear. NaN or inf is never written:
appends are checked before anything is written. This module is numpy/h5py only.

One writer per file (issue 13.1): a writer (new run or resume) first takes an
exclusive lock on the sidecar ``.<name>.lock`` in the file's folder (``flock``: the
operating system drops it when the process dies, SIGKILL included); a second writer
is refused with `RunBusyError` before it touches the file. Replacing an existing
file (``overwrite=True``) writes a temporary ``.<name>.new`` in the same folder and
renames it over the old file (atomic on one file system) at its first checkpoint or
when it is closed, so that a run killed before it holds anything resumable leaves the
old file as it was.

Fields are stored chunked and compressed (gzip with byte shuffle, readable by every
HDF5/netCDF-4 reader): the cells away from the contact hold zeros, so the file grows
with what the fields carry rather than with the grid.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import os
from dataclasses import dataclass
from typing import Mapping

import h5py
import numpy as np

__all__ = [
    "SERIES",
    "FIELDS",
    "RunWriter",
    "Run",
    "RunExistsError",
    "RunBusyError",
    "read_run",
    "open_for_reading",
]

FORMAT = "viscoroll-run"
FORMAT_VERSION = 1

# name: (units, dtype, description). Frames: "fixed" = base frame X; edges and
# zones are given relative to the cylinder centre (moving frame x = X - X_c).
SERIES: dict[str, tuple[str, str, str]] = {
    "time_s": ("s", "f8", "time since the start of the run"),
    "position_m": ("m", "f8", "cylinder centre X_c in the fixed (base) frame; X_c(0) = 0"),
    "velocity_m_per_s": ("m/s", "f8", "cylinder velocity V = dX_c/dt"),
    "omega_R_m_per_s": ("m/s", "f8", "cylinder surface speed omega R"),
    "slip_velocity_m_per_s": ("m/s", "f8", "rigid slip velocity V - omega R (docs/model.md section 2)"),
    "normal_load_N_per_m": ("N/m", "f8", "normal load w per unit length"),
    "tangential_force_N_per_m": ("N/m", "f8",
                                 "tangential force Q = integral of tau dX, the shear the "
                                 "cylinder exerts on the base, positive in +X"),
    "moment_N": ("N m/m", "f8", "moment m per unit length about the cylinder axis "
                 "(paper eq. 4.1: M = 2m/(pi E* R^2))"),
    "rolling_friction_coefficient": ("1", "f8", "mu_R = m/(w R) = M/W (docs/model.md section 3)"),
    "contact_left_m": ("m", "f8", "trailing (-x) contact edge relative to the centre"),
    "contact_right_m": ("m", "f8", "leading (+x) contact edge relative to the centre"),
    "stick_left_m": ("m", "f8", "left edge of the largest stick zone relative to the "
                     "centre (equal to stick_right_m when there is none)"),
    "stick_right_m": ("m", "f8", "right edge of the largest stick zone relative to the centre"),
    "stick_fraction": ("1", "f8", "stick length over contact length"),
    "approach_m": ("m", "f8", "approach gamma (depends on the log kernel's reference "
                   "length, docs/model.md section 4)"),
    "layer_penetration_max_m": ("m", "f8", "maximum layer penetration v3 over the "
                                "contact (Delta_max R)"),
    "external_work_J_per_m": ("J/m", "f8", "work done on the system since t = 0 "
                              "(docs/model.md section 5.7)"),
    "stored_energy_J_per_m": ("J/m", "f8", "elastic energy stored in the bodies and "
                              "the layer springs"),
    "dashpot_dissipation_normal_J_per_m": (
        "J/m", "f8", "energy dissipated in the normal dashpots since t = 0: "
        "time integral of int (h/eta_n) p^2 dX"),
    "dashpot_dissipation_shear_J_per_m": (
        "J/m", "f8", "energy dissipated in the shear dashpots since t = 0: "
        "time integral of int (h/eta_tau) tau^2 dX"),
    "friction_dissipation_J_per_m": ("J/m", "f8", "energy dissipated by slip since "
                                     "t = 0: time integral of int tau s_dot dX"),
    "energy_residual_J_per_m": ("J/m", "f8", "external work minus stored energy minus "
                                "dissipation (zero up to discretisation error)"),
    "energy_discretisation_J_per_m": ("J/m", "f8", "the scheme's discretisation term of the "
                                      "energy balance since t = 0 (friction booked at the end of "
                                      "each step, contact-edge gaps): equals the residual to "
                                      "round-off (docs/transient.md)"),
    "iterations_normal": ("1", "i8", "iterations of the normal contact solve in the step"),
    "iterations_tangential": ("1", "i8", "iterations of the stick/slip solve in the step (0: "
                              "an identically zero problem, not solved)"),
}

FIELDS: dict[str, tuple[str, str, str]] = {
    "pressure_Pa": ("Pa", "f8", "contact pressure p >= 0 at the base material points"),
    "shear_Pa": ("Pa", "f8", "shear traction tau the cylinder exerts on the base, +X"),
    "dashpot_normal_m": ("m", "f8", "normal dashpot displacement z_n of the layer (eq. 1.7)"),
    "dashpot_shear_m": ("m", "f8", "shear dashpot displacement z_tau of the layer (eq. 1.7)"),
    "stick_mask": ("1", "i1", "1 where the point sticks, 0 where it slips or is out of contact"),
}

# the simulator's state (transient.core.stepper.State) in a checkpoint: scaled units of
# docs/model.md section 3 (lengths over R, P = 2p/(pi E*), q = 2 tau/(pi E*))
CHECKPOINT: dict[str, tuple[str, str]] = {
    "zn": ("1 (m / R)", "normal dashpot displacement z_n over R, every grid cell"),
    "zt": ("1 (m / R)", "shear dashpot displacement z_tau over R, every grid cell"),
    "P": ("1 (Pa / (pi E*/2))", "scaled pressure P = 2p/(pi E*), every grid cell"),
    "q": ("1 (Pa / (pi E*/2))", "scaled shear q = 2 tau/(pi E*), every grid cell"),
    "xc": ("1 (m / R)", "cylinder centre X_c over R"),
    "gamma": ("1 (m / R)", "approach over R (NaN before contact)"),
    "diag": ("mixed, scaled", "the last step's diagnostics, the fields of "
             "transient.core.stepper.Diagnostics in order (Diagnostics.to_vector)"),
    "energy": ("1 (J/m / (pi E* R^2/2))", "cumulative energy terms, transient.core.stepper.ENERGY_NAMES"),
}

# short labels for plots (xarray uses the ``long_name`` attribute); every name of
# SERIES, FIELDS and the axes has one
LONG_NAMES = {
    "time_s": "time", "field_time_s": "snapshot time", "x_m": "base point X",
    "position_m": "centre position X_c", "velocity_m_per_s": "speed V",
    "omega_R_m_per_s": "surface speed omega R", "slip_velocity_m_per_s": "slip velocity V - omega R",
    "normal_load_N_per_m": "normal load w", "tangential_force_N_per_m": "tangential force Q",
    "moment_N": "moment m", "rolling_friction_coefficient": "rolling friction mu_R",
    "contact_left_m": "trailing contact edge - X_c", "contact_right_m": "leading contact edge - X_c",
    "stick_left_m": "stick zone left edge - X_c", "stick_right_m": "stick zone right edge - X_c",
    "stick_fraction": "stick fraction", "approach_m": "approach gamma",
    "layer_penetration_max_m": "max layer penetration v3",
    "external_work_J_per_m": "external work", "stored_energy_J_per_m": "stored energy",
    "dashpot_dissipation_normal_J_per_m": "normal dashpot dissipation",
    "dashpot_dissipation_shear_J_per_m": "shear dashpot dissipation",
    "friction_dissipation_J_per_m": "friction dissipation",
    "energy_residual_J_per_m": "energy residual",
    "energy_discretisation_J_per_m": "energy discretisation term",
    "iterations_normal": "normal iterations", "iterations_tangential": "stick/slip iterations",
    "pressure_Pa": "pressure p", "shear_Pa": "shear tau", "dashpot_normal_m": "normal dashpot z_n",
    "dashpot_shear_m": "shear dashpot z_tau", "stick_mask": "stick mask",
}


def long_name(name: str) -> str:
    """The ``long_name`` attribute of dataset `name` (a short label for plots)."""
    return LONG_NAMES[name]


_SCALES = {
    "time_s": ("s", "time since the start of the run (axis of the series)"),
    "field_time_s": ("s", "time of the field snapshots (axis of the fields)"),
    "x_m": ("m", "base material points, fixed frame (axis of the fields)"),
}
_RESERVED = {"scenario_toml", "viscoroll_version", "complete", "series_rows",
             "field_rows", "format", "format_version", "created_utc"}
_SERIES_CHUNK = 4096
# One snapshot per chunk: a compressed chunk that is rewritten (grown row by row) can be
# left corrupt by a kill mid-write, taking flushed rows with it (seen in the SIGKILL
# tests); a chunk written once cannot.
_FIELD_COMPRESSION = dict(compression="gzip", compression_opts=1, shuffle=True)
_CKPT, _CKPT_NEW = "checkpoint", "checkpoint_new"


def _latest_checkpoint(f):
    """The valid checkpoint group with the larger step, or None (`write_checkpoint`:
    the two groups take the checkpoints in turn); a group a kill left unreadable counts
    as invalid."""
    best = None
    for name in (_CKPT, _CKPT_NEW):
        try:
            if name not in f:
                continue
            g = f[name]
            if not bool(g.attrs.get("valid", False)):
                continue
            step = int(g.attrs["step"])
        except (KeyError, OSError, RuntimeError):
            continue
        if best is None or step > best[0]:
            best = (step, g)
    return None if best is None else best[1]


def _present(f, names) -> list:
    """The names of `names` that `f` holds, looked up one by one (not by listing the
    group: a broken link index can fail a listing while lookups by name still work,
    an independent review), in the order of `names`."""
    out = []
    for n in names:
        try:
            if n in f:
                out.append(n)
        except (KeyError, RuntimeError):
            pass
    return out


def _checkpoint_dataset(g, n, a):
    g.create_dataset(n, data=a, track_times=False).attrs.update(
        dict(zip(("units", "description"), CHECKPOINT.get(n, ("1", "simulator state")))))


def _new_checkpoint_group(f, name, arrays):
    """A checkpoint group holding `arrays`, not valid (its attributes all created now,
    so that the checkpoints only modify them in place)."""
    g = f.create_group(name, track_order=True)
    for n, a in arrays.items():
        _checkpoint_dataset(g, n, a)
    for k, v in (("step", np.int64(-1)), ("t_s", np.float64(0.0)), ("series_rows", np.int64(0)),
                 ("field_rows", np.int64(0)), ("valid", np.bool_(False))):
        g.attrs[k] = v
    return g


class RunExistsError(FileExistsError, ValueError):
    """The run file exists and neither overwrite nor resume was asked for."""


class NonFiniteError(ValueError):
    """An append held NaN or inf; nothing of it was written."""


class RunBusyError(ValueError):
    """Another process is writing (or resuming) the run file."""


def _sidecar(path: str, suffix: str) -> str:
    folder, name = os.path.split(os.path.abspath(path))
    return os.path.join(folder, f".{name}.{suffix}")


def _lock(path: str):
    """Take the exclusive writer's lock of run file `path`; returns (fd, lock path).

    Raises `RunBusyError` when another process holds it, ValueError when the lock
    cannot be created (the folder is missing or not writable)."""
    lock = _sidecar(path, "lock")
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ValueError(f"{path}: cannot write the run file there "
                             f"({exc.strerror or type(exc).__name__})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise RunBusyError(f"{path}: another process (pid {pid}) is writing this run file; "
                               "wait for it to finish or choose another --out") from None
        # the previous holder may have removed the lock file between our open and flock
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.pwrite(fd, str(os.getpid()).encode(), 0)
            return fd, lock
        os.close(fd)


def _unlock(fd: int, lock: str) -> None:
    try:
        os.unlink(lock)  # while holding it: a waiting writer sees a new inode and retries
    except OSError:
        pass
    os.close(fd)


def _finite_check(kind: str, name: str, a: np.ndarray, row0: int) -> None:
    if a.dtype.kind == "f" and a.size and not np.all(np.isfinite(a)):
        flat = np.argmax(~np.isfinite(a).reshape(a.shape[0] if a.ndim else 1, -1).all(axis=1))
        raise NonFiniteError(f"{kind} {name!r}: non-finite value at row {row0 + int(flat)} "
                         f"(row {int(flat)} of this append); nothing was written")


def _cast(kind: str, name: str, value, dtype: str) -> np.ndarray:
    a = np.asarray(value)
    want = np.dtype(dtype)
    if want.kind in "iu" and a.dtype.kind == "f":
        # integral floats (a counter carried in a float diagnostics array) are cast
        bad = ~(np.isfinite(a) & (a == np.round(a)))
        if np.any(bad):
            i = int(np.argmax(bad.reshape(a.shape[0] if a.ndim else 1, -1).any(axis=1)))
            raise ValueError(f"{kind} {name!r}: integer data expected; row {i} of this "
                             "append is not an integer; nothing was written")
    elif want.kind in "iu" and a.dtype.kind not in "iub":
        raise ValueError(f"{kind} {name!r}: integer data expected, got dtype {a.dtype}")
    if a.dtype.kind not in "iubf":
        raise ValueError(f"{kind} {name!r}: numeric data expected, got dtype {a.dtype}")
    return a.astype(want, copy=False)


def _append(d: h5py.Dataset, a: np.ndarray, n0: int, m: int) -> None:
    """Grow d along axis 0 from n0 to n0 + m rows and write a there.

    write_direct: about half the per-call cost of slice assignment (measured).
    """
    if m == 0:
        return
    d.resize((n0 + m,) + d.shape[1:])
    d.write_direct(np.ascontiguousarray(a, dtype=d.dtype), dest_sel=np.s_[n0:n0 + m])


class RunWriter:
    """Writes a run file chunk by chunk (see the module docstring for the layout).

    Arguments:
        path: the file to create.
        scenario_text: the scenario's TOML (stored verbatim as ``scenario_toml``).
        version: the package version (``viscoroll_version``).
        groups: dimensionless groups, stored as ``groups_<name>`` floats.
        x_m: (n_grid,) the grid of base material points [m], fixed frame.
        attrs: extra root attributes (str, numbers, bools, small arrays).
        overwrite: replace an existing file; otherwise `RunExistsError`.
    """

    def __init__(self, path, *, scenario_text: str, version: str,
                 groups: Mapping[str, float], x_m: np.ndarray,
                 attrs: Mapping | None = None, overwrite: bool = False):
        path = os.fspath(path)
        if os.path.isdir(path):
            raise ValueError(f"{path}: is a folder; --out names the run file to write (e.g. {path}/run.h5)")
        x = np.asarray(x_m, dtype=np.float64)
        if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)) or np.any(np.diff(x) <= 0):
            raise ValueError("x_m: must be a 1-D, finite, strictly increasing grid of "
                             f">= 2 points [m]; got shape {x.shape}")
        extra = dict(attrs or {})
        clash = sorted(k for k in extra if k in _RESERVED or k.startswith("groups_"))
        if clash:
            raise ValueError(f"attrs: reserved attribute names {clash}")
        lock = _lock(path)  # before anything looks at or touches the file
        try:
            if os.path.exists(path) and not overwrite:
                raise RunExistsError(f"{path}: run file exists; pass --overwrite to replace "
                                     "it or --resume to continue it")
            # never truncate an existing file: write beside it, rename over it later
            target = _sidecar(path, "new") if os.path.lexists(path) else path
            f = h5py.File(target, "w", track_order=True)
        except BaseException:
            _unlock(*lock)
            raise
        try:
            a = f.attrs
            a["format"] = FORMAT
            a["format_version"] = np.int64(FORMAT_VERSION)
            a["viscoroll_version"] = str(version)
            a["scenario_toml"] = str(scenario_text)
            for k, v in groups.items():
                a[f"groups_{k}"] = np.float64(v)
            for k, v in extra.items():
                a[k] = v
            a["complete"] = np.bool_(False)
            a["series_rows"] = np.int64(0)
            a["field_rows"] = np.int64(0)
            a["created_utc"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
            xs = f.create_dataset("x_m", data=x, track_times=False)
            for name, shape, chunk in (("time_s", (0,), (_SERIES_CHUNK,)),
                                       ("field_time_s", (0,), (64,))):
                f.create_dataset(name, shape=shape, maxshape=(None,), chunks=chunk,
                                 dtype="f8", track_times=False)
            for name in _SCALES:
                f[name].make_scale(name)
                f[name].attrs["units"], f[name].attrs["description"] = _SCALES[name]
                f[name].attrs["long_name"] = long_name(name)
            del xs
            f.flush()
        except BaseException:
            f.close()
            if target != path:
                os.unlink(target)
            _unlock(*lock)
            raise
        self._init_open(f, path, lock, pending=target if target != path else None)

    def _init_open(self, f: h5py.File, path: str, lock, pending: str | None = None) -> None:
        self._lock = lock
        self._pending = pending  # the temporary file to rename over `path`, or None
        self._f = f
        self._ds: dict[str, h5py.Dataset] = {}  # handles: a group lookup costs ~0.1 ms
        self.path = path
        self._series = sorted(k for k in f if k in SERIES and k != "time_s") or None
        self._fields = sorted(k for k in f if k in FIELDS) or None
        if self._series is not None:
            self._series = ["time_s"] + self._series
        self.n_grid = int(f["x_m"].shape[0])

    def _d(self, name: str) -> h5py.Dataset:
        d = self._ds.get(name)
        if d is None:
            d = self._ds[name] = self._f[name]
        return d

    # -- rows ---------------------------------------------------------------------
    @property
    def series_rows(self) -> int:
        """Rows of the series written so far (flushed or not)."""
        return int(self._d("time_s").shape[0])

    @property
    def field_rows(self) -> int:
        """Field snapshots written so far."""
        return int(self._d("field_time_s").shape[0])

    # -- appends ------------------------------------------------------------------
    def _names(self, kind: str, given, known: list | None, table: dict) -> list:
        names = list(given)
        unknown = sorted(n for n in names if n not in table)
        if unknown:
            raise ValueError(f"{kind}: unknown name(s) {unknown}; add them with units and "
                             f"a description to transient.output.{kind.upper()}")
        if known is not None and set(names) != set(known):
            raise ValueError(f"{kind}: names must be the same in every append; missing "
                             f"{sorted(set(known) - set(names))}, new "
                             f"{sorted(set(names) - set(known))}")
        return names

    @staticmethod
    def _times(kind: str, t: np.ndarray, last) -> None:
        if t.size and (np.any(np.diff(t) <= 0) or (last is not None and t[0] <= last)):
            raise ValueError(f"{kind}: times must be strictly increasing across appends "
                             f"(last written {last}, got {t[:3]}...)")

    def append_series(self, data: Mapping[str, np.ndarray]) -> None:
        """Append k rows to the scalar series.

        data: name -> (k,) array, names from `SERIES`, ``time_s`` included, the same
        set in every call (datasets are created on the first call). Everything is
        checked (lengths, NaN/inf, increasing time) before anything is written.
        """
        names = self._names("series", data, self._series, SERIES)
        if "time_s" not in names:
            raise ValueError("series: 'time_s' must be among the appended series")
        n0 = self.series_rows
        arrays = {n: _cast("series", n, data[n], SERIES[n][1]) for n in names}
        k = {a.shape for a in arrays.values()}
        if len(k) != 1 or len(next(iter(k))) != 1:
            raise ValueError(f"series: all arrays must be 1-D of one length; got "
                             f"{ {n: a.shape for n, a in arrays.items()} }")
        for n, a in arrays.items():
            _finite_check("series", n, a, n0)
        t = arrays["time_s"]
        self._times("series time_s", t, self._d("time_s")[n0 - 1] if n0 else None)
        if self._series is None:
            self._series = ["time_s"] + sorted(n for n in names if n != "time_s")
            ts = self._f["time_s"]
            for n in self._series[1:]:
                units, dtype, desc = SERIES[n]
                d = self._f.create_dataset(n, shape=(0,), maxshape=(None,), dtype=dtype,
                                           chunks=(_SERIES_CHUNK,), track_times=False)
                d.attrs["units"], d.attrs["description"] = units, desc
                d.attrs["long_name"] = long_name(n)
                d.dims[0].attach_scale(ts)
        m = t.shape[0]
        for n in self._series:
            _append(self._d(n), arrays[n], n0, m)

    def append_fields(self, time_s: np.ndarray, fields: Mapping[str, np.ndarray]) -> None:
        """Append k snapshots: time_s (k,) [s]; fields: name -> (k, n_grid), names from
        `FIELDS`, the same set in every call. Checked before anything is written."""
        names = self._names("fields", fields, self._fields, FIELDS)
        t = _cast("fields", "field_time_s", time_s, "f8")
        if t.ndim != 1:
            raise ValueError(f"fields: time_s must be 1-D; got shape {t.shape}")
        n0 = self.field_rows
        _finite_check("fields", "field_time_s", t, n0)
        arrays = {n: _cast("fields", n, fields[n], FIELDS[n][1]) for n in names}
        for n, a in arrays.items():
            if a.shape != (t.shape[0], self.n_grid):
                raise ValueError(f"fields {n!r}: shape {a.shape}, expected "
                                 f"({t.shape[0]}, {self.n_grid})")
            _finite_check("fields", n, a, n0)
        self._times("field_time_s", t, self._d("field_time_s")[n0 - 1] if n0 else None)
        if self._fields is None:
            self._fields = sorted(names)
            for n in self._fields:
                units, dtype, desc = FIELDS[n]
                d = self._f.create_dataset(n, shape=(0, self.n_grid),
                                           maxshape=(None, self.n_grid), dtype=dtype,
                                           chunks=(1, self.n_grid), track_times=False,
                                           **_FIELD_COMPRESSION)
                d.attrs["units"], d.attrs["description"] = units, desc
                d.attrs["long_name"] = long_name(n)
                d.dims[0].attach_scale(self._f["field_time_s"])
                d.dims[1].attach_scale(self._f["x_m"])
        m = t.shape[0]
        _append(self._d("field_time_s"), t, n0, m)
        for n in self._fields:
            _append(self._d(n), arrays[n], n0, m)

    # -- checkpoints, flush, close -----------------------------------------------
    @property
    def has_checkpoint(self) -> bool:
        """Whether the file holds a checkpoint (`resume` can continue it)."""
        try:
            return _latest_checkpoint(self._f) is not None   # a valid one (not only a group)
        except Exception:
            return False

    def write_checkpoint(self, step: int, t: float, state: Mapping[str, np.ndarray]) -> None:
        """Record the simulator's ``state`` after ``step`` at time t [s] as the checkpoint.

        state: name -> array (any shape, numeric; no NaN/inf). Records the series and
        field rows written so far, to which `resume` truncates. Two groups, `checkpoint`
        and `checkpoint_new`, take the checkpoints in turn, rewritten in place: the one
        not holding the latest valid checkpoint is marked invalid (flushed), its arrays
        overwritten, and marked valid after a flush; `resume` takes whichever valid one
        has the larger step. The first checkpoint makes both groups, so that once one is
        valid no link of the file changes: a kill inside a link update (the old
        delete-and-rename) could leave the root group's link index unreadable, and every
        dataset with it ("Link iteration failed (incorrect metadata checksum)", seen once
        in CI).
        """
        arrays = {}
        for n, v in state.items():
            if not isinstance(n, str) or not n or "/" in n or n.startswith("."):
                raise ValueError(f"checkpoint: bad state name {n!r}")
            a = _cast("checkpoint", n, v, np.asarray(v).dtype.str)
            _finite_check("checkpoint", n, a.reshape(1, -1) if a.ndim == 0 else a, 0)
            arrays[n] = a
        f = self._f
        try:
            if _CKPT not in f or _CKPT_NEW not in f:
                # both groups, with their arrays, at the first checkpoint, while none is
                # valid yet: every later checkpoint only overwrites (the second one adding
                # its group while the first was the only valid checkpoint could be killed
                # inside the root's link update: an independent review, 3 in 550 kills)
                for name in (_CKPT, _CKPT_NEW):
                    if name not in f:
                        _new_checkpoint_group(f, name, arrays)
                f.flush()
            latest = _latest_checkpoint(f)
            name = _CKPT_NEW if latest is None or latest.name.lstrip("/") == _CKPT else _CKPT
            g = f[name]
            g.attrs.modify("valid", np.bool_(False))   # flushed before its arrays change
            f.flush()
            names = set(g)
            if names != set(arrays) or any(g[n].shape != a.shape or g[n].dtype != a.dtype
                                           for n, a in arrays.items()):
                for n in names:              # another state layout: the group anew (rare)
                    del g[n]
                for n, a in arrays.items():
                    _checkpoint_dataset(g, n, a)
            else:
                for n, a in arrays.items():
                    g[n][...] = a
            for k, v in (("step", np.int64(step)), ("t_s", np.float64(t)),
                         ("series_rows", np.int64(self.series_rows)),
                         ("field_rows", np.int64(self.field_rows))):
                g.attrs.modify(k, v)
            self.flush()
            g.attrs.modify("valid", np.bool_(True))
            f.flush()
        except (KeyError, RuntimeError, ValueError):
            # metadata a kill left inconsistent in a file resumed as it is ("record is
            # not in B-tree", a KeyError; a bad checksum, a RuntimeError; an unreadable
            # dataset that h5py's lookup calls absent, then "name already exists", a
            # ValueError): rebuild the file from its rows and this checkpoint (an I/O
            # error, an OSError such as a full disk, is not caught: a rebuild would not
            # cure it)
            self._rebuild_here(step, t, arrays)
        self._commit()

    def _rebuild_here(self, step: int, t: float, state: dict) -> None:
        """Replace the open file by a fresh copy of its rows and the given checkpoint
        (`_rebuild`) and go on writing into the copy."""
        ns, nf, pending, path = self.series_rows, self.field_rows, self._pending, self.path
        self._f.close()
        w = type(self)._rebuild(pending or path, ns, nf, state, step, t, self._lock)[0]
        self._init_open(w._f, path, self._lock, pending=pending)

    def _commit(self) -> None:
        """Rename the temporary file of an overwrite over the old file (once)."""
        if self._pending is not None:
            os.replace(self._pending, self.path)  # the open handle follows the inode
            self._pending = None

    def flush(self) -> None:
        """Make everything appended so far durable: data first, then the row counts."""
        self._f.flush()
        # in place (`attrs.modify`): `attrs[k] = v` deletes and recreates the attribute,
        # an edit of the root's attribute index that a kill could leave unreadable
        # ("record is not in B-tree"; an independent review)
        self._f.attrs.modify("series_rows", np.int64(self.series_rows))
        self._f.attrs.modify("field_rows", np.int64(self.field_rows))
        self._f.flush()

    def close(self, complete: bool) -> None:
        """Flush and close; ``complete=True`` marks a finished run. Idempotent.

        An overwrite that wrote nothing (no series row) leaves the old file in place;
        otherwise its file now replaces the old one. Releases the writer's lock."""
        if self._lock is None:
            return
        try:
            if self._f.id.valid:
                self.flush()
                if complete:
                    self._f.attrs["complete"] = np.bool_(True)
                empty = self.series_rows == 0 and not complete
                self._f.close()
                if self._pending is not None and empty:
                    os.unlink(self._pending)
                    self._pending = None
                self._commit()
        finally:
            _unlock(*self._lock)
            self._lock = None

    def __enter__(self) -> "RunWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close(complete=False)

    # -- resume -------------------------------------------------------------------
    @classmethod
    def resume(cls, path, *, scenario_text: str | None = None):
        """Reopen an incomplete run file at its last checkpoint.

        Truncates the series and fields to the rows recorded at the checkpoint.
        scenario_text: if given, must equal the file's ``scenario_toml``.
        Returns (writer, state: dict[str, np.ndarray], step: int, t: float [s]).
        Raises ValueError for a complete file, a file without a checkpoint, a
        scenario mismatch or a file that is not a run file.
        """
        path = os.fspath(path)
        lock = _lock(path)
        try:
            w = cls._resume_locked(path, scenario_text, lock)
        except BaseException:
            _unlock(*lock)
            raise
        return w

    @classmethod
    def _resume_locked(cls, path: str, scenario_text: str | None, lock):
        try:
            f = h5py.File(path, "r+")
        except (OSError, FileNotFoundError) as exc:
            raise ValueError(f"{path}: cannot open the run file to resume: {exc}") from None
        try:
            if f.attrs.get("format") != FORMAT:
                raise ValueError(f"{path}: not a viscoroll run file")
            if bool(f.attrs["complete"]):
                raise ValueError(f"{path}: run is complete, nothing to resume; pass "
                                 "--overwrite to run it again")
            if scenario_text is not None and f.attrs["scenario_toml"] != scenario_text:
                raise ValueError(f"{path}: the file was written for a different scenario "
                                 "text; resume needs the same scenario (or --overwrite)")
            g = _latest_checkpoint(f)
            if g is None:
                raise ValueError(f"{path}: no checkpoint to resume from; pass --overwrite "
                                 "to start again")
            ns, nf = int(g.attrs["series_rows"]), int(g.attrs["field_rows"])
            state = {n: g[n][()] for n in g}
            step, t = int(g.attrs["step"]), float(g.attrs["t_s"])
            try:
                # the other group (invalid, or older) is left: the next checkpoint is
                # written into it in place (`write_checkpoint`); its links are read here
                # to find metadata a kill left inconsistent before any edit
                for other in (_CKPT, _CKPT_NEW):
                    if other in f:
                        list(f[other])
                list(f)
                for n in _present(f, SERIES):
                    f[n].resize((ns,))
                f["field_time_s"].resize((nf,))
                for n in _present(f, FIELDS):
                    f[n].resize((nf, f[n].shape[1]))
                w = cls.__new__(cls)
                w._init_open(f, path, lock)
                w.flush()
            except (KeyError, OSError, RuntimeError, ValueError):
                # a kill inside a link or attribute update (an older version's checkpoint
                # swap; a row count rewritten by delete-and-create) can leave an index
                # inconsistent ("record is not in B-tree", "Link iteration failed"):
                # rebuild the file from its valid rows and checkpoint instead of editing
                # it in place
                try:
                    f.close()
                except Exception:
                    pass
                return cls._rebuild(path, ns, nf, state, step, t, lock)
        except BaseException:
            try:
                f.close()
            except Exception:
                pass
            raise
        return w, state, step, t

    @classmethod
    def _rebuild(cls, path: str, ns: int, nf: int, state: dict, step: int, t: float, lock):
        """Write a fresh copy of `path` holding its first ns series rows, nf field rows
        and the given checkpoint, replace `path` with it, and reopen it for writing."""
        with h5py.File(path, "r") as f:
            root = dict(f.attrs)
            x = f["x_m"][()]
            series = {n: f[n][:ns] for n in _present(f, SERIES)}
            ftime = f["field_time_s"][:nf]
            fields = {n: f[n][:nf] for n in _present(f, FIELDS)}
        groups = {k[len("groups_"):]: float(v) for k, v in root.items() if k.startswith("groups_")}
        extra = {k: v for k, v in root.items() if k not in _RESERVED and not k.startswith("groups_")}
        tmp = path + ".rebuild"
        w = cls(tmp, scenario_text=str(root["scenario_toml"]), version=str(root["viscoroll_version"]),
                groups=groups, x_m=x, attrs=extra, overwrite=True)
        try:
            w._f.attrs["created_utc"] = root.get("created_utc", w._f.attrs["created_utc"])
            if ns:
                w.append_series(series)
            if nf:
                w.append_fields(ftime, fields)
            w.write_checkpoint(step, t, state)
            w._f.close()
        except BaseException:
            # the copy failed (a full disk, say): no half-written copy or lock left
            # behind; the original file is untouched
            if w._f.id.valid:
                w._f.close()
            for f_ in {tmp, w._pending} - {None}:
                if os.path.lexists(f_):
                    os.unlink(f_)
            raise
        finally:
            _unlock(*w._lock)
        os.replace(tmp, path)
        f = h5py.File(path, "r+")
        w = cls.__new__(cls)
        w._init_open(f, path, lock)
        return w, state, step, t


@dataclass(frozen=True, eq=False)
class Run:
    """A run file's contents as arrays (`read_run`).

    series: name -> (n_steps,) (time_s excluded: see ``time_s``); fields: name ->
    (n_snapshots, n_grid); x_m (n_grid,) [m]; time_s (n_steps,) [s]; field_time_s
    (n_snapshots,) [s]; attrs: every root attribute (python/numpy values);
    groups: the dimensionless groups; complete: the run finished; scenario_text:
    the scenario TOML; version: the writing package's version; checkpoint_step:
    the step of the last checkpoint or None. Only rows committed by a flush.
    """

    series: dict
    fields: dict
    x_m: np.ndarray
    time_s: np.ndarray
    field_time_s: np.ndarray
    attrs: dict
    groups: dict
    complete: bool
    scenario_text: str
    version: str
    checkpoint_step: int | None


def open_for_reading(path, what: str = "run file") -> h5py.File:
    """Open an HDF5 file read-only, or raise ValueError with one line naming the path
    and why it cannot be read (no such file, a folder, no permission, not an HDF5 file)
    instead of HDF5's error stack."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise ValueError(f"{path}: no such file (the {what} to read)")
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a folder, not a {what}")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{path}: permission denied (cannot read the {what})")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        msg = str(exc)
        why = ("not an HDF5 file" if "signature not found" in msg
               else msg.split("(", 1)[-1].rstrip(")") if "(" in msg else msg)
        raise ValueError(f"{path}: cannot open the {what}: {why}") from None


def read_run(path) -> Run:
    """Read a run file (complete or not) into arrays; only flushed rows are returned."""
    path = os.fspath(path)
    with open_for_reading(path) as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path}: not a viscoroll run file")
        attrs = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in f.attrs.items()}
        s_names = _present(f, SERIES)   # by name: not by listing the root (`_present`)
        f_names = _present(f, FIELDS)
        ns = min([int(attrs["series_rows"])] + [f[n].shape[0] for n in s_names])
        nf = min([int(attrs["field_rows"]), f["field_time_s"].shape[0]]
                 + [f[n].shape[0] for n in f_names])
        series = {n: f[n][:ns] for n in s_names if n != "time_s"}
        fields = {n: f[n][:nf] for n in f_names}
        g = _latest_checkpoint(f)
        ck = None if g is None else int(g.attrs["step"])
        return Run(
            series=series, fields=fields, x_m=f["x_m"][:], time_s=f["time_s"][:ns],
            field_time_s=f["field_time_s"][:nf], attrs=attrs,
            groups={k[len("groups_"):]: v for k, v in attrs.items() if k.startswith("groups_")},
            complete=bool(attrs["complete"]), scenario_text=attrs["scenario_toml"],
            version=attrs["viscoroll_version"], checkpoint_step=ck,
        )
