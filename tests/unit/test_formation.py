"""Tests of course_lib.formation: Laplacians, PID loops, verdicts, brute force."""

from __future__ import annotations

import control as ct
import networkx as nx
import numpy as np
import pytest

from course_lib import formation as fm
from course_lib import kelly


def test_ring_of_six_is_the_thesis_matrix() -> None:
    lap = fm.laplacian(fm.ring_adjacency(6), normalise=True)
    h = np.eye(6)
    for i in range(6):
        h[i, (i + 1) % 6] = h[i, (i - 1) % 6] = -0.5
    np.testing.assert_array_equal(lap, h)


@pytest.mark.parametrize("n", [3, 6, 7, 50])
def test_ring_closed_form_eigenvalues(n: int) -> None:
    lap = fm.laplacian(fm.ring_adjacency(n), normalise=True)
    np.testing.assert_allclose(
        np.sort(np.linalg.eigvalsh(lap)), np.sort(fm.ring_eigenvalues(n)), atol=1e-12
    )


def test_networkx_graphs() -> None:
    lap = fm.laplacian(nx.cycle_graph(6), normalise=True)
    np.testing.assert_allclose(lap, fm.laplacian(fm.ring_adjacency(6), normalise=True))
    star = fm.laplacian(nx.star_graph(4), normalise=True)
    np.testing.assert_allclose(star.sum(axis=1), 0, atol=1e-15)
    # directed cycle: each vehicle senses its predecessor only (arc i -> i+1)
    lap_d = fm.laplacian(nx.cycle_graph(5, create_using=nx.DiGraph), normalise=True)
    eig = np.linalg.eigvals(lap_d)
    np.testing.assert_allclose(
        np.sort_complex(eig), np.sort_complex(1 - np.exp(2j * np.pi * np.arange(5) / 5)), atol=1e-12
    )
    # a directed path has a spanning tree (rooted at the leader)
    fm.laplacian(nx.path_graph(4, create_using=nx.DiGraph), normalise=True)


def test_bad_graphs() -> None:
    with pytest.raises(ValueError, match="square"):
        fm.laplacian(np.ones((2, 3)), normalise=True)
    two = np.zeros((4, 4))
    two[0, 1] = two[1, 0] = two[2, 3] = two[3, 2] = 1
    with pytest.raises(ValueError, match="disconnected"):
        fm.laplacian(two, normalise=True)
    leader = fm.laplacian(np.array([[0.0, 0.0], [1.0, 0.0]]), normalise=True)  # vehicle 0 leads
    np.testing.assert_array_equal(leader, [[0.0, 0.0], [-1.0, 1.0]])
    with pytest.raises(ValueError, match="rows must sum to zero"):
        fm.check_laplacian(np.eye(3))
    with pytest.raises(ValueError, match="disconnected"):
        pair = np.array([[1.0, -1.0], [-1.0, 1.0]])
        fm.check_laplacian(np.block([[pair, np.zeros((2, 2))], [np.zeros((2, 2)), pair]]))
    # two vehicles that each only sense nobody in a directed graph w/o root
    g = nx.DiGraph([(0, 2), (1, 2)])
    with pytest.raises(ValueError):
        fm.laplacian(g, normalise=True)


def test_distinct_eigenvalues() -> None:
    vals, counts = fm.distinct_eigenvalues(fm.ring_eigenvalues(6))
    np.testing.assert_allclose(vals, [0.0, 0.5, 1.5, 2.0], atol=1e-12)
    assert counts.tolist() == [1, 2, 2, 1]


def test_loop_transfer_matches_product_of_frequency_responses() -> None:
    p, rho, xd = kelly.load_params("stabiltest")
    plant = kelly.closed_loop_plant(p, rho, xd).P
    s = np.array([0.05 + 0.2j, 1.0j, 3.0 + 4.0j])
    for k in (
        fm.PID(2.0),
        fm.PID(1.0, 2.0),
        fm.PID(1.0, 2.0, 1.0),
        fm.PID(1.0, 2.0, 1.0, 0.05),
        fm.PID(0.5, None, 1.0),
    ):
        g = fm.loop_transfer(plant, k)
        want = plant(s) * k(s)[None, None, :]
        np.testing.assert_allclose(g(s), want, rtol=1e-9, atol=1e-12)


def test_pure_derivative_with_feedthrough_is_improper() -> None:
    plant = ct.ss(ct.tf([1.0, 1.0], [1.0, 2.0]))
    with pytest.raises(ValueError, match="improper"):
        fm.loop_transfer(plant, fm.PID(1.0, 2.0, 1.0))
    fm.loop_transfer(plant, fm.PID(1.0, 2.0, 1.0, tau=0.01))


def test_verdicts_agree_with_brute_force_on_random_graphs() -> None:
    p, rho, xd = kelly.load_params("stabiltest")
    plant = kelly.closed_loop_plant(p, rho, xd).P
    rng = np.random.default_rng(3)
    for k in (fm.PID(1.0, 1.0), fm.PID(1.0, 2.0, 1.0), fm.PID(3.0, 1.0)):
        g = fm.loop_transfer(plant, k)
        for _ in range(3):
            adj = (rng.random((6, 6)) < 0.4).astype(float)
            np.fill_diagonal(adj, 0)
            adj[np.arange(6), (np.arange(6) + 1) % 6] = 1  # keep a directed cycle: a spanning tree
            lap = fm.laplacian(adj, normalise=True)
            vals, _ = fm.distinct_eigenvalues(np.linalg.eigvals(lap), tol=1e-6)
            vals = vals[np.abs(vals) > 1e-9]
            vs = fm.verdicts(g, vals)
            assert all(x.agree for x in vs)
            assert all(x.stable for x in vs) == fm.brute_force_stable(g, lap)


def test_formation_offsets_of_the_thesis_targets() -> None:
    lap = fm.laplacian(fm.ring_adjacency(6), normalise=True)
    z = fm.formation_offsets(lap, fm.hexagon_target(6, 2.0))
    want = np.zeros((6, 2))
    want[0, 1], want[5, 1] = np.pi, -np.pi
    np.testing.assert_allclose(z, want, atol=1e-12)
    z2 = fm.formation_offsets(lap, fm.clock_hand_target(6, 1.0, 1.4 / 3))
    np.testing.assert_allclose(z2[:, 0], [-1.4, 0, 0, 0, 0, 1.4], atol=1e-12)


def test_bad_controller_and_targets() -> None:
    with pytest.raises(ValueError, match="Kp"):
        fm.PID(0.0)
    with pytest.raises(ValueError, match="Ti"):
        fm.PID(1.0, -1.0)
    with pytest.raises(ValueError, match="radius"):
        fm.hexagon_target(6, 0.0)
    with pytest.raises(ValueError, match="k must be a PID"):
        fm.loop_transfer(ct.ss(ct.tf([1.0], [1.0, 1.0])), 1.0)
    with pytest.raises(ValueError, match="nonzero"):
        fm.verdicts(ct.ss(ct.tf([1.0], [1.0, 1.0])), [0.0, 1.0])


def _six() -> tuple:
    p, rho, xd = kelly.load_params("stabiltest")
    lap = fm.laplacian(fm.ring_adjacency(6), normalise=True)
    zr = fm.formation_offsets(lap, fm.hexagon_target(6, 2.0))
    x0 = np.zeros((6, 6))
    x0[:, 0] = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    return p, rho, xd, lap, zr, x0


def test_lpv_simulation_with_fixed_design_equals_the_lti_formation() -> None:
    """Fixed schedule: the simulator must reproduce the linear interconnected system."""
    p, rho, xd, lap, zr, x0 = _six()
    k = fm.PID(1.0, 2.0, 1.0)
    sim = fm.simulate_formation(p, lap, zr, x0, k, schedule="fixed", t_final=20.0, dt=0.02)
    # independent LTI model: e' = Acl e + BT u, u = Kp(err + xi/Ti - Td L Ce'), xi' = err
    cl = kelly.closed_loop_plant(p, rho, xd)
    acl, bt, c = cl.P.A, cl.P.B, cl.P.C
    n = 6
    big_a = np.kron(np.eye(n), acl)
    big_bt = np.kron(np.eye(n), bt)
    big_c = np.kron(np.eye(n), c)
    big_l = np.kron(lap, np.eye(2))
    # u = Kp (zr - Lc e + xi/Ti - Td Lc (Acl e + BT u))  ->  (I + Kp Td Lc BT) u = ...
    lc = big_l @ big_c
    m = np.eye(2 * n) + k.Kp * k.Td * lc @ big_bt
    gain_e = np.linalg.solve(m, -k.Kp * (lc + k.Td * lc @ big_a))
    gain_xi = np.linalg.solve(m, k.Kp / k.Ti * np.eye(2 * n))
    gain_r = np.linalg.solve(m, k.Kp * np.eye(2 * n))
    a_full = np.block(
        [[big_a + big_bt @ gain_e, big_bt @ gain_xi], [-lc, np.zeros((2 * n, 2 * n))]]
    )
    b_full = np.vstack([big_bt @ gain_r, np.eye(2 * n)])
    e0 = x0 - np.array([rho, 0.0, kelly.equilibrium(p, rho, xd)[0], 0.0, xd, xd])
    sys = ct.ss(a_full, b_full, np.hstack([lc, np.zeros((2 * n, 2 * n))]), 0)
    resp = ct.forced_response(
        sys,
        sim.t,
        np.tile(zr.ravel()[:, None], (1, sim.t.size)),
        X0=np.concatenate([e0.ravel(), np.zeros(2 * n)]),
    )
    z_lti = resp.outputs.T.reshape(-1, n, 2)
    np.testing.assert_allclose(sim.z, z_lti, atol=2e-5)


def test_nonlinear_simulation_against_solve_ivp() -> None:
    """plant='nonlinear', P controller, fixed design: compare with solve_ivp on eq. 3."""
    from scipy.integrate import solve_ivp

    p, rho, xd, lap, zr, _ = _six()
    a0, u0 = kelly.equilibrium(p, rho, xd)
    x0 = np.zeros((6, 6))
    x0[:, 0] = rho + 0.1 * (np.arange(6) - 2.5) / 2.5
    x0[:, 2] = a0
    zr = 0.1 * zr
    cl = kelly.closed_loop_plant(p, rho, xd, "derived")
    sim = fm.simulate_formation(
        p,
        lap,
        zr,
        x0,
        fm.PID(1.0),
        plant="nonlinear",
        model="derived",
        schedule="fixed",
        t_final=15.0,
        dt=0.01,
    )

    def f(t: float, y: np.ndarray) -> np.ndarray:
        x = y.reshape(6, 6)
        u = zr - lap @ x[:, :2]
        xr = np.array([rho, xd * t, xd * t + a0, 0.0, xd, xd])
        forces = u0[None] - (x - xr) @ cl.K.T + u @ cl.T.T
        return np.stack([kelly.polar_dynamics(x[i], forces[i], p) for i in range(6)]).ravel()

    ref = solve_ivp(f, (0, 15.0), x0.ravel(), t_eval=sim.t, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(sim.x.reshape(sim.t.size, -1), ref.y.T, atol=1e-6)


def test_delay_margin_against_siso_phase_margin() -> None:
    g = ct.tf([2.0], [1.0, 1.0])
    gm, pm, _, _, wc, _ = ct.stability_margins(g)
    assert fm.delay_margin(ct.ss(g), 1.0) == pytest.approx(np.radians(pm) / wc, rel=1e-4)
    g3 = ct.tf([1.0], [1.0, 3.0, 3.0, 1.0])
    gm3, pm3, _, _, wc3, _ = ct.stability_margins(2.0 * g3)
    assert fm.delay_margin(ct.ss(g3), 2.0) == pytest.approx(np.radians(pm3) / wc3, rel=1e-4)
    assert fm.max_stable_gain(ct.ss(g3)) == pytest.approx(8.0, rel=1e-5)  # Routh: k < 8
    assert fm.delay_margin(ct.ss(g3), 9.0) == 0.0  # unstable without delay


def test_gusts_are_seeded_and_bounded() -> None:
    d1 = fm.gust_disturbance(np.random.default_rng(1), 3, 10.0, 0.2)
    d2 = fm.gust_disturbance(np.random.default_rng(1), 3, 10.0, 0.2)
    np.testing.assert_array_equal(d1(3.33), d2(3.33))  # type: ignore[operator]
    samples = np.array([d1(t) for t in np.linspace(0, 10, 400)])  # type: ignore[operator]
    assert samples.shape == (400, 2, 3)
    assert 0.05 < samples.std() < 0.5


def test_min_separation_and_positions() -> None:
    p, rho, xd, lap, zr, x0 = _six()
    sim = fm.simulate_formation(p, lap, zr, x0, fm.PID(1.0), t_final=1.0)
    xy = sim.positions()[0]
    d = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.diag([np.inf] * 6)
    assert sim.min_separation[0] == pytest.approx(d.min())
    assert sim.min_separation[0] == pytest.approx(0.5)


def test_simulation_bad_input() -> None:
    p, rho, xd, lap, zr, x0 = _six()
    k = fm.PID(1.0)
    with pytest.raises(ValueError, match="rho_ref"):
        fm.simulate_formation(p, lap, zr, x0, k, rho_ref=0.0)
    with pytest.raises(ValueError, match="omega_ref"):
        fm.simulate_formation(p, lap, zr, x0, k, omega_ref=0.0)
    bad = x0.copy()
    bad[0, 0] = -1.0
    with pytest.raises(ValueError, match="radius"):
        fm.simulate_formation(p, lap, zr, bad, k)
    with pytest.raises(ValueError, match="rows must sum to zero"):
        fm.simulate_formation(p, np.eye(6), zr, x0, k)
    with pytest.raises(ValueError, match="plant"):
        fm.simulate_formation(p, lap, zr, x0, k, plant="other")
    with pytest.raises(ValueError, match="tau"):
        fm.simulate_formation(p, lap, zr, x0, fm.PID(1.0, 2.0, 1.0, 0.001), dt=0.05)
    with pytest.raises(ValueError, match="z_ref"):
        fm.simulate_formation(p, lap, zr[:5], x0, k)


def test_fast_ring_verdict_matches_brute_force_and_nyquist() -> None:
    p, rho, xd = kelly.load_params("stabiltest")
    plant = kelly.closed_loop_plant(p, rho, xd).P
    for k in (fm.PID(1.0, 1.0), fm.PID(1.0, 2.0, 1.0), fm.PID(8.3, 2.0, 1.0)):
        g = fm.loop_transfer(plant, k)
        for n in (3, 6, 9):
            stable, worst = fm.ring_verdict(g, n)
            assert stable == fm.brute_force_stable(
                g, fm.laplacian(fm.ring_adjacency(n), normalise=True)
            )
            vals, _ = fm.distinct_eigenvalues(fm.ring_eigenvalues(n))
            rows = fm.verdicts(g, vals[vals > 1e-9])
            assert stable == all(r.stable for r in rows)
            assert worst == pytest.approx(max(r.max_real for r in rows), abs=1e-9)


def test_max_real_per_eigenvalue_complex_and_feedthrough() -> None:
    sys = ct.ss(ct.tf([1.0, 0.5], [1.0, 1.0]))  # D != 0
    lams = np.array([0.5, 2.0 + 1.0j, -3.0])
    got = fm.max_real_per_eigenvalue(sys, lams, chunk=2)
    want = [np.max(fm.lambda_loop_poles(sys, lam).real) for lam in lams]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_offline_jshtml_has_no_network_links() -> None:
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation

    fig, ax = plt.subplots(figsize=(1, 1), dpi=20)
    (line,) = ax.plot([0, 1], [0, 1])
    anim = FuncAnimation(fig, lambda k: line.set_ydata([0, k]), frames=3)
    html = fm.offline_jshtml(anim.to_jshtml())
    plt.close(fig)
    assert "http" not in html.split("data:image")[0]  # nothing fetched before the embedded frames
    assert "fa fa-" not in html and "&#9654;" in html
    with pytest.raises(ValueError, match="to_jshtml"):
        fm.offline_jshtml("<p>no player</p>")
    assert "alt=" not in html  # matplotlib's frame image has none
    fig, ax = plt.subplots(figsize=(1, 1), dpi=20)
    (line,) = ax.plot([0, 1], [0, 1])
    anim = FuncAnimation(fig, lambda k: line.set_ydata([0, k]), frames=3)
    with_alt = fm.offline_jshtml(anim.to_jshtml(), alt='Six "vehicles" & fans')
    plt.close(fig)
    assert with_alt.count('<img alt="Six &quot;vehicles&quot; &amp; fans" id="_anim_img') == 1
    with pytest.raises(ValueError, match="alt"):
        fm.offline_jshtml(with_alt, alt=3.0)


def test_ramped_reference() -> None:
    p, rho, xd, lap, zr, x0 = _six()
    k = fm.PID(1.0, 2.0, 1.0)
    stepped = fm.simulate_formation(p, lap, zr, x0, k, t_final=10.0)
    ramped = fm.simulate_formation(p, lap, zr, x0, k, t_final=10.0, ramp_time=40.0)
    # a slow ramp keeps the commands far smaller than a step
    assert np.abs(ramped.command).max() < 0.5 * np.abs(stepped.command).max()
    # after the ramp the target is z_ref itself: the formation settles there
    short = fm.simulate_formation(p, lap, zr, x0, k, t_final=60.0, ramp_time=5.0)
    np.testing.assert_allclose(short.z[-1], zr, atol=1e-4)
    # during the ramp the error is taken from the moving target, not from z_ref
    assert np.abs(ramped.z[-1] - zr).max() > 0.5
    with pytest.raises(ValueError, match="ramp_time"):
        fm.simulate_formation(p, lap, zr, x0, k, ramp_time=-1.0)


def _tiny_animation_html(frames: int) -> str:
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation

    fig, ax = plt.subplots(figsize=(1, 1), dpi=20)
    (line,) = ax.plot([0, 1], [0, 1])
    anim = FuncAnimation(fig, lambda k: line.set_ydata([0, k]), frames=frames)
    html = anim.to_jshtml()
    plt.close(fig)
    return html


def test_offline_jshtml_is_deterministic() -> None:
    """Re-rendering the same animation stores the same bytes (matplotlib's ids are uuid4)."""
    import re

    raw1, raw2 = _tiny_animation_html(3), _tiny_animation_html(3)
    assert raw1 != raw2  # matplotlib's own output differs run to run
    out1, out2 = fm.offline_jshtml(raw1), fm.offline_jshtml(raw2)
    assert out1 == out2
    # the player still hangs together: one id, used wherever matplotlib used its own
    (old_id,) = set(re.findall(r'id="_anim_img([0-9a-f]{32})"', raw1))
    (new_id,) = set(re.findall(r'id="_anim_img([0-9a-f]{32})"', out1))
    assert old_id not in out1
    assert out1.count(new_id) == raw1.count(old_id) > 10
    assert f"anim{new_id} = new Animation" in out1
    assert f'"_anim_slider{new_id}"' in out1
    assert fm.offline_jshtml(out1) == out1  # idempotent
    other = fm.offline_jshtml(_tiny_animation_html(4))
    assert new_id not in other  # a different animation gets a different id


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: fm.hexagon_target(6, 2.0, beta0=np.nan), "beta0"),
        (lambda: fm.hexagon_target(6, 2.0, beta0="0"), "beta0"),
        (lambda: fm.clock_hand_target(6, 1.0, 0.5, beta=np.inf), "beta"),
        (lambda: fm.clock_hand_target(6, 1.0, 0.5, beta=None), "beta"),
        (lambda: fm.lambda_loop_poles(ct.ss(ct.tf([1.0], [1.0, 1.0])), [0.5, 1.0]), "lam"),
        (lambda: fm.delay_margin(ct.ss(ct.tf([1.0], [1.0, 1.0])), np.ones((2, 2))), "lam"),
        (lambda: fm.gust_disturbance(None, 3, 10.0, 0.2), "rng"),
        (lambda: fm.gust_disturbance(np.random.RandomState(1), 3, 10.0, 0.2), "rng"),
        (lambda: fm.gust_disturbance(1, 3, 10.0, 0.2), "rng"),
    ],
)
def test_bad_targets_gains_and_rng_are_named(call, name) -> None:
    with pytest.raises(ValueError, match=rf"(?<![A-Za-z0-9_]){name}(?![A-Za-z0-9_])"):
        call()


def test_scalar_gain_forms_give_the_same_poles() -> None:
    sys = ct.ss(ct.tf([1.0], [1.0, 1.0, 0.0]))
    ref = fm.lambda_loop_poles(sys, 0.5)
    for lam in (np.float64(0.5), np.array(0.5), np.array([0.5]), 0.5 + 0.0j):
        np.testing.assert_array_equal(fm.lambda_loop_poles(sys, lam), ref)
    hexagon = fm.hexagon_target(6, 2.0, beta0=1)
    np.testing.assert_array_equal(hexagon, fm.hexagon_target(6, 2.0, 1.0))


# ---- crossovers anywhere (issue 14, wrong answer 3) ----------------------------------


@pytest.mark.parametrize("lam", [5000.0, 1e-5, 1.0])
def test_delay_margin_of_an_integrator_at_any_crossover(lam: float) -> None:
    """lam / s crosses |.| = 1 at w = lam with phase margin pi/2: h = pi / (2 lam)."""
    integrator = ct.ss(ct.tf([1.0], [1.0, 0.0]))
    assert fm.delay_margin(integrator, lam) == pytest.approx(np.pi / 2 / lam, rel=1e-10)


def test_delay_margin_of_a_mimo_loop_is_the_worst_channel() -> None:
    """A diagonal loop: the margin is the smaller of the two SISO margins."""
    g1, g2 = ct.tf([2.0], [1.0, 1.0]), ct.tf([3000.0], [1.0, 1000.0, 0.0])
    both = ct.ss(ct.append(ct.ss(g1), ct.ss(g2)))
    want = []
    for g in (g1, g2):
        _, pm, _, _, wc, _ = ct.stability_margins(g)
        want.append(np.radians(pm) / wc)
    assert fm.delay_margin(both, 1.0) == pytest.approx(min(want), rel=1e-9)
    assert fm.delay_margin(ct.ss(g2), 1.0) == pytest.approx(want[1], rel=1e-9)


def test_delay_margin_on_a_given_grid_still_refines_the_crossover() -> None:
    g = ct.ss(ct.tf([2.0], [1.0, 1.0]))
    exact = (np.pi - np.arctan(np.sqrt(3.0))) / np.sqrt(3.0)
    assert fm.delay_margin(g, 1.0, w=[0.1, 1.0, 10.0]) == pytest.approx(exact, rel=1e-12)
    assert fm.delay_margin(g, 1.0, w=[10.0, 20.0]) == np.inf  # the user's grid misses it


# ---- the gain schedule (issue 14, wrong answer 5) -------------------------------------


def test_default_rho_grid_is_the_course_grid_at_two_metres() -> None:
    from course_lib.formation_sim import default_rho_grid

    np.testing.assert_array_equal(default_rho_grid(2.0), np.round(np.arange(0.2, 4.0001, 0.1), 10))
    assert default_rho_grid(10.0)[[0, -1]].tolist() == [1.0, 20.0]


@pytest.mark.parametrize(
    "grid, words",
    [([1.0, 3.0, 2.0], "strictly increasing"), ([2.0], "at least 2 value"), ([0.0, 1.0], "> 0"),
     ([1.0, 1.0, 2.0], "strictly increasing")],
)  # fmt: skip
def test_bad_rho_grid_is_named(grid: list[float], words: str) -> None:
    p, rho, xd, lap, zr, x0 = _six()
    with pytest.raises(ValueError, match=rf"rho_grid.*{words}|{words}.*rho_grid"):
        fm.simulate_formation(p, lap, zr, x0, fm.PID(1.0), rho_grid=grid, t_final=0.2)


def test_schedule_grows_instead_of_clamping() -> None:
    """An orbit at 10 m on the course's 0.2 .. 4 m table: the table grows (no clamp) and the
    run equals one on a table that covers 10 m from the start."""
    p, _, xd = kelly.load_params("stabiltest")
    lap = fm.laplacian(fm.ring_adjacency(6), normalise=True)
    zr = fm.formation_offsets(lap, fm.hexagon_target(6, 10.0))
    a0, _ = kelly.equilibrium(p, 10.0, xd)
    x0 = np.zeros((6, 6))
    x0[:, 0] = 10.0 + 0.2 * np.arange(6)
    x0[:, 1] = fm.hexagon_target(6, 10.0)[:, 1]
    x0[:, 2] = x0[:, 1] + a0
    x0[:, 4:] = xd
    kw = dict(rho_ref=10.0, omega_ref=xd, t_final=15.0, plant="nonlinear", model="derived")
    k = fm.PID(1.0, 2.0, 1.0)
    small = fm.simulate_formation(p, lap, zr, x0, k, rho_grid=np.arange(0.2, 4.01, 0.1), **kw)
    wide = fm.simulate_formation(p, lap, zr, x0, k, rho_grid=np.arange(0.2, 12.05, 0.1), **kw)
    assert not small.schedule_held and small.rho_scheduled[0] < 10.0 < small.rho_scheduled[1]
    np.testing.assert_allclose(small.x, wide.x, atol=1e-8)
    default = fm.simulate_formation(p, lap, zr, x0, k, **kw)  # table 1 .. 20 m by 0.5 m
    np.testing.assert_allclose(default.x[..., 0], wide.x[..., 0], atol=2e-3)


def test_schedule_table_matches_direct_designs_between_nodes() -> None:
    """Linear interpolation of the table against the LQR designed at the radius itself."""
    from course_lib.formation_sim import GainSchedule, default_rho_grid

    p, _, xd = kelly.load_params("stabiltest")
    table = GainSchedule(p, default_rho_grid(2.0), xd, "thesis")
    rhos = np.array([0.6, 1.234, 2.0, 3.95, 7.77, 15.0])
    i, w = table.locate(rhos)
    got = table.at("K", i, w)
    for r, k in zip(rhos, got, strict=True):
        direct = kelly.closed_loop_plant(p, float(r), xd).K
        np.testing.assert_allclose(k, direct, rtol=0, atol=1e-2 * np.abs(direct).max())
    assert table.grid[-1] >= 15.0 and not table.held
    with pytest.warns(RuntimeWarning, match="rho_grid"):
        table.locate(np.array([-1.0, 2.0]))
    assert table.held


# ---- one PID type, results with a picture (issue 14, architecture) --------------------


@pytest.mark.parametrize(
    "k", [fm.PID(2.0), fm.PID(1.0, 2.0), fm.PID(1.0, 2.0, 1.0, 0.05), fm.PID(0.5, None, 1.0, 0.2)]
)
def test_pid_tf_ss_and_call_are_one_controller(k: fm.PID) -> None:
    s = np.array([0.1j, 1.0 + 1.0j, 7.0j])
    np.testing.assert_allclose(k.tf()(s), k(s), rtol=1e-12)
    np.testing.assert_allclose(k.ss()(s), k(s), rtol=1e-9)


def test_steering_pid_controller_is_the_pid_type() -> None:
    from course_lib import steering

    s = np.array([0.1j, 2.0j])
    pid = fm.PID(2.0, 6.0, 3.0, 0.1)
    np.testing.assert_allclose(steering.pid_controller(2.0, 3.0, 6.0, 0.1)(s), pid(s))
    np.testing.assert_allclose(steering.pid_controller(-2.0, 3.0, 6.0, 0.1)(s), -pid(s))
    assert fm.PID(1.0, np.inf).Ti is None  # inf: no integral action, as in pid_controller
    with pytest.raises(ValueError, match="tau"):
        fm.PID(1.0, 2.0, 1.0).ss()  # a pure derivative has no state space


def test_results_plot_on_given_axes() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from course_lib import lqg

    p, rho, xd, lap, zr, x0 = _six()
    sim = fm.simulate_formation(p, lap, zr, x0, fm.PID(1.0), t_final=1.0)
    fig, ax = plt.subplots()
    assert sim.plot(ax) is ax and len(ax.lines) == 3 * 6
    ltr = lqg.ltr_sweep([[-1.0]], [[1.0]], [[1.0]], [[3.0]], [1.0, 1e-4], np.logspace(-1, 1, 5))
    assert len(ltr.plot(ax).lines) == 3 * 6 + 3
    plt.close(fig)


def test_transfer_functions_are_accepted_like_state_space() -> None:
    """Every LTI form python-control accepts: a TransferFunction loop gives the same answers."""
    g_tf = ct.tf([1.0], [1.0, 2.0, 1.0, 0.0])
    g_ss = ct.ss(g_tf)
    assert fm.delay_margin(g_tf, 0.5) == pytest.approx(fm.delay_margin(g_ss, 0.5), rel=1e-12)
    assert [r.stable for r in fm.verdicts(g_tf, [0.5, 3.0])] == [True, False]
    np.testing.assert_allclose(
        np.sort_complex(fm.lambda_loop_poles(g_tf, 0.5)),
        np.sort_complex(np.roots([1.0, 2.0, 1.0, 0.5])),
        atol=1e-10,
    )
    k = fm.PID(1.0, 2.0, 1.0, 0.1)
    s = np.array([0.3j, 2.0j])
    np.testing.assert_allclose(fm.loop_transfer(g_tf, k)(s), g_tf(s) * k(s), rtol=1e-9)


# ---- the gain table designs each radius once, when used (issue 22: 08's cells) --------


def _eager_tables(p, grid, omega, model):
    """The tables as the schedule built them before: every radius designed at once (one
    batched solve of the whole grid, the designs of kelly._closed_loop_designs, which
    test_kelly checks against control.lqr), M and N stacked, differences by np.diff."""
    a, b, k, t = kelly._closed_loop_designs(p, np.asarray(grid, dtype=float), omega, model)
    tabs = {"K": k, "T": t, "M": a - b @ k, "N": b @ t, "B": b}
    return tabs, {n: np.diff(tab, axis=0) for n, tab in tabs.items()}


@pytest.mark.parametrize("seed", range(4))
def test_lazy_schedule_interpolates_exactly_as_the_eager_table(seed) -> None:
    """Radii located in random order, some above the table (it grows at its end spacing):
    every interpolated entry equals, bit for bit, that of the table designed at every
    radius of the same grid up front; the grid grows as the rule says."""
    from course_lib.formation_sim import GainSchedule, default_rho_grid

    rng = np.random.default_rng(seed)
    p, _, xd = kelly.load_params("stabiltest")
    model = ("thesis", "derived")[seed % 2]
    table = GainSchedule(p, default_rho_grid(2.0), xd, model)
    located, top = [], 0.0
    for high in (3.0, 4.6, 6.3):
        rho = rng.uniform(0.25, high, 6)
        top = max(top, rho.max())
        i, w = table.locate(rho)
        located.append((i, w, {n: table.at(n, i, w) for n in "KTMNB"}))
    n_above = int(np.ceil((top - 4.0) / 0.1 - 1e-9))  # grown at the end spacing, 0.1 m
    want_grid = np.append(default_rho_grid(2.0), 4.0 + 0.1 * np.arange(1, n_above + 1))
    np.testing.assert_allclose(table.grid, want_grid, rtol=0, atol=1e-9)
    tabs, diffs = _eager_tables(p, table.grid, xd, model)
    for i, w, got in located:
        for name, value in got.items():
            np.testing.assert_array_equal(value, tabs[name][i] + w * diffs[name][i])
    for name in "KTMNB":
        np.testing.assert_array_equal(table.table(name), tabs[name])
    assert table.table("K").shape == (table.grid.size, 2, 6)


def test_lazy_schedule_designs_only_the_intervals_used() -> None:
    """A run near the reference radius designs the block of rows around it (one batched
    solve of DESIGN_BLOCK radii), not the whole table."""
    from course_lib.formation_sim import DESIGN_BLOCK, GainSchedule, default_rho_grid

    p, _, xd = kelly.load_params("stabiltest")
    table = GainSchedule(p, default_rho_grid(2.0), xd, "thesis")
    table.locate(np.array([1.95, 2.05, 2.08]))  # the intervals 1.9 .. 2.0 .. 2.1 m: rows 17-19
    block = np.arange(16, 16 + DESIGN_BLOCK)
    assert DESIGN_BLOCK == 16 and table.grid.size == 39
    np.testing.assert_array_equal(np.flatnonzero(table._ready), block)
    assert int(table._dready.sum()) == 2


def test_design_cache_is_keyed_by_value_and_read_only() -> None:
    """The gain designs are cached by value: an equal KellyParams made anew finds the same
    arrays, a changed value (params, radius, omega, model) a new design; the arrays are
    read-only (a caller cannot corrupt the cache); the cache stays within its size."""
    from dataclasses import replace

    from course_lib import formation_sim as fs

    p, _, xd = kelly.load_params("stabiltest")
    twin = kelly.KellyParams(p.m, p.mu, p.J, p.psi, p.r_f)
    assert twin is not p
    first = fs._design_point(p, 1.234, xd, "thesis")
    again = fs._design_point(twin, 1.234, xd, "thesis")
    assert all(x is y for x, y in zip(first, again, strict=True))
    for arr in first:
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            arr[0, 0] = 1.0
    heavier = fs._design_point(replace(p, m=p.m * 1.1), 1.234, xd, "thesis")
    others = [
        heavier,
        fs._design_point(p, 1.235, xd, "thesis"),
        fs._design_point(p, 1.234, -xd, "thesis"),
        fs._design_point(p, 1.234, xd, "derived"),
    ]
    for other in others:
        assert not np.array_equal(other[0], first[0])  # K differs
    want = kelly._closed_loop_design(replace(p, m=p.m * 1.1), 1.234, xd, "thesis")
    np.testing.assert_allclose(heavier[0], want[3], rtol=0, atol=1e-11 * np.abs(want[3]).max())
    assert len(fs._design_cache) <= fs.DESIGN_CACHE_SIZE


def test_design_cache_drops_the_least_recently_used(monkeypatch) -> None:
    """Beyond DESIGN_CACHE_SIZE entries the least recently used design goes, and a design
    asked for again is made again, equal to the first."""
    from collections import OrderedDict

    from course_lib import formation_sim as fs

    monkeypatch.setattr(fs, "_design_cache", OrderedDict())
    monkeypatch.setattr(fs, "DESIGN_CACHE_SIZE", 3)
    p, _, xd = kelly.load_params("stabiltest")
    k1 = fs._design_point(p, 1.0, xd, "thesis")[0]
    fs._designs(p, np.array([2.0, 3.0]), xd, "thesis")
    fs._design_point(p, 1.0, xd, "thesis")  # 1.0 used again: 2.0 is now the oldest
    fs._design_point(p, 4.0, xd, "thesis")
    assert [key[1] for key in fs._design_cache] == [3.0, 1.0, 4.0]
    assert fs._design_point(p, 1.0, xd, "thesis")[0] is k1
    k2 = fs._design_point(p, 2.0, xd, "thesis")[0]  # dropped, designed again
    np.testing.assert_array_equal(
        k2, kelly._closed_loop_designs(p, np.array([2.0]), xd, "thesis")[2][0]
    )


def test_grown_grid_does_not_depend_on_the_steps_it_grew_by() -> None:
    """A table grown row by row and one grown at once to the same radius have the same
    radii, bit for bit (one formula from the given grid's end), so the designs made ahead
    of the growth (cached by radius) are the rows' own; each grown row's K is the design
    at its radius."""
    from course_lib import formation_sim as fs

    p, _, xd = kelly.load_params("stabiltest")
    by_rows = fs.GainSchedule(p, fs.default_rho_grid(2.0), xd, "derived")
    for top in np.arange(4.05, 9.0, 0.0937):
        by_rows.locate(np.array([2.0, top]))
    at_once = fs.GainSchedule(p, fs.default_rho_grid(2.0), xd, "derived")
    at_once.locate(np.array([2.0, by_rows.grid[-1]]))
    np.testing.assert_array_equal(by_rows.grid, at_once.grid)
    np.testing.assert_array_equal(by_rows.table("K"), at_once.table("K"))
    rows = np.array([40, 55, by_rows.grid.size - 1])
    want = kelly._closed_loop_designs(p, by_rows.grid[rows], xd, "derived")[2]
    np.testing.assert_array_equal(by_rows.table("K")[rows], want)
