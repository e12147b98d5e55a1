"""`viscoroll steady` and `viscoroll figures`: JSON against the library, exit status 2."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from steady.normal import solve_normal
from transient.cli import main

REQUIRED = ("W", "D", "D_over_D0", "L", "delta_max", "M", "mu_R")


def _json(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out.strip()
    assert out.count("\n") == 0, "one JSON object on one line"
    return json.loads(out)


def test_json_keys_and_values_match_library(capsys):
    d = _json(capsys, ["steady", "--K", "1", "--C", "0.1", "--W", "0.001", "--json"])
    for k in REQUIRED:
        assert isinstance(d[k], float), k
    s = solve_normal(1.0, 0.1, W=1e-3)
    for k in REQUIRED:
        assert d[k] == pytest.approx(getattr(s, k), rel=1e-12), k
    assert d["D_over_D0"] == pytest.approx(d["D"] / np.sqrt(2 * d["W"]), rel=1e-14)
    assert d["mu_R"] == pytest.approx(d["M"] / d["W"], rel=1e-14)
    assert d["elastic"] is True


def test_size_instead_of_load_and_rigid_mode(capsys):
    from steady import reference as ref
    d = _json(capsys, ["steady", "--K", "1", "--C", "0.1", "--D", "0.1",
                       "--elastic", "off", "--json"])
    assert d["W"] == pytest.approx(ref.rigid_load(1.0, 0.1, 0.1), rel=1e-9)
    assert d["L"] == pytest.approx(ref.rigid_shift(1.0, 0.1, 0.1), rel=1e-9)
    assert d["elastic"] is False


def test_table_output(capsys):
    assert main(["steady", "--K", "0", "--C", "0", "--W", "0.002"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split()[1] for line in out.splitlines()}
    assert float(rows["D"]) == pytest.approx(np.sqrt(0.004), rel=1e-8)   # Hertz
    for k in REQUIRED:
        assert k in rows


@pytest.mark.parametrize("argv,name", [
    (["--K", "-1", "--C", "0.1", "--W", "0.001"], "K = -1"),
    (["--K", "1", "--C", "nan", "--W", "0.001"], "C = nan"),
    (["--K", "1", "--C", "0.1", "--W", "0"], "W = 0"),
    (["--K", "1", "--C", "0.1", "--D", "-2"], "D = -2"),
    (["--K", "1", "--C", "0", "--D", "0.1", "--elastic", "off"], "C = 0"),
    (["--K", "1", "--C", "0.1", "--W", "0.001", "--n", "1"], "n = 1"),
])
def test_bad_input_exit_2_one_line(capsys, argv, name):
    assert main(["steady"] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and name in err and "Traceback" not in err, err


def test_every_bad_group_named_one_line_each(capsys):
    """Several bad groups: each on its own line (a new user's --K -1 --C -0.1 was told
    of K only, and --K -1 without --W of the missing load only)."""
    assert main(["steady", "--K", "-1", "--C", "-0.1", "--W", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and ["K = -1" in err[0], "C = -0.1" in err[1], "W = 0" in err[2]] == [True] * 3
    assert main(["steady", "--K", "-1", "--C", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "K = -1" in err[0] and "--W or --D" in err[1], err


def test_argparse_errors_exit_2(capsys):
    # no W/D: a ValueError (the scenario mode makes them optional), exit 2 by main
    assert main(["steady", "--K", "1", "--C", "0.1"]) == 2
    assert "--W or --D" in capsys.readouterr().err
    for argv in (["steady", "--K", "x", "--C", "0.1", "--W", "1e-3"],
                 ["steady", "--K", "1", "--C", "0.1", "--W", "1e-3", "--elastic", "maybe"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2
    assert "--elastic" in capsys.readouterr().err


def test_figures_writes_png_and_csv(tmp_path, capsys):
    assert main(["figures", "--out", str(tmp_path / "figs")]) == 0
    printed = capsys.readouterr().out.split()
    names = {Path(p).name for p in printed}
    for stem in ("fig2_pressure", "fig3_contact", "fig4b_rolling_friction"):
        png, csvf = tmp_path / "figs" / f"{stem}.png", tmp_path / "figs" / f"{stem}.csv"
        assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert {png.name, csvf.name} <= names
        with open(csvf) as f:
            rows = list(csv.reader(f))
        assert len(rows) > 10 and all(len(r) == len(rows[0]) for r in rows)
    # the CSV holds the solver's numbers: the Fig. 3 right end is the paper's 2.71, 1.49
    with open(tmp_path / "figs" / "fig3_contact.csv") as f:
        last = dict(zip(*[next(csv.reader(f)), list(csv.reader(f))[-1]]))
    assert float(last["C_over_K"]) == pytest.approx(100.0)
    assert round(float(last["D_over_D0_C1"]), 2) == 2.71
    assert round(float(last["D_over_D0_C0.1"]), 2) == 1.49
    assert main(["figures", "--out", str(tmp_path), "--only", "nope"]) == 2


def test_console_entry_point_subprocess():
    """One real process: the module entry point, JSON on stdout, exit 0."""
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "transient.cli", "steady", "--K", "1",
                        "--C", "0.1", "--W", "0.001", "--json"],
                       capture_output=True, text=True, env=env, cwd=root, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["D"] == pytest.approx(solve_normal(1, 0.1, W=1e-3).D, rel=1e-12)


def test_contact_size_warning_measures_the_farther_edge(capsys):
    """The small-contact warning takes the farther contact edge, D (1 + |L|) R, not the
    half-length D (a new user's b/R = 0.14 passed with D = 0.07): at K = 3, C = 1,
    W = 5e-4, D = 0.095 < 0.1 but D (1 + L) = 0.103."""
    from transient.cli import main

    assert main(["steady", "--K", "3", "--C", "1", "--W", "5e-4", "--json"]) == 0
    out = capsys.readouterr()
    r = json.loads(out.out)
    assert r["D"] < 0.1 < r["D"] * (1 + abs(r["L"]))
    assert "warning: contact not small against the radius: its farther edge lies at " \
           f"D (1 + |L|) = {r['D'] * (1 + abs(r['L'])):.3g} R" in out.err, out.err
    assert main(["steady", "--K", "3", "--C", "1", "--W", "3e-4", "--json"]) == 0
    assert "warning" not in capsys.readouterr().err
