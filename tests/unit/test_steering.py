"""course_lib.steering on its own."""

import math

import control as ct
import numpy as np
import pytest

from course_lib import plotting, poles, steering
from course_lib.data import load_data, values

SECTOR = steering.Sector(0.3, 0.5, 0.7)  # an illustrative sector (P26's numbers)
A = np.array([[-0.90, -0.42], [-4.8, -2.3]])
B = np.array([-0.13, 1.4])


def test_pole_regions_live_with_the_control_tools_and_stay_importable_from_steering():
    """Sector, slow_poles and sector_check moved to course_lib.poles (a pole region is a
    control concept); steering (notebook 05) and plotting use the very same objects."""
    for name in ("Sector", "slow_poles", "sector_check"):
        assert getattr(steering, name) is getattr(poles, name)
    assert plotting.Sector is poles.Sector and steering.SECTOR is poles.SECTOR
    assert "Sector" not in steering.__all__ and "Sector" in poles.__all__


def test_sway_yaw_matrices_reduces_to_identity_mass_case():
    # With unit mass matrix (m=1, Iz=1, xG=0, no added mass) A is just F.
    Am, Bm = steering.sway_yaw_matrices(1, 1, 0, 0, 0, -2, 0.5, 0.1, 0, 0, 0.3, -1, -0.2)
    np.testing.assert_allclose(Am, [[-2, 0.5 - 1], [0.3, -1]])
    np.testing.assert_allclose(Bm.ravel(), [0.1, -0.2])


def test_sway_yaw_matrices_bad_input():
    coef = values(load_data("container_ship")["coefficients"])
    with pytest.raises(ValueError, match=r"coefficients\['m'\] must be > 0"):
        steering.sway_yaw_matrices(**{**coef, "m": -0.1})
    with pytest.raises(ValueError, match=r"coefficients\['Nv'\] must be finite"):
        steering.sway_yaw_matrices(**{**coef, "Nv": np.nan})
    with pytest.raises(ValueError, match="positive definite"):
        steering.sway_yaw_matrices(**{**coef, "Yvdot": 0.1})


def test_rate_factors_match_python_control():
    f = steering.rate_transfer_factors(A, B)
    G = ct.tf(ct.ss(A, B.reshape(2, 1), [[0, 1]], 0))
    np.testing.assert_allclose(sorted(-G.poles().real), sorted([f.p1, f.p2]), rtol=1e-12)
    np.testing.assert_allclose(-G.zeros().real, [f.z1], rtol=1e-12)
    w = np.logspace(-3, 2, 50)
    np.testing.assert_allclose(f.tf()(1j * w), G(1j * w), rtol=1e-10)
    assert abs(f.p1) < abs(f.p2)


def test_rate_factors_other_output():
    # Sway-velocity output: same poles, different zero.
    f = steering.rate_transfer_factors(A, B, C=[1, 0])
    G = ct.tf(ct.ss(A, B.reshape(2, 1), [[1, 0]], 0))
    np.testing.assert_allclose(-G.zeros().real, [f.z1], rtol=1e-12)


def test_rate_factors_bad_input():
    with pytest.raises(ValueError, match="A must have shape"):
        steering.rate_transfer_factors(np.eye(3), B)
    with pytest.raises(ValueError, match=r"B must have shape \(2, 1\)"):
        steering.rate_transfer_factors(A, [1, 2, 3])
    with pytest.raises(ValueError, match="C B = 0"):
        steering.rate_transfer_factors(A, [1, 0])


def test_pid_controller_forms():
    s = ct.tf("s")
    C = steering.pid_controller(2.0, 3.0, 4.0)
    w = np.array([0.1, 1.0, 10.0])
    np.testing.assert_allclose(C(1j * w), 2 * (1 + 3 * 1j * w + 1 / (4 * 1j * w)))
    Cf = steering.pid_controller(2.0, 3.0, np.inf, tau_f=0.1)
    np.testing.assert_allclose(Cf(1j * w), 2 * (1 + 3 * 1j * w / (0.1 * 1j * w + 1)))
    assert isinstance(steering.pid_controller(0.0, 1.0, 1.0) * s, ct.TransferFunction)
    for bad in [dict(tau_i=0), dict(tau_i=-1), dict(tau_i="x"), dict(tau_d=-1)]:
        args = dict(kp=1.0, tau_d=1.0, tau_i=1.0) | bad
        with pytest.raises(ValueError, match=next(iter(bad))):
            steering.pid_controller(**args)


def test_slow_poles_and_sector():
    p = np.array([-10, -0.3 + 0.1j, -0.3 - 0.1j, -0.4])
    slow = steering.slow_poles(p, 3)
    assert -10 not in slow
    ok, wn, zeta = steering.sector_check(slow, SECTOR)
    assert ok
    assert not steering.sector_check([-0.1 + 0.4j], SECTOR)[0]  # too lightly damped
    with pytest.raises(ValueError, match="sector: wn_max must be > wn_min"):
        steering.sector_check(p, (0.5, 0.3, 0.7))
    with pytest.raises(ValueError, match="n must be <="):
        steering.slow_poles(p, 5)


def test_sector_gain_interval_brackets_the_sector():
    P = steering.heading_transfer_function(A, B)
    lo, hi = steering.sector_gain_interval(P, 2.0, 6.0, SECTOR)
    inside = lambda k: steering.sector_check(
        steering.slow_poles(ct.feedback(P * steering.pid_controller(k, 2, 6), 1).poles(), 3),
        SECTOR)[0]  # fmt: skip
    assert inside(lo * (1 + 1e-6)) and inside(hi * (1 - 1e-6)) and inside(0.5 * (lo + hi))
    assert not inside(lo * (1 - 1e-3)) and not inside(hi * (1 + 1e-3))
    with pytest.raises(ValueError, match="no gain"):
        steering.sector_gain_interval(P, 2.0, 6.0, SECTOR, kp_max=0.5)
    with pytest.raises(TypeError, match="P must be"):
        steering.sector_gain_interval("P", 2.0, 6.0, SECTOR)


def test_loopshaping_gives_integrator_loop():
    P = steering.heading_transfer_function(A, B)
    C = steering.loopshaping_controller(P, 2.0)
    w = np.logspace(-2, 2, 30)
    np.testing.assert_allclose((P * C)(1j * w), 2.0 / (1j * w), rtol=1e-9)
    with pytest.raises(ValueError, match="wc must be > 0"):
        steering.loopshaping_controller(P, 0)
    nmp = ct.tf([1, -1], [1, 2, 1])
    with pytest.raises(ValueError, match="right-half-plane zeros"):
        steering.loopshaping_controller(nmp, 1.0)


def test_dimensional_gains_frequency_response():
    # C(s') with s' = s L/U must equal Kp + Ki/s + Kd s at every real frequency.
    kp, td, ti, L, U = 1.3, 2.0, 6.0, 175.0, 8.0
    g = steering.dimensional_pid_gains(kp, td, ti, L, U)
    w = np.logspace(-3, 0, 20)  # rad/s
    C = steering.pid_controller(kp, td, ti)
    np.testing.assert_allclose(C(1j * w * L / U), g["Kp"] + g["Ki"] / (1j * w) + g["Kd"] * 1j * w)
    with pytest.raises(ValueError, match="U must be > 0"):
        steering.dimensional_pid_gains(kp, td, ti, L, 0.0)


def test_spiral_curve_properties():
    st = steering.SpiralCurve(K=1, n1=0.5, n3=1)
    assert st.stable and st.r_zero == 0 and st.delta_loop == 0
    r = np.linspace(-1, 1, 101)
    assert np.all(np.diff(st.rudder(r)) > 0)  # monotonic: one turn per rudder angle
    un = steering.SpiralCurve(K=2, n1=-0.3, n3=0.7)
    np.testing.assert_allclose(un.rudder([un.r_zero]), [0], atol=1e-14)
    h = 1e-6
    slope = (un.rudder([un.r_turn + h]) - un.rudder([un.r_turn - h])) / (2 * h)
    np.testing.assert_allclose(slope, [0], atol=1e-6)
    with pytest.raises(ValueError, match="n3 must be > 0"):
        steering.SpiralCurve(K=1, n1=0.5, n3=-1)
    with pytest.raises(ValueError, match="K must be > 0"):
        steering.SpiralCurve(K=0, n1=0.5, n3=1)


def test_spiral_test_simulation_stable_follows_curve():
    st = steering.SpiralCurve(K=1, n1=0.5, n3=1)
    d, r = steering.spiral_test_simulation(st, 0.5, n_steps=11)
    np.testing.assert_allclose(st.rudder(r), d, atol=1e-6)


@pytest.mark.parametrize("n_slow", [0, 2.0, "3", None, 99])
def test_sector_gain_interval_names_n_slow(n_slow):
    P = steering.heading_transfer_function(A, B)
    with pytest.raises(ValueError, match=r"\bn_slow\b"):
        steering.sector_gain_interval(P, 2.0, 6.0, SECTOR, n_slow=n_slow, n_grid=20)


def test_sector_excess_sign_matches_sector_check():
    P = steering.heading_transfer_function(A, B)
    for kp in (0.5, 1.3, 2.5):
        ex = steering.sector_excess(P, 2.0, 6.0, kp, SECTOR)
        poles = ct.feedback(P * steering.pid_controller(kp, 2.0, 6.0), 1).poles()
        ok = steering.sector_check(steering.slow_poles(poles, 3), SECTOR)[0]
        assert (ex >= 0) == ok
    with pytest.raises(ValueError, match="n_slow must be <="):
        steering.sector_excess(P, 2.0, 6.0, 1.3, SECTOR, n_slow=9)


def test_rate_factors_of_a_ship_with_complex_poles_match_python_control():
    """An oscillatory sway-yaw pair (complex eigenvalues of A): p1, p2 conjugate."""
    Ac, Bc = np.array([[-0.5, -2.0], [1.5, -0.8]]), np.array([0.2, 1.0])
    f = steering.rate_transfer_factors(Ac, Bc)
    assert isinstance(f.p1, complex) and f.p1 == np.conj(f.p2) and abs(f.p1) <= abs(f.p2)
    G = ct.tf(ct.ss(Ac, Bc.reshape(2, 1), [[0, 1]], 0))
    np.testing.assert_allclose(np.sort_complex(-G.poles()), np.sort_complex([f.p1, f.p2]))
    w = np.array([0.1, 1.0, 3.0])
    np.testing.assert_allclose(f.tf()(1j * w), G(1j * w), rtol=1e-12)
    H = steering.heading_transfer_function(Ac, Bc)
    np.testing.assert_allclose(H(1j * w), G(1j * w) / (1j * w), rtol=1e-12)


def test_unstable_ship_orders_poles_by_magnitude():
    f = steering.rate_transfer_factors(np.array([[-0.9, -0.43], [-4.81, -2.28]]), B)
    assert abs(f.p1) <= abs(f.p2) and f.p1 < 0  # -p1 > 0: the unstable pole


def test_sway_yaw_mapping_and_fossen_convention():
    coef = dict(m=0.00792, Iz=0.000456, xG=-0.05, Yvdot=-0.00705, Yrdot=0.0, Yv=-0.0116,
                Yr=0.00242, Ydelta=-0.00258, Nvdot=0.0, Nrdot=-0.000419, Nv=-0.00385,
                Nr=-0.00222, Ndelta=0.00126)  # fmt: skip
    A1, B1 = steering.sway_yaw_matrices(**coef)
    A2, B2 = steering.sway_yaw_matrices(coef)
    assert np.array_equal(A1, A2) and np.array_equal(B1, B2)
    fossen = dict(coef, Yr=coef["Yr"] - coef["m"], Nr=coef["Nr"] - coef["m"] * coef["xG"],
                  Ydelta=-coef["Ydelta"], Ndelta=-coef["Ndelta"])  # fmt: skip
    A3, B3 = steering.sway_yaw_matrices(fossen, convention="fossen")
    np.testing.assert_allclose(A3, A1, rtol=1e-12)
    np.testing.assert_allclose(B3, B1, rtol=1e-12)
    with pytest.raises(ValueError, match=r"\bconvention must be one of"):
        steering.sway_yaw_matrices(coef, convention="mss")
    with pytest.raises(ValueError, match=r"\bcoefficients is missing"):
        steering.sway_yaw_matrices({"m": 1.0})
    with pytest.raises(ValueError, match=r"\bYv is given twice"):
        steering.sway_yaw_matrices(coef, Yv=1.0)


def test_sector_gain_interval_flags_the_search_limits():
    """Issue 14: 1/(s(s+1)), tau_d = 2, tau_i = 6, sector (0.01, 20, 0.2), n_slow = 1."""
    s = ct.tf("s")
    P1 = 1 / (s * (s + 1))
    for kp_max in (2.0, 60.0):
        with pytest.warns(steering.SectorSearchWarning, match="kp_max"):
            r = steering.sector_gain_interval(P1, 2.0, 6.0, (0.01, 20.0, 0.2), n_slow=1,
                                              kp_max=kp_max)  # fmt: skip
        assert r.at_high_limit and not r.at_low_limit and r.high == kp_max
        assert r.low == pytest.approx(0.0394991598, rel=1e-8)  # not kp_max / n_grid
        ex = lambda k: steering.sector_excess(P1, 2.0, 6.0, k, (0.01, 20.0, 0.2), n_slow=1)
        assert ex(r.low * (1 - 1e-6)) < 0 < ex(r.low * (1 + 1e-6))


def test_sector_functions_accept_state_space():
    P = steering.heading_transfer_function(A, B)
    a = steering.sector_gain_interval(P, 2.0, 6.0, SECTOR)
    b = steering.sector_gain_interval(ct.ss(P), 2.0, 6.0, SECTOR)
    np.testing.assert_allclose(a, b, rtol=1e-9)
    Ca = steering.loopshaping_controller(ct.ss(P), 0.2)
    np.testing.assert_allclose(Ca(0.3j), steering.loopshaping_controller(P, 0.2)(0.3j))


def test_sector_excess_equals_feedback_poles():
    """The characteristic polynomial shortcut against control.feedback's poles."""
    P = steering.heading_transfer_function(A, B)
    for kp, ti in ((0.7, 6.0), (1.3, 6.0), (2.0, math.inf)):
        poles = ct.feedback(P * steering.pid_controller(kp, 2.0, ti), 1).poles()
        slow = steering.slow_poles(poles, 3)
        _, wn, zeta = steering.sector_check(slow, SECTOR)
        ref = min(np.min(wn - 0.3), np.min(0.5 - wn), np.min(zeta - 0.7))
        assert steering.sector_excess(P, 2.0, ti, kp, SECTOR) == pytest.approx(ref, abs=1e-9)


def test_dimensional_gains_accept_no_integral_action():
    g = steering.dimensional_pid_gains(1.5, 2.0, math.inf, 100.0, 5.0)
    assert g["Ki"] == 0.0 and g["Kd"] == pytest.approx(1.5 * 2.0 * 20.0)


def test_sway_yaw_coefficients_given_once_in_any_form():
    coef = values(load_data("container_ship")["coefficients"])
    ordered = [coef[k] for k in steering.SWAY_YAW_KEYS]
    A1, _ = steering.sway_yaw_matrices(*ordered)
    A2, _ = steering.sway_yaw_matrices(*ordered[:12], Ndelta=coef["Ndelta"])
    A3, _ = steering.sway_yaw_matrices(m=coef, convention="course")
    assert np.array_equal(A1, A2) and np.array_equal(A1, A3)
    with pytest.raises(ValueError, match=r"\bm is given twice"):
        steering.sway_yaw_matrices(*ordered, m=1.0)
    with pytest.raises(TypeError, match="at most 13 positional"):
        steering.sway_yaw_matrices(*ordered, 1.0)
    with pytest.raises(ValueError, match=r"coefficients has unknown keys \['Xu'\]"):
        steering.sway_yaw_matrices(**coef, Xu=1.0)


def test_sector_takes_a_sector_or_its_three_numbers():
    P = steering.heading_transfer_function(A, B)
    by_object = steering.sector_gain_interval(P, 2.0, 6.0, SECTOR)
    by_tuple = steering.sector_gain_interval(P, 2.0, 6.0, (0.3, 0.5, 0.7))
    by_mapping = steering.sector_gain_interval(
        P, 2.0, 6.0, dict(wn_min=0.3, wn_max=0.5, zeta_min=0.7)
    )
    assert tuple(by_object) == tuple(by_tuple) == tuple(by_mapping)
    assert tuple(SECTOR) == (0.3, 0.5, 0.7)
    with pytest.raises(TypeError, match=r"\bsector\b"):
        steering.sector_gain_interval(P, 2.0, 6.0)  # no course default any more
    with pytest.raises(ValueError, match=r"sector: zeta_min must be in \[-1, 1\]"):
        steering.sector_check([-0.3], (0.3, 0.5, 1.5))


def test_sector_margins_against_the_definitions():
    rng = np.random.default_rng(7)
    poles = rng.normal(size=20) + 1j * rng.normal(size=20)
    m = SECTOR.margins(poles)
    wn = np.hypot(poles.real, poles.imag)
    zeta = -poles.real / wn
    np.testing.assert_allclose(m, [wn - 0.3, 0.5 - wn, zeta - 0.7])
    inside = (wn >= 0.3) & (wn <= 0.5) & (zeta >= 0.7)
    for p, ok in zip(poles, inside, strict=True):
        assert steering.sector_check([p], SECTOR)[0] == ok
