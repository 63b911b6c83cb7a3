"""Tests of course_lib.kelly: equilibrium, linearisations, LQR and P(s)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from course_lib import kelly


@pytest.fixture(params=["stabiltest", "compute"])
def pset(request: pytest.FixtureRequest) -> tuple[kelly.KellyParams, float, float]:
    return kelly.load_params(request.param)


def test_equilibrium_is_a_fixed_point_of_the_error_dynamics(pset: tuple) -> None:
    p, rho, xd = pset
    alpha0, u0 = kelly.equilibrium(p, rho, xd)
    x0 = np.array([rho, 0.3, 0.3 + alpha0, 0.0, xd, xd])
    f = kelly.polar_dynamics(x0, u0, p)
    np.testing.assert_allclose(f, [0.0, xd, xd, 0.0, 0.0, 0.0], atol=1e-12)
    assert u0.sum() > 0  # the fans push


def test_derived_linearisation_equals_numerical_jacobian(pset: tuple) -> None:
    p, rho, xd = pset
    a, b, _ = kelly.linearise(p, rho, xd, "derived")
    an, bn = kelly.numerical_jacobian(p, rho, xd)
    np.testing.assert_allclose(a, an, atol=1e-7)
    np.testing.assert_allclose(b, bn, atol=1e-7)


def test_derived_linearisation_equals_sympy_jacobian() -> None:
    p, rho, xd = kelly.load_params("stabiltest")
    r, be, th, rd, bd, thd, fr, fl = sp.symbols("r beta theta rd bd thd F_R F_L")
    m, mu, j, psi, rf = p.m, p.mu, p.J, p.psi, p.r_f
    f = fr + fl
    rhs = sp.Matrix(
        [
            rd,
            bd,
            thd,
            r * bd**2 - mu / m * rd + f * sp.cos(th - be) / m,
            (-mu * r * bd - 2 * m * rd * bd + f * sp.sin(th - be)) / (m * r),
            (-psi * thd + (fr - fl) * rf) / j,
        ]
    )
    xs = [r, be, th, rd, bd, thd]
    alpha0, u0 = kelly.equilibrium(p, rho, xd)
    at = {r: rho, be: 0, th: alpha0, rd: 0, bd: xd, thd: xd, fr: u0[0], fl: u0[1]}
    a_sym = np.array(rhs.jacobian(xs).subs(at).evalf(), dtype=float)
    b_sym = np.array(rhs.jacobian([fr, fl]).subs(at).evalf(), dtype=float)
    a, b, _ = kelly.linearise(p, rho, xd, "derived")
    np.testing.assert_allclose(a, a_sym, atol=1e-12)
    np.testing.assert_allclose(b, b_sym, atol=1e-12)


def test_thesis_model_differs_in_exactly_two_places(pset: tuple) -> None:
    p, rho, xd = pset
    at, bt, _ = kelly.linearise(p, rho, xd, "thesis")
    ad, bd, _ = kelly.linearise(p, rho, xd, "derived")
    diff_a = np.argwhere(np.abs(at - ad) > 1e-12)
    assert diff_a.tolist() == [[4, 0]]
    assert ad[4, 0] == pytest.approx(-p.mu * xd / (p.m * rho))
    np.testing.assert_allclose(bt[[0, 1, 2, 3, 5]], bd[[0, 1, 2, 3, 5]], atol=1e-12)
    np.testing.assert_allclose(bt[4], -bd[4], atol=1e-12)


def test_closed_loop_plant_has_unit_dc_gain_and_is_stable(pset: tuple) -> None:
    p, rho, xd = pset
    for model in ("thesis", "derived"):
        cl = kelly.closed_loop_plant(p, rho, xd, model)
        assert np.max(np.linalg.eigvals(cl.P.A).real) < 0
        np.testing.assert_allclose(cl.P(0).real, np.eye(2), atol=1e-10)


def test_lqr_gain_solves_the_riccati_equation() -> None:
    import scipy.linalg

    p, rho, xd = kelly.load_params("stabiltest")
    a, b, _ = kelly.linearise(p, rho, xd)
    q, r = kelly.lqr_weights()
    s = scipy.linalg.solve_continuous_are(a, b, q, r)
    np.testing.assert_allclose(
        kelly.lqr_gain(a, b), np.linalg.solve(r, b.T @ s), rtol=1e-8, atol=1e-10
    )


def test_kelly_lqr_gain_is_the_lqg_design_with_thesis_weights() -> None:
    """One LQR implementation: kelly.lqr_gain only adds the thesis's default weights."""
    from course_lib import lqg

    p, rho, xd = kelly.load_params("stabiltest")
    a, b, _ = kelly.linearise(p, rho, xd)
    q, r = kelly.lqr_weights()
    np.testing.assert_array_equal(kelly.lqr_gain(a, b), lqg.lqr_gain(a, b, q, r))
    with pytest.raises(ValueError, match=r"\(A, B\) is not stabilizable"):
        kelly.lqr_gain(np.eye(2), np.zeros((2, 1)), np.eye(2), 1.0)


def test_tiny_r_and_singular_dc_gain_are_named() -> None:
    # R = 1e-12 is solved or refused depending on the LAPACK build (scipy 1.17 solves it
    # here, to 5e-9 of the closed form); 1e-16 is refused everywhere it was tried.
    for tiny in (1e-16, 1e-20):
        with pytest.raises(ValueError, match=r"(?<![A-Za-z])R is too small"):
            kelly.lqr_gain([[0.0, 1.0], [-2.0, -3.0]], _B, np.diag([1.0, 0.0]), tiny)
    a, b = np.diag([-1.0, -2.0]), np.array([[1.0, 0.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match=r"(?<![A-Za-z])C: .*singular"):
        kelly.precompensator(a, b, np.eye(2), np.zeros((2, 2)))


def test_bad_input() -> None:
    p, rho, xd = kelly.load_params("stabiltest")
    with pytest.raises(ValueError, match="rho"):
        kelly.linearise(p, 0.0, xd)
    with pytest.raises(ValueError, match="xidot"):
        kelly.equilibrium(p, rho, 0.0)
    with pytest.raises(ValueError, match="model"):
        kelly.linearise(p, rho, xd, "other")
    with pytest.raises(ValueError, match="which"):
        kelly.load_params("nope")
    with pytest.raises(ValueError, match="m must be > 0"):
        kelly.KellyParams(m=-1.0, mu=1.0, J=1.0, psi=1.0, r_f=1.0)
    with pytest.raises(ValueError, match="radius"):
        kelly.polar_dynamics(np.array([0.0, 0, 0, 0, 0, 0]), np.zeros(2), p)
    a, b, c = kelly.linearise(p, rho, xd)
    with pytest.raises(ValueError, match="stable"):
        kelly.precompensator(a, b, c, np.zeros((2, 6)))


_A = np.array([[0.0, 1.0], [2.0, -1.0]])
_B = np.array([[0.0], [1.0]])


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda p: kelly.polar_dynamics(np.ones(6), [1.0, 1.0], "params"), "p"),
        (lambda p: kelly.equilibrium(None, 2.0, 0.2), "p"),
        (lambda p: kelly.linearise({"m": 5.0}, 2.0, 0.2), "p"),
        (lambda p: kelly.numerical_jacobian(None, 2.0, 0.2), "p"),
        (lambda p: kelly.closed_loop_plant("stabiltest", 2.0, 0.2), "p"),
        (lambda p: kelly.polar_dynamics([1.0, 0, 0, 0, 0, np.nan], [1.0, 1.0], p), "x"),
        (lambda p: kelly.polar_dynamics(np.ones((6, 2, 2)), np.ones((2, 2, 2)), p), "x"),
        (lambda p: kelly.polar_dynamics(np.ones(6), [1.0, np.inf], p), "u"),
        (lambda p: kelly.polar_dynamics(np.ones(6), None, p), "u"),
        (lambda p: kelly.lqr_gain(_A, _B, np.eye(3), np.eye(1)), "Q"),
        (lambda p: kelly.lqr_gain(_A, _B, [[1.0, 1.0], [0.0, 1.0]], np.eye(1)), "Q"),
        (lambda p: kelly.lqr_gain(_A, _B, np.diag([1.0, -1.0]), np.eye(1)), "Q"),
        (lambda p: kelly.lqr_gain(_A, _B, np.eye(2), -1.0), "R"),
        (lambda p: kelly.lqr_gain(_A, _B, np.eye(2), [[np.nan]]), "R"),
        (lambda p: kelly.lqr_gain(_A, _B, np.eye(2), np.eye(2)), "R"),
        (lambda p: kelly.lqr_gain(_A, _B, None, None), "Q"),  # thesis weights are 6 x 6
    ],
)
def test_bad_arguments_name_the_parameter(call, name) -> None:
    p, _, _ = kelly.load_params()
    with pytest.raises(ValueError, match=rf"(?<![A-Za-z0-9_]){name}(?![A-Za-z0-9_])"):
        call(p)


def test_lqr_gain_weights_in_every_accepted_form() -> None:
    ref = kelly.lqr_gain(_A, _B, np.eye(2), np.eye(1))
    np.testing.assert_array_equal(kelly.lqr_gain(_A, _B, [[1, 0], [0, 1]], 1.0), ref)
    semidefinite = kelly.lqr_gain(_A, _B, np.diag([1.0, 0.0]), [[1.0]])
    assert np.all(np.linalg.eigvals(_A - _B @ semidefinite).real < 0)


@pytest.mark.parametrize("model", kelly.MODELS)
@pytest.mark.parametrize("rho", [0.2, 2.0, 37.3])
def test_schedule_design_is_the_public_design_exactly(model, rho) -> None:
    """The gain table's design (no P(s), no second stability check) gives bit for bit the
    A, B, C, K, T of linearise, lqr_gain and precompensator called one by one."""
    p, _, xd = kelly.load_params("stabiltest")
    a, b, c = kelly.linearise(p, rho, xd, model)
    k = kelly.lqr_gain(a, b)
    want = (a, b, c, k, kelly.precompensator(a, b, c, k))
    for got, ref in zip(kelly._closed_loop_design(p, rho, xd, model), want, strict=True):
        np.testing.assert_array_equal(got, ref)


def _care_residual(a: np.ndarray, b: np.ndarray, k: np.ndarray) -> float:
    """Relative residual of the Riccati equation of the thesis weights at the gain ``k``
    (X recovered from ``K = R^-1 B^T X`` by the Lyapunov equation of the closed loop)."""
    import scipy.linalg

    q, r = kelly.lqr_weights()
    acl = a - b @ k
    x = scipy.linalg.solve_continuous_lyapunov(acl.T, -(q + k.T @ r @ k))
    res = a.T @ x + x @ a - x @ b @ np.linalg.solve(r, b.T) @ x + q
    return float(np.abs(res).max() / np.abs(q).max())


@pytest.mark.parametrize("model", kelly.MODELS)
def test_batched_designs_are_the_one_by_one_designs(model) -> None:
    """The gain table's batched Riccati solve (Hamiltonian eigenvectors and a Newton step)
    against control.lqr radius by radius, over the radii a diverging run reaches (0.02 to
    200 m): A, B bit for bit, K and T to 1e-11, and a Riccati residual at round-off."""
    p, _, xd = kelly.load_params("stabiltest")
    rhos = np.array([0.02, 0.2, 0.7, 2.0, 3.3, 10.0, 57.1, 200.0])
    a, b, k, t = kelly._closed_loop_designs(p, rhos, xd, model)
    for j, rho in enumerate(rhos):
        a1, b1, _, k1, t1 = kelly._closed_loop_design(p, float(rho), xd, model)
        np.testing.assert_array_equal(a[j], a1)
        np.testing.assert_array_equal(b[j], b1)
        np.testing.assert_allclose(k[j], k1, rtol=0, atol=1e-11 * np.abs(k1).max())
        np.testing.assert_allclose(t[j], t1, rtol=0, atol=1e-11 * np.abs(t1).max())
        assert _care_residual(a[j], b[j], k[j]) < 1e-10  # round-off (control.lqr's: 1e-12)


def test_batched_design_of_a_radius_does_not_depend_on_its_batch() -> None:
    """A radius designed alone, first or last of a batch gives the same bits (the gain
    cache may be filled by any batch, so a run's numbers must not depend on which)."""
    p, _, xd = kelly.load_params("stabiltest")
    alone = kelly._closed_loop_designs(p, np.array([1.3]), xd, "derived")
    first = kelly._closed_loop_designs(p, np.array([1.3, 0.5, 9.0]), xd, "derived")
    last = kelly._closed_loop_designs(p, np.linspace(0.2, 1.3, 12), xd, "derived")
    for x, y, z in zip(alone, first, last, strict=True):
        np.testing.assert_array_equal(x[0], y[0])
        np.testing.assert_array_equal(x[0], z[-1])


def test_batched_design_falls_back_to_the_checked_design(monkeypatch) -> None:
    """A radius whose batched solution fails a check is designed by control.lqr, one by
    one: here every check is made to fail, and the result is the one-by-one design."""
    p, _, xd = kelly.load_params("stabiltest")
    monkeypatch.setattr(kelly, "CARE_RTOL", -1.0)  # no residual passes
    rhos = np.array([0.5, 2.0])
    _, _, k, t = kelly._closed_loop_designs(p, rhos, xd, "thesis")
    for j, rho in enumerate(rhos):
        _, _, _, k1, t1 = kelly._closed_loop_design(p, float(rho), xd, "thesis")
        np.testing.assert_array_equal(k[j], k1)
        np.testing.assert_array_equal(t[j], t1)
