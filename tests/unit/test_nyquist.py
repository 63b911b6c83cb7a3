"""Tests of course_lib.nyquist on loops whose answer is known (Z = N + P)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from course_lib import nyquist as ny


def _rhp(poles: np.ndarray) -> int:
    return int(np.sum(poles.real > 1e-9))


def _closed_loop_rhp(sys: ct.StateSpace, lam: complex) -> int:
    a, b, c, d = (np.asarray(m, dtype=complex) for m in (sys.A, sys.B, sys.C, sys.D))
    core = np.eye(d.shape[0]) + lam * d
    return _rhp(np.linalg.eigvals(a - lam * b @ np.linalg.solve(core, c)))


@pytest.mark.parametrize(
    "num, den, gain",
    [
        ([1.0], [1.0, 2.0, 1.0], 1.0),  # stable, never encircles
        ([1.0], [1.0, -1.0], 2.0),  # unstable open loop, stabilised: N = -1, P = 1
        ([1.0], [1.0, -1.0], 0.5),  # too little gain: N = 0, P = 1, Z = 1
        ([10.0], [1.0, 3.0, 3.0, 1.0], 1.0),  # (s+1)^-3 with gain 10: Z = 2
        ([1.0, 1.0], [1.0, -2.0, 5.0], 3.0),  # unstable complex pair
    ],
)
def test_siso_matches_python_control_and_poles(num: list, den: list, gain: float) -> None:
    g = ct.tf(num, den)
    sys = ct.ss(g)
    res = ny.det_nyquist(sys, gain)
    ref = ct.nyquist_response(gain * g)
    assert res.count == ref.count
    assert res.open_loop_rhp == _rhp(np.linalg.eigvals(sys.A))
    assert res.closed_loop_rhp == _closed_loop_rhp(sys, gain)


@pytest.mark.parametrize(
    "den, gain, z",
    [
        ([1.0, 1.0, 0.0], 1.0, 0),  # 1/(s(s+1)): always stable
        ([1.0, 0.0, 0.0], 1.0, 2),  # 1/s^2: poles on the axis, never in the open LHP... see below
        ([1.0, 2.0, 1.0, 0.0], 1.0, 0),  # 1/(s (s+1)^2), K = 1 stable
        ([1.0, 2.0, 1.0, 0.0], 3.0, 2),  # K = 3 unstable (critical gain 2)
        ([1.0, 1.0, 4.0, 4.0], 1.0, 2),  # poles at +-2j and -1: any positive gain destabilises
    ],
)
def test_indentation_around_imaginary_axis_poles(den: list, gain: float, z: int) -> None:
    sys = ct.ss(ct.tf([1.0], den))
    res = ny.det_nyquist(sys, gain)
    if den == [1.0, 0.0, 0.0]:
        # 1/(1 + 1/s^2): closed-loop poles at +-j, on the contour: det passes through 0
        assert res.min_abs < 1e-2 and not res.stable
        return
    assert res.closed_loop_rhp == z == _closed_loop_rhp(sys, gain)
    assert res.stable == (z == 0)
    # the small semicircle was mapped: points on it exist and det is large there
    assert np.any(res.segment == 1)


def test_small_semicircle_of_double_integrator_turns_minus_two_pi() -> None:
    """det ~ J / s^2 on the small semicircle: the argument sweeps from +pi to -pi."""
    sys = ct.ss(ct.tf([1.0, 2.0, 1.0], [1.0, 3.0, 0.0, 0.0]))
    res = ny.det_nyquist(sys, 1.0)
    on = res.segment == 1
    turn = np.sum(np.angle(res.values[on][1:] / res.values[on][:-1]))
    assert turn == pytest.approx(-2 * np.pi, abs=0.05)


def _random_stable(rng: np.random.Generator, n: int, m: int, shift: float) -> ct.StateSpace:
    a = rng.normal(size=(n, n))
    a = a - (np.max(np.linalg.eigvals(a).real) + shift) * np.eye(n)
    return ct.ss(a, rng.normal(size=(n, m)), rng.normal(size=(m, n)), np.zeros((m, m)))


@pytest.mark.parametrize("seed", range(6))
def test_mimo_random_z_equals_n_plus_p(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # some open-loop unstable, some stable, MIMO 2x2 and 3x3
    m = 2 + seed % 2
    sys = _random_stable(rng, 5, m, shift=-0.5 if seed % 3 == 0 else 0.5)
    for lam in (0.3, 1.0, 4.0):
        res = ny.det_nyquist(sys, lam)
        assert res.closed_loop_rhp == _closed_loop_rhp(sys, lam)


@pytest.mark.parametrize("lam", [0.5 + 0.8j, 1.2 - 0.4j, 2.0j])
def test_complex_gain_against_closed_loop_poles(lam: complex) -> None:
    rng = np.random.default_rng(7)
    sys = _random_stable(rng, 4, 2, shift=0.3)
    res = ny.det_nyquist(sys, lam)
    assert res.closed_loop_rhp == _closed_loop_rhp(sys, lam)


def test_diagonal_mimo_is_sum_of_siso_counts() -> None:
    g1 = ct.tf([10.0], [1.0, 3.0, 3.0, 1.0])
    g2 = ct.tf([1.0], [1.0, -1.0])
    a = np.block([[ct.ss(g1).A, np.zeros((3, 1))], [np.zeros((1, 3)), ct.ss(g2).A]])
    b = np.block([[ct.ss(g1).B, np.zeros((3, 1))], [np.zeros((1, 1)), ct.ss(g2).B]])
    c = np.block([[ct.ss(g1).C, np.zeros((1, 1))], [np.zeros((1, 3)), ct.ss(g2).C]])
    sys = ct.ss(a, b, c, np.zeros((2, 2)))
    for lam in (0.5, 2.0):
        res = ny.det_nyquist(sys, lam)
        siso = ct.nyquist_response(lam * g1).count + ct.nyquist_response(lam * g2).count
        assert res.count == siso


def test_feedthrough_and_many_gains_share_one_contour() -> None:
    sys = ct.ss(ct.tf([1.0, 0.5], [1.0, 1.0]))  # biproper: D != 0
    lams = np.array([0.5, -0.5, -3.0])
    res = ny.det_nyquist_many(sys, lams)
    for r, lam in zip(res, lams, strict=True):
        assert r.closed_loop_rhp == _closed_loop_rhp(sys, lam)
    assert res[0].contour is res[1].contour


def test_bad_input() -> None:
    sys = ct.ss(ct.tf([1.0], [1.0, 1.0]))
    with pytest.raises(ValueError, match="sys must"):
        ny.det_nyquist("not a system", 1.0)
    with pytest.raises(ValueError, match="square"):
        ny.det_nyquist((np.eye(2), np.ones((2, 1)), np.ones((2, 2)), np.zeros((2, 1))), 1.0)
    with pytest.raises(ValueError, match="max_step"):
        ny.det_nyquist(sys, 1.0, max_step=0.0)
    with pytest.raises(ValueError, match=r"\blam\b"):
        ny.det_nyquist(sys, np.nan)
    with pytest.raises(ValueError, match="indent"):
        ny.d_contour(np.array([0.0, 1e-3j]), radius=10.0, indent=1e-3)
    with pytest.raises(ValueError, match="radius"):
        ny.d_contour(np.array([5j]), radius=5.0, indent=1e-3)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda s: ny.det_nyquist(s, "1"), "lam"),
        (lambda s: ny.det_nyquist(s, np.array([1.0, 2.0])), "lam"),
        (lambda s: ny.det_nyquist(s, complex(1.0, np.inf)), "lam"),
        (lambda s: ny.det_nyquist(s, 1.0, tol=0.0), "tol"),
        (lambda s: ny.det_nyquist(s, 1.0, axis_tol=-1e-7), "axis_tol"),
        (lambda s: ny.det_nyquist(s, 1.0, max_iter=0), "max_iter"),
        (lambda s: ny.det_nyquist(s, 1.0, max_iter=2.0), "max_iter"),
        (lambda s: ny.det_nyquist(s, 1.0, radius="10"), "radius"),
        (lambda s: ny.det_nyquist(s, 1.0, indent=np.nan), "indent"),
        (lambda s: ny.det_nyquist_many(s, [1.0], n=4), "n"),
        (lambda s: ny.det_nyquist_many(s, [[1.0, 2.0]]), "lams"),
        (lambda s: ny.axis_poles(np.ones((2, 3))), "A"),
        (lambda s: ny.axis_poles(np.eye(2), tol=0.0), "tol"),
        (lambda s: ny.d_contour(np.array([[0j]]), 10.0, 0.01), "poles_on_axis"),
        (lambda s: ny.d_contour(np.array([20j]), 10.0, 0.01), "poles_on_axis"),
        (lambda s: ny.evaluate(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), [[0.0]], [1j]), "B"),
        (lambda s: ny.evaluate(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), [0.0], [1j]), "D"),
        (lambda s: ny.evaluate(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), [[0.0]], None), "s"),
        (lambda s: ny.evaluate(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), [[0.0]], [1.0]), "s"),
    ],
)
def test_bad_arguments_name_the_parameter(call, name) -> None:
    sys = ct.ss(ct.tf([1.0], [1.0, 1.0]))
    with pytest.raises(ValueError, match=rf"(?<![A-Za-z0-9_]){name}(?![A-Za-z0-9_])"):
        call(sys)


def test_scalar_gain_forms_agree() -> None:
    sys = ct.ss(ct.tf([1.0], [1.0, 1.0, 0.0]))
    ref = ny.det_nyquist(sys, 2.0)
    for lam in (2, np.float64(2.0), np.array(2.0), 2.0 + 0.0j, np.complex128(2.0)):
        res = ny.det_nyquist(sys, lam)
        assert res.count == ref.count and res.lam == ref.lam
        np.testing.assert_array_equal(res.values, ref.values)


# ---------------------------------------------------------------------------
# issue 14: repeated axis poles, closed-loop poles in an indentation, a small radius
# ---------------------------------------------------------------------------


def _cl_rhp_feedback(sys: ct.StateSpace, lam: float) -> int:
    return _rhp(ct.feedback(lam * sys, np.eye(sys.ninputs)).poles())


def test_double_oscillator_series_is_unstable() -> None:
    osc = ct.ss([[0, 1], [-1, 0]], [[0], [1]], [[1, 0]], 0)
    G = ct.series(osc, osc) * ct.ss(ct.tf([1, 1.5, 0.75], [1, 3, 3]))
    res = ny.det_nyquist(G, 0.3)
    assert _cl_rhp_feedback(G, 0.3) == 2
    assert res.closed_loop_rhp == 2 and not res.stable and res.agrees
    assert np.allclose(res.indent_poles, [-1j, 1j], atol=1e-9)


def test_companion_form_double_oscillator() -> None:
    G = ct.ss(ct.tf([1.0], [1.0, 0.0, 2.0, 0.0, 1.0]))  # (s^2 + 1)^2, companion form
    res = ny.det_nyquist(G, 0.3)
    assert res.closed_loop_rhp == _cl_rhp_feedback(G, 0.3) and res.agrees


@pytest.mark.parametrize("seed", range(5))
def test_double_integrator_in_other_coordinates(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    b, c = np.array([[0.0], [1.0], [1.0]]), np.array([[1.0, 0.5, 1.0]])
    t = rng.normal(size=(3, 3)) + 2 * np.eye(3)
    ti = np.linalg.inv(t)
    G = ct.ss(t @ a @ ti, t @ b, c @ ti, 0.0)
    for lam in (0.5, 2.0, -1.0):
        res = ny.det_nyquist(G, lam)
        assert res.count >= -res.open_loop_rhp
        assert res.closed_loop_rhp == _cl_rhp_feedback(G, lam)


def test_closed_loop_pole_inside_an_indentation_is_not_stable() -> None:
    s = ct.tf("s")
    G = ct.ss((s + 1) / s) * ct.ss(s / ((s + 1) * (s + 2)))  # PI times a plant with zero at 0
    res = ny.det_nyquist(G, 0.5)
    assert res.on_axis and not res.stable
    assert np.min(np.abs(res.closed_loop_poles)) < 1e-9


def test_too_small_radius_is_rejected() -> None:
    s = ct.tf("s")
    with pytest.raises(ValueError, match=r"\bradius must exceed every"):
        ny.det_nyquist(-100 / (s + 1), 1.0, radius=10.0)
    assert not ny.det_nyquist(-100 / (s + 1), 1.0).stable


def test_indent_outside_its_range_is_rejected() -> None:
    G = ct.ss(ct.tf([1.0], [1.0, 1.0, 0.0]))
    with pytest.raises(ValueError, match=r"\bindent must lie between"):
        ny.det_nyquist(G, 1.0, indent=5.0)


def test_max_iter_running_out_warns() -> None:
    G = ct.ss(ct.tf([10.0], [1.0, 3.0, 3.0, 1.0]))
    with pytest.warns(ny.NyquistAccuracyWarning) as record:
        res = ny.det_nyquist(G, 1.0, n=8, max_iter=1, max_step=0.01)
    messages = " ".join(str(w.message) for w in record)
    assert "max_iter = 1" in messages
    assert res.agrees == (res.closed_loop_rhp == 2)  # a coarse contour may miscount: said so


def test_transfer_function_and_state_space_agree() -> None:
    g = ct.tf([1.0, 1.0], [1.0, -2.0, 5.0])
    a = ny.det_nyquist(g, 3.0)
    b = ny.det_nyquist(ct.ss(g), 3.0)
    assert (a.count, a.closed_loop_rhp) == (b.count, b.closed_loop_rhp)
    mimo = ct.tf([[[1.0], [0.5]], [[0.0], [2.0]]], [[[1.0, 1.0], [1.0, 2.0]], [[1.0], [1.0, 3.0]]])
    res = ny.det_nyquist(mimo, 1.0)
    assert res.stable and res.agrees


def test_scaled_closed_loop_matches_feedback() -> None:
    G = ct.ss(ct.tf([1.0, 2.0], [1.0, 3.0, 2.0, 0.0]))
    acl = ny.scaled_closed_loop(G, 1.7)
    ref = np.sort_complex(ct.feedback(1.7 * G, 1).poles())
    assert np.allclose(np.sort_complex(np.linalg.eigvals(acl)), ref)
    assert ny.scaled_closed_loop(G, [1.0, 2.0]).shape == (2, 3, 3)


def test_axis_poles_merge_rounding_twins_of_a_repeated_pole() -> None:
    """A Jordan block at +-j in random coordinates: eigenvalues split by ~1e-8, one
    cluster each, centred on the axis to rounding accuracy."""
    rng = np.random.default_rng(3)
    a = np.kron(np.eye(2), [[0.0, 1.0], [-1.0, 0.0]]) + np.kron(np.eye(2, k=1), np.eye(2))
    t = rng.normal(size=(4, 4)) + 2 * np.eye(4)
    at = t @ a @ np.linalg.inv(t)
    eig = np.linalg.eigvals(at)
    assert np.max(np.abs(eig.real)) > 1e-12  # rounding really split them
    poles = ny.axis_poles(at)
    np.testing.assert_allclose(poles, [-1j, 1j], atol=1e-9)


def test_result_plot_draws_the_curve() -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    res = ny.det_nyquist(ct.tf([1.0], [1.0, 1.0, 0.0]), 1.0)
    ax = res.plot(Figure().add_subplot())
    assert ax.has_data() and "N = 0" in ax.get_title()


# ---------------------------------------------------------------------------
# issue 23: high-order transfer functions (companion realisations of norm 1e7 - 1e24)
# ---------------------------------------------------------------------------


def _lag10() -> ct.TransferFunction:
    """The stable tenth-order lag 1 / ((s + 1)(s + 2) ... (s + 10))."""
    return ct.tf([1.0], np.real(np.poly(-np.arange(1.0, 11.0))))


def _pade_lag(delay: float, order: int = 8) -> ct.TransferFunction:
    """A first-order lag behind an ``order``-th order Pade delay."""
    return ct.tf([1.0], [1.0, 1.0]) * ct.tf(*ct.pade(delay, order))


def _roots_rhp(sys: ct.TransferFunction, lam: complex) -> int:
    return _rhp(np.linalg.eigvals(ny.scaled_closed_loop(sys, lam)))


@pytest.mark.parametrize("lam", [1.0, 1e3, 1e6, 0.5 + 0.5j])
def test_tenth_order_lag_has_no_pole_on_the_axis(lam: complex) -> None:
    g = _lag10()
    assert np.linalg.norm(ct.ss(g).A, 2) > 1e7  # the companion realisation
    res = ny.det_nyquist(g, lam)
    assert res.indent_poles.size == 0 and not res.on_axis
    assert res.closed_loop_rhp == _roots_rhp(g, lam) == 0
    assert res.stable and res.agrees


@pytest.mark.parametrize("delay", [1.0, 0.1, 0.01])
def test_axis_poles_of_a_pade_companion_is_empty(delay: float) -> None:
    assert ny.axis_poles(ct.ss(_pade_lag(delay)).A).size == 0
    assert ny.axis_poles(ct.ss(_lag10()).A).size == 0


@pytest.mark.parametrize(
    "delay, lam", [(1.0, 0.5), (1.0, 2.0), (1.0, 5.0), (0.1, 2.0), (0.1, 20.0), (0.01, 5.0)]
)
def test_pade_delayed_lag_against_roots_and_python_control(delay: float, lam: float) -> None:
    g = _pade_lag(delay)
    res = ny.det_nyquist(g, lam)
    z = _roots_rhp(g, lam)
    assert res.count == ct.nyquist_response(lam * g).count == z  # P = 0
    assert res.closed_loop_rhp == z and res.stable == (z == 0) and res.agrees
    assert not res.on_axis and res.indent_poles.size == 0


@pytest.mark.parametrize("lam", [1.0 + 1.0j, -0.5j, 3.0 * np.exp(2.5j), 6.0 * np.exp(-0.3j)])
def test_pade_delayed_lag_complex_gain_against_roots(lam: complex) -> None:
    g = _pade_lag(1.0)
    res = ny.det_nyquist(g, lam)
    z = _roots_rhp(g, lam)
    assert res.closed_loop_rhp == z and res.stable == (z == 0) and res.agrees


def test_pade_delayed_integrator_indents_only_at_the_origin() -> None:
    g = ct.tf([1.0], [1.0, 1.0, 0.0]) * ct.tf(*ct.pade(0.1, 10))
    np.testing.assert_allclose(ny.axis_poles(ct.ss(g).A), [0.0], atol=1e-9)
    for lam in (0.5, 8.0, 30.0):
        res = ny.det_nyquist(g, lam)
        assert res.indent_poles.size == 1
        assert res.closed_loop_rhp == _roots_rhp(g, lam) and res.agrees
