"""steady.shear: the general shear solver against exact solutions, the paper's closed
forms, conservation of power, and the paper's section 5 statements (docs/shear.md)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from steady import reference
from steady.shear import (
    hertz_profile,
    rigid_profile,
    shear_nodes,
    solve_shear,
    solve_shear_simplified,
)

# Fig. 4 of the paper: C = 0.1, K = 1, W = 0.01, mu = 0.1, C1 = 0.1
K, C, W, MU, C1 = 1.0, 0.1, 0.01, 0.1, 0.1
FIG4 = {  # curve: (T/(mu W), theta, beta)
    1: (0.6, 0.1, -0.4),
    2: (0.8, 1.0, -0.4),
    3: (0.8, 0.1, -0.4),
    4: (0.8, 0.1, 0.4),
    5: (1.0, 0.1, -0.4),
}


@pytest.fixture(scope="module")
def fig4_pressure():
    from steady.normal import solve_normal
    return solve_normal(K, C, W)


@pytest.fixture(scope="module")
def rigid():
    """Paper eq. 2.5 at the D that carries W = 0.01 (a smooth pressure with P'(1) finite)."""
    D = brentq(lambda d: reference.rigid_load(K, C, d) - W, 1e-3, 10.0)
    return rigid_profile(K, C, D)


@pytest.fixture(scope="module")
def fig4(fig4_pressure):
    return {c: solve_shear(fig4_pressure, C1=C1, theta=th, beta=be, mu=MU, T=tr * MU * W)
            for c, (tr, th, be) in FIG4.items()}


def edges(sol):
    return np.array([z[1] for z in sol.zones[:-1]])


def assert_coulomb(sol, beta_tol=1e-12):
    """|q| <= mu P at every node; in slip cells the traction has the sign of the slip
    velocity rho (it opposes the base's slip relative to the cylinder, eq. 3.4); in
    stick cells rho = 0 (eq. 3.2)."""
    mu = sol.mu
    assert np.all(np.abs(sol.q) <= mu * sol.P * (1 + 1e-12) + 1e-18), "|q| > mu P somewhere"
    qm = 0.5 * (sol.q[1:] + sol.q[:-1])
    sat = np.abs(np.abs(sol.q) - mu * sol.P) <= 1e-12 * mu * sol.P.max()
    slip_cells = sat[:-1] & sat[1:] & (sol.P[:-1] > 0) & (sol.P[1:] > 0)
    assert np.all(qm[slip_cells] * sol.rho[slip_cells] >= -1e-15 * mu * sol.P.max()), \
        "traction does not oppose slip"
    scale = np.abs(sol.rho).max() + abs(sol.delta)
    stick_nodes = np.flatnonzero(~sat)
    stick_nodes = stick_nodes[stick_nodes < sol.rho.size]
    assert np.all(np.abs(sol.rho[stick_nodes]) <= 1e-9 * scale), "slip in a stick cell"


# --- Carter (docs/model.md 5.4): no layer, beta = 0 ---------------------------------------

@pytest.mark.parametrize("ratio", [0.3, 0.6, -0.9])
def test_carter_limit(ratio):
    pr = hertz_profile(W)
    T = ratio * MU * W
    sol = solve_shear(pr, C1=0.0, mu=MU, T=T)
    a = pr.D
    ap = reference.carter_stick_half_width(W, MU, T)
    assert sol.kinds == ["slip", "stick"], sol.zones  # stick at the leading edge
    assert abs(sol.zones[0][1] - (1.0 - 2.0 * ap / a)) < 2e-4, "stick zone size vs Carter"
    assert sol.delta == pytest.approx(reference.carter_creepage(W, MU, T), rel=1e-4)
    qc = reference.carter_shear(sol.xi * a, W, MU, T)
    assert np.max(np.abs(sol.q - qc)) < 1e-2 * MU * a / math.pi
    assert np.sign(sol.q[sol.q != 0]).tolist() == [math.copysign(1, T)] * int(np.sum(sol.q != 0))
    assert_coulomb(sol)


def test_carter_shear_error_decreases_with_refinement():
    pr = hertz_profile(W)
    T = 0.6 * MU * W
    err = []
    for n in (200, 800):
        sol = solve_shear(pr, C1=0.0, mu=MU, T=T, n=n)
        qc = reference.carter_shear(sol.xi * pr.D, W, MU, T)
        err.append(math.sqrt(np.trapezoid((sol.q - qc) ** 2, sol.xi)))
    assert err[1] < 0.5 * err[0], err


# --- the simplified model (eqs. 3.8-3.13) ---------------------------------------------

@pytest.mark.parametrize("De, ratio, kinds", [
    (0.05, 0.3, ["slip", "stick", "slip"]),
    (0.05, 0.8, ["slip", "stick", "slip"]),
    (0.5, 0.3, ["slip", "stick"]),
    (0.5, 0.95, ["slip", "stick"]),
])
def test_closed_forms_match_general_solver_without_body_compliance(rigid, De, ratio, kinds):
    """beta = 0 and the Cauchy term dropped: the discretised general problem is the
    simplified one, so the box scheme must reproduce 3.8-3.13 to its own accuracy."""
    T = ratio * MU * rigid.W
    cf = solve_shear_simplified(rigid, De_tau=De, mu=MU, T=T)
    assert cf.kinds == kinds
    # criterion 3.10 decides two zones vs three
    two = De * MU * float(rigid.dpressure(1.0)) + cf.B <= 0
    assert two == (len(kinds) == 2)
    gen = solve_shear(rigid, C1=De * rigid.D, K1=1.0, mu=MU, T=T, elastic=False)
    assert gen.kinds == kinds
    np.testing.assert_allclose(edges(gen), edges(cf), atol=1e-4)
    assert gen.delta == pytest.approx(cf.B, rel=1e-5)  # K1 = 1: B = delta
    qg = np.interp(cf.xi, gen.xi, gen.q)
    assert np.max(np.abs(qg - cf.q)) < 1e-4 * MU * cf.P.max()
    # the closed forms themselves satisfy 3.6-3.7: stick where q - De q' = B
    stick = [(s, e) for s, e, k in cf.zones if k == "stick"][0]
    x = np.linspace(stick[0], stick[1], 50)[1:-1]
    qx = np.interp(x, cf.xi, cf.q)
    assert np.all(qx <= MU * rigid.pressure(x) * (1 + 1e-9))


def test_hertz_pressure_gives_a_fourth_zone():
    """P'(1) = -inf: a stick zone at the very leading edge (3.10 always holds), then
    slip, stick, slip; the general solver without body compliance agrees."""
    pr = hertz_profile(W)
    cf = solve_shear_simplified(pr, De_tau=0.05, mu=MU, T=0.8 * MU * W)
    assert cf.kinds == ["slip", "stick", "slip", "stick"]
    gen = solve_shear(pr, C1=0.05 * pr.D, K1=1.0, mu=MU, T=0.8 * MU * W, elastic=False)
    assert gen.kinds == cf.kinds
    np.testing.assert_allclose(edges(gen), edges(cf), atol=1e-4)


def test_general_solver_tends_to_closed_forms_as_layer_dominates(fig4_pressure):
    """Fixed De_tau and T, K1 -> inf (layer far more compliant than the bodies):
    the Cauchy term's relative weight is 1/K1, so the difference falls like 1/K1."""
    pr, De, T = fig4_pressure, 0.2, 0.6 * MU * W
    cf = solve_shear_simplified(pr, De_tau=De, mu=MU, T=T)
    err = []
    for K1 in (30.0, 300.0):
        g = solve_shear(pr, C1=De * K1 * pr.D, K1=K1, mu=MU, T=T, n=400)
        err.append(np.max(np.abs(np.interp(cf.xi, g.xi, g.q) - cf.q)) / (MU * cf.P.max()))
        assert g.kinds == cf.kinds
    assert err[1] < 0.02
    assert 6.0 < err[0] / err[1] < 15.0, err  # first order in 1/K1


def test_simplified_inputs_map_to_groups(fig4_pressure):
    """De_tau = C1/(K1 D), B = delta/K1: the same answer from either set of inputs."""
    pr = fig4_pressure
    a = solve_shear_simplified(pr, C1=0.1, theta=0.1, mu=MU, T=0.5 * MU * W)
    K1 = 0.1 * K / (C * 0.1)
    assert a.De_tau == pytest.approx(0.1 / (K1 * pr.D), rel=1e-14)
    b = solve_shear_simplified(pr, De_tau=a.De_tau, mu=MU, B=a.B)
    c = solve_shear_simplified(pr, C1=0.1, K1=K1, mu=MU, delta=a.B * K1)
    for s in (b, c):
        assert s.T_over_muW == pytest.approx(0.5, rel=1e-9)
        np.testing.assert_allclose(edges(s), edges(a), atol=1e-10)


# --- full sliding (docs/model.md 5.6) --------------------------------------------------------

def test_full_sliding(fig4_pressure, fig4):
    sol = fig4[5]
    assert sol.zones == [(-1.0, 1.0, "slip")]
    np.testing.assert_allclose(sol.q, MU * sol.P, rtol=0, atol=1e-15)
    assert sol.T == pytest.approx(MU * W)
    assert_coulomb(sol)
    # at the reported creepage or beyond it, creepage control slides everything too
    for d in (sol.delta * (1 + 1e-9), 2 * sol.delta):
        s = solve_shear(fig4_pressure, C1=C1, theta=0.1, beta=-0.4, mu=MU, delta=d)
        assert s.kinds == ["slip"] and s.T_over_muW == pytest.approx(1.0, rel=1e-12)
    s = solve_shear(fig4_pressure, C1=C1, theta=0.1, beta=-0.4, mu=MU, delta=0.98 * sol.delta)
    assert "stick" in s.kinds and s.T_over_muW < 1.0
    cf = solve_shear_simplified(fig4_pressure, C1=C1, theta=0.1, mu=MU, T=MU * W)
    np.testing.assert_allclose(cf.q, MU * cf.P)


# --- Coulomb, power, inverse -----------------------------------------------------------

@pytest.mark.parametrize("curve", [1, 2, 3, 4, 5])
def test_fig4_curves_obey_coulomb(fig4, curve):
    assert_coulomb(fig4[curve])


def test_power_balance(fig4, fig4_pressure):
    """Multiply rho by q and integrate (int q q' = 0, int q Hq = 0):
    T delta = D int q rho (friction, >= 0) + K1 D int q^2 (dashpot) - beta D int q P.
    The last term is the work of the decoupled normal-tangential coupling (the paper
    drops the tau term of the normal problem)."""
    pr = fig4_pressure
    for c in (1, 2, 4):
        s = fig4[c]
        _, th, be = FIG4[c]
        K1 = C1 * K / (C * th)
        h = np.diff(s.xi)
        qm = 0.5 * (s.q[1:] + s.q[:-1])
        fric = pr.D * np.sum(h * qm * s.rho)
        dash = K1 * pr.D * np.sum(h * qm**2)
        coup = be * pr.D * np.sum(h * qm * pr.pressure(s.xi_mid))
        assert fric >= 0.0
        assert s.T * s.delta == pytest.approx(fric + dash - coup, rel=1e-3)


def test_force_and_creepage_are_inverse(fig4_pressure):
    for tr, th, be in ((0.5, 0.1, -0.4), (-0.7, 1.0, 0.4)):
        a = solve_shear(fig4_pressure, C1=C1, theta=th, beta=be, mu=MU, T=tr * MU * W, n=400)
        b = solve_shear(fig4_pressure, C1=C1, theta=th, beta=be, mu=MU, delta=a.delta, n=400)
        assert b.T == pytest.approx(a.T, rel=1e-9)
        np.testing.assert_allclose(edges(b), edges(a), atol=1e-12)
        assert math.copysign(1, a.delta) == math.copysign(1, tr)


def test_moment_and_rolling_friction(fig4_pressure, fig4):
    """M = D^2 int (xi + L) P dxi - T (eq. 4.1, moment balance about the axle); at T = 0
    it is the normal solver's M, and mu_R = M/W (eq. 4.2)."""
    pr = fig4_pressure
    s0 = solve_shear(pr, C1=C1, theta=0.1, beta=-0.4, mu=MU, T=0.0, n=200)
    assert s0.M == pytest.approx(pr.M, rel=1e-6)
    assert s0.mu_R == pytest.approx(pr.M / W, rel=1e-6)
    for c in (1, 3, 5):
        assert fig4[c].M == pytest.approx(pr.M - fig4[c].T, rel=1e-6)


def test_mirror_symmetry_of_the_force(fig4_pressure):
    """With beta = 0 the problem is odd in (T, delta, q)."""
    a = solve_shear(fig4_pressure, C1=C1, theta=0.3, mu=MU, T=0.7 * MU * W, n=300)
    b = solve_shear(fig4_pressure, C1=C1, theta=0.3, mu=MU, T=-0.7 * MU * W, n=300)
    np.testing.assert_allclose(b.q, -a.q, atol=1e-15)
    assert b.delta == pytest.approx(-a.delta, rel=1e-12)
    assert b.zones == a.zones


# --- zone edges: refinement -------------------------------------------------------------

def test_zone_edges_converge_under_refinement(fig4_pressure):
    """Default n against 2n: every edge moves by less than 1e-3 (in fact ~1e-4)."""
    tr, th, be = FIG4[3]
    args = dict(C1=C1, theta=th, beta=be, mu=MU, T=tr * MU * W)
    a = solve_shear(fig4_pressure, **args)
    b = solve_shear(fig4_pressure, n=1600, **args)
    assert a.kinds == b.kinds
    assert np.max(np.abs(edges(a) - edges(b))) < 2e-4


def test_thin_leading_slip_zone_is_resolved(fig4_pressure):
    """Free rolling, curve-3 layer: a leading-edge slip zone ~1.1e-3 wide; the graded
    end cells see it at coarse and default resolution alike."""
    e = []
    for n in (200, 800):
        s = solve_shear(fig4_pressure, C1=C1, theta=0.1, beta=-0.4, mu=MU, T=0.0, n=n)
        assert s.kinds == ["slip", "stick", "slip"], s.zones
        e.append(s.zones[1][1])
    assert 0.998 < e[1] < 0.9995
    assert abs(e[0] - e[1]) < 1e-4


def test_nodes():
    x = shear_nodes(100)
    assert x[0] == -1.0 and x[-1] == 1.0 and np.all(np.diff(x) > 0)
    np.testing.assert_allclose(x, -x[::-1], atol=1e-15)
    assert np.diff(x).min() == pytest.approx(0.02 / 16)


# --- the paper's section 5 statements (docs/shear.md) ------------------------------------

def test_beta_turns_three_zones_into_two(fig4):
    assert fig4[3].kinds == ["slip", "stick", "slip"]
    assert fig4[4].kinds == ["slip", "stick"]


def test_theta_raises_the_maximum_shear(fig4):
    assert fig4[2].q.max() > fig4[3].q.max()


def test_theta_and_the_adhesion_zone(fig4_pressure, fig4):
    """The paper: larger theta -> smaller adhesion zone. We find it at small theta
    (0.03 -> 0.1 -> 0.3) but not between the paper's own curves 3 (theta = 0.1) and
    2 (theta = 1), where the stick zone is 0.4% longer (docs/shear.md)."""
    L = [solve_shear(fig4_pressure, C1=C1, theta=th, beta=-0.4, mu=MU, T=0.8 * MU * W,
                     n=400).stick_length for th in (0.03, 0.1, 0.3)]
    assert L[0] > L[1] > L[2]
    assert fig4[2].stick_length == pytest.approx(fig4[3].stick_length, rel=0.01)


def test_lowering_T_full_slip_then_three_then_two_zones(fig4_pressure):
    kinds = [solve_shear(fig4_pressure, C1=C1, theta=0.1, beta=0.4, mu=MU, T=tr * MU * W,
                         n=300).kinds for tr in (1.0, 0.95, 0.8, 0.3)]
    assert kinds == [["slip"], ["slip", "stick", "slip"], ["slip", "stick"], ["slip", "stick"]]


# --- bad input ------------------------------------------------------------------------------

@pytest.mark.parametrize("kw, match", [
    (dict(C1=0.0, mu=-0.1, T=0.0), "mu = -0.1"),
    (dict(C1=0.0, mu=0.1), "exactly one of T"),
    (dict(C1=0.0, mu=0.1, T=0.0, delta=0.0), "exactly one of T"),
    (dict(C1=0.0, mu=0.1, T=0.002), r"T = 0.002.*\[-0.001, 0.001\]"),
    (dict(C1=0.1, mu=0.1, T=0.0), "C1 = 0.1: give K1"),
    (dict(C1=0.1, K1=1.0, theta=0.1, mu=0.1, T=0.0), "K1 or theta"),
    (dict(C1=-1.0, K1=1.0, mu=0.1, T=0.0), "C1 = -1"),
    (dict(C1=0.1, K1=-1.0, mu=0.1, T=0.0), "K1 = -1"),
    (dict(C1=0.1, theta=0.1, mu=0.1, T=0.0), "needs the normal groups"),
    (dict(C1=0.0, mu=0.1, T=0.0, n=4), "n = 4"),
    (dict(C1=0.0, mu=0.1, T=0.0, beta=float("nan")), "beta = nan"),
])
def test_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        solve_shear(hertz_profile(W), **kw)


def test_bad_input_simplified(rigid):
    with pytest.raises(ValueError, match="exactly one of T, B and delta"):
        solve_shear_simplified(rigid, De_tau=0.1, mu=0.1, T=0.0, B=0.0)
    with pytest.raises(ValueError, match="De_tau = 0"):
        solve_shear_simplified(rigid, De_tau=0.0, mu=0.1, T=0.0)
    with pytest.raises(ValueError, match="needs both > 0"):
        solve_shear_simplified(rigid, C1=0.1, K1=0.0, mu=0.1, T=0.0)
    with pytest.raises(ValueError, match="missing attribute"):
        solve_shear(object(), C1=0.0, mu=0.1, T=0.0)


def test_paper_curve1_is_three_zone(fig4):
    """Curve 1 (T = 0.6 mu W, theta = 0.1, beta = -0.4) keeps a leading slip zone: at
    beta = -0.4 the two-zone state needs T < ~ -0.01 mu W (docs/shear.md, item 4)."""
    s = fig4[1]
    assert s.kinds == ["slip", "stick", "slip"]
    assert 1.0 - s.zones[-1][0] > 0.1


# --- the command line (viscoroll steady shear options, viscoroll figures fig4a_shear) ----

def _cli_json(capsys, argv):
    import json

    from transient.cli import main
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_shear_json_matches_library(capsys, fig4):
    out = _cli_json(capsys, ["steady", "--K", "1", "--C", "0.1", "--W", "0.01", "--mu", "0.1",
                             "--C1", "0.1", "--theta", "0.1", "--beta", "-0.4",
                             "--T-ratio", "0.8", "--json"])
    s = fig4[3]
    assert out["T_over_muW"] == pytest.approx(0.8, rel=1e-12)
    assert out["delta"] == pytest.approx(s.delta, rel=1e-6)
    assert out["M"] == pytest.approx(s.M, rel=1e-6) and out["mu_R"] == pytest.approx(s.mu_R, rel=1e-6)
    assert [z["kind"] for z in out["zones"]] == ["slip", "stick", "slip"]
    assert out["zones"][0]["start"] == -1.0 and out["zones"][-1]["end"] == 1.0
    assert all(a["end"] == b["start"] for a, b in zip(out["zones"], out["zones"][1:]))
    simp = _cli_json(capsys, ["steady", "--K", "1", "--C", "0.1", "--W", "0.01", "--mu", "0.1",
                              "--C1", "0.1", "--K1", "10", "--T-ratio", "0.8",
                              "--shear", "simplified", "--json"])
    assert simp["B"] * 10 == pytest.approx(simp["delta"], rel=1e-12)
    assert simp["De_tau"] == pytest.approx(0.1 / (10 * out["D"]), rel=1e-12)


@pytest.mark.parametrize("argv, name", [
    (["--theta", "0.1"], "--theta needs --mu"),
    (["--mu", "0.1", "--T-ratio", "1.5"], "--T-ratio = 1.5"),
    (["--mu", "-1"], "mu = -1"),
    (["--mu", "0.1", "--C1", "0.1"], "C1 = 0.1: give K1"),
    (["--mu", "0.1", "--C1", "0.1", "--K1", "1", "--beta", "0.4", "--shear", "simplified"],
     "beta = 0.4"),
])
def test_cli_shear_bad_input_exit_2(capsys, argv, name):
    from transient.cli import main
    assert main(["steady", "--K", "1", "--C", "0.1", "--W", "0.01"] + argv) == 2
    err = capsys.readouterr().err
    assert name in err and err.count("\n") == 1


def test_fig4a_shear_png_and_csv(tmp_path):
    import csv

    from steady.figures import FIGURES, fig4a_shear
    assert "fig4a_shear" in FIGURES
    png, csvf = fig4a_shear(tmp_path)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    with open(csvf) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], float)
    assert head[:2] == ["xi", "mu_P_over_mu_P0"] and len(head) == 7
    np.testing.assert_allclose(data[:, 6], data[:, 1], atol=1e-12)  # curve 5: full sliding
    assert np.all(data[:, 2:6] <= data[:, 1:2] + 1e-12)  # |q| <= mu P for every curve


@pytest.mark.slow
def test_sweep_active_set_settles_and_obeys_coulomb(fig4_pressure):
    """A grid over layer, beta and force (3 pressures x 560 cases ran clean once, 7 min):
    the active set settles, Coulomb holds, and T -> delta -> T closes."""
    import itertools
    prs = [fig4_pressure, hertz_profile(W)]
    for pr, C1v, K1v, be, tr in itertools.product(prs, (0.0, 0.1, 1.0), (0.0, 1.0, 10.0),
                                                  (-1.0, 0.0, 0.4), (-0.95, 0.3, 0.9, 0.99)):
        s = solve_shear(pr, C1=C1v, K1=K1v, beta=be, mu=MU, T=tr * MU * pr.W, n=200)
        assert_coulomb(s)
        g = solve_shear(pr, C1=C1v, K1=K1v, beta=be, mu=MU, delta=s.delta, n=200)
        assert g.T_over_muW == pytest.approx(tr, abs=1e-8)
