"""Unit tests of course_lib.hydro: closed forms, limits, independent integrations, bad input."""

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import brentq

from course_lib import hydro

RHO = 1000.0


def close(a, b, rtol=1e-9, atol=0.0):
    np.testing.assert_allclose(a, b, rtol=rtol, atol=atol)


# ---------------------------------------------------------------- slender body: closed forms
def test_cylinder_pointed_closed_form():
    a, L, U = 0.7, 12.0, 3.0
    d = hydro.slender_body_derivatives(hydro.cylinder_profile(a, L), U, RHO)
    m = RHO * math.pi * a * a * L
    close(d.Z_wdot, -m)
    close(d.M_qdot, -m * L * L / 12)
    close(d.M_w, U * m)
    assert d.Z_w == 0.0 and d.Z_q == 0.0 and d.M_q == 0.0
    assert math.isinf(d.aerodynamic_centre) and d.aerodynamic_centre > 0


def test_cylinder_flat_tail_about_other_reference():
    """Reference point shifted: the derivatives follow the transfer rules."""
    a, L, U, rt, xr = 0.5, 10.0, 2.0, 0.3, 1.5
    p = hydro.cylinder_profile(a, L, rt)
    d0 = hydro.slender_body_derivatives(p, U, RHO, x_ref=0.0)
    d1 = hydro.slender_body_derivatives(p, U, RHO, x_ref=xr)
    # force terms do not depend on the reference; moments transfer as M1 = M0 + xr Z
    close(d1.Z_w, d0.Z_w)
    close(d1.Z_wdot, d0.Z_wdot)
    close(d1.M_w, d0.M_w + xr * d0.Z_w)
    close(d1.M_wdot, d0.M_wdot + xr * d0.Z_wdot)
    close(d1.Z_q, d0.Z_q + xr * d0.Z_w)
    close(d1.M_q, d0.M_q + xr * (d0.Z_q + d0.M_w) + xr * xr * d0.Z_w)
    # the aerodynamic centre is a station: the same from either reference
    close(d1.aerodynamic_centre, d0.aerodynamic_centre)


def test_tapered_cylinder_against_sympy():
    """Linear tapers of finite length: quad against sympy's exact integrals."""
    a, L, rt, ell, U = 0.5, 17.0, 0.4, 1.2, 2.0
    x = sp.symbols("x", real=True)
    xt, xn = -L / 2, L / 2
    r_tail = rt + (a - rt) * (x - xt) / ell
    r_nose = a * (xn - x) / ell
    pieces = [(r_tail, xt, xt + ell), (sp.Float(a), xt + ell, xn - ell), (r_nose, xn - ell, xn)]

    def integral(k):
        return float(
            sum(sp.integrate(sp.pi * RHO * r**2 * x**k, (x, lo, hi)) for r, lo, hi in pieces)
        )

    d = hydro.slender_body_derivatives(hydro.cylinder_profile(a, L, rt, taper=ell), U, RHO)
    mb = RHO * math.pi * rt * rt
    close(d.Z_wdot, -integral(0))
    close(d.M_wdot, integral(1))
    close(d.M_qdot, -integral(2))
    close(d.M_w, U * integral(0) + U * xt * mb)
    close(d.M_q, -U * integral(1) - U * xt * xt * mb)


def test_taper_converges_to_ideal():
    ideal = hydro.slender_body_derivatives(hydro.cylinder_profile(0.5, 17.0, 0.4), 2.0, RHO)
    errs = []
    for ell in (1.0, 0.1, 0.01):
        d = hydro.slender_body_derivatives(
            hydro.cylinder_profile(0.5, 17.0, 0.4, taper=ell), 2.0, RHO
        )
        errs.append(abs(d.M_w / ideal.M_w - 1))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-3


def test_ellipsoid_closed_forms():
    L, D, U = 35.0, 5.0, 1.5
    a, b = L / 2, D / 2
    d = hydro.slender_body_derivatives(hydro.ellipsoid_profile(L, D), U, RHO)
    V = 4 / 3 * math.pi * a * b * b
    close(d.Z_wdot, -RHO * V)
    close(d.M_qdot, -RHO * V * a * a / 5)
    close(d.M_w, RHO * U * V)
    assert abs(d.M_wdot) < 1e-9 * RHO * V * a


def test_user_table_against_simpson():
    """A tabulated (piecewise-linear) profile: quad against a fine composite Simpson rule."""
    from scipy.integrate import simpson

    xs = [-5.0, -4.0, -1.0, 2.0, 4.5, 5.0]
    rs = [0.2, 0.6, 0.8, 0.75, 0.4, 0.0]
    p = hydro.profile_from_points(xs, rs)
    d = hydro.slender_body_derivatives(p, 2.0, RHO, x_ref=0.5)
    total = 0.0
    moment2 = 0.0
    for lo, hi in zip(xs[:-1], xs[1:], strict=True):
        x = np.linspace(lo, hi, 201)
        ma = RHO * math.pi * np.interp(x, xs, rs) ** 2
        total += simpson(ma, x=x)
        moment2 += simpson((x - 0.5) ** 2 * ma, x=x)
    close(d.Z_wdot, -total, rtol=1e-10)
    close(d.M_qdot, -moment2, rtol=1e-10)
    close(d.Z_w, -2.0 * RHO * math.pi * 0.2**2)


def test_callable_profile_matches_ellipsoid():
    L, D = 20.0, 4.0

    def r(x):
        return (D / 2) * math.sqrt(max(1 - (2 * x / L) ** 2, 0.0))

    p = hydro.profile_from_callable(r, -L / 2, L / 2)
    d1 = hydro.slender_body_derivatives(p, 1.0, RHO)
    d2 = hydro.slender_body_derivatives(hydro.ellipsoid_profile(L, D), 1.0, RHO)
    close(d1.Z_wdot, d2.Z_wdot)
    close(d1.M_qdot, d2.M_qdot)
    close(hydro.added_mass_per_length(p, 0.0, RHO), RHO * math.pi * (D / 2) ** 2)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "call,param",
    [
        (lambda: hydro.cylinder_profile(-0.5, 17.0), "radius"),
        (lambda: hydro.cylinder_profile(0.5, 0.0), "length"),
        (lambda: hydro.cylinder_profile(0.5, 17.0, tail_radius=0.6), "tail_radius"),
        (lambda: hydro.cylinder_profile(0.5, 17.0, taper=9.0), "taper"),
        (lambda: hydro.ellipsoid_profile(0.0, 1.0), "length"),
        (lambda: hydro.ellipsoid_profile(7.0, 1.0, base_radius=-0.1), "base_radius"),
        (lambda: hydro.profile_from_callable(lambda x: x - 1.0, 0.0, 2.0), "radius"),
        (lambda: hydro.profile_from_callable(lambda x: np.array([1.0, 2.0]), 0.0, 2.0), "radius"),
        (lambda: hydro.profile_from_callable(3.0, 0.0, 2.0), "radius"),
        (lambda: hydro.profile_from_callable(lambda x: float("nan"), 0.0, 2.0), "radius"),
        (lambda: hydro.profile_from_callable(lambda x: 1.0, 2.0, 2.0), "length"),
        (lambda: hydro.profile_from_points([0.0, 1.0, 0.5, 2.0], [0, 1, 1, 0]), "function of x"),
        (lambda: hydro.profile_from_points([0.0, 1.0], [0.0, -1.0]), "r must"),
        (
            lambda: hydro.slender_body_derivatives(hydro.cylinder_profile(0.5, 17.0), 0.0),
            "U",
        ),
        (
            lambda: hydro.slender_body_derivatives(hydro.cylinder_profile(0.5, 17.0), 2.0, -1.0),
            "rho",
        ),
        (lambda: hydro.slender_body_derivatives("cylinder", 2.0), "profile"),
        (lambda: hydro.spheroid_lamb_coefficients(1.0, 2.0), "diameter"),
        (lambda: hydro.spheroid_lamb_coefficients(0.0, 2.0), "length"),
        (lambda: hydro.lift_slope_helmbold(0.0), "aspect_ratio"),
        (lambda: hydro.neutral_fin_area(1.0, hydro.fin_derivatives(1, 3.6, 2, 1)), "unit_fin"),
        (lambda: hydro.fin_derivatives(-1.0, 3.6, -8.0, 2.0), "area"),
        (lambda: hydro.sail_sway_derivatives(4, 3, 5, 1.0, 10.0), "z_root"),
        (lambda: hydro.flat_stern_diameter(2e9, 10.0, -5.0, 1.0), "M_w_target"),
        (lambda: hydro.jorgensen_derivatives(10.0, 5.0, 0.0, 11.0, 1.0), "x_moment"),
    ],
)
def test_bad_input_names_the_parameter(call, param):
    with pytest.raises(ValueError, match=param):
        call()


# ---------------------------------------------------------------- Lamb's coefficients
def _lamb_by_quad(LD):
    a, b = LD, 1.0

    def integral(f):
        return sum(
            quad(f, lo, hi, epsabs=0.0, epsrel=1e-12, limit=200)[0]
            for lo, hi in ((0.0, a * a), (a * a, np.inf))
        )

    al = a * b * b * integral(lambda t: 1 / ((a * a + t) ** 1.5 * (b * b + t)))
    be = a * b * b * integral(lambda t: 1 / ((a * a + t) ** 0.5 * (b * b + t) ** 2))
    return al, be


@pytest.mark.parametrize("LD", [1.0, 1.0001, 1.02, 1.0206, 1.05, 1.5, 3.0, 7.0, 50.0])
def test_lamb_closed_form_and_series_against_integrals(LD):
    c = hydro.spheroid_lamb_coefficients(LD, 1.0)
    al, be = _lamb_by_quad(LD)
    close(c.alpha0, al, rtol=1e-10)
    close(c.beta0, be, rtol=1e-10)


def test_lamb_sphere_and_slender_limits():
    s = hydro.spheroid_lamb_coefficients(2.0, 2.0)
    close([s.k1, s.k2, s.k_rot], [0.5, 0.5, 0.0], atol=1e-15)
    prev = None
    for LD in (10.0, 100.0, 1000.0):
        c = hydro.spheroid_lamb_coefficients(LD, 1.0)
        if prev is not None:  # monotone approach to the slender-body values
            assert c.k1 < prev.k1 and c.k2 > prev.k2 and c.k_rot > prev.k_rot
        prev = c
    assert prev.k1 < 1e-5 and 1 - prev.k2 < 1e-4 and 1 - prev.k_rot < 1e-4
    # leading-order slender asymptotics: k1 ~ (D/L)^2 (ln(2L/D) - 1)
    LD = 1000.0
    close(prev.k1, (math.log(2 * LD) - 1) / LD**2, rtol=2e-3)


def test_lamb_series_matches_closed_forms_near_the_switch():
    """The power series used near the sphere agrees with the closed forms where both work."""
    for e in (0.15, 0.2, 0.25, 0.3):
        at = math.atanh(e)
        alpha0 = 2 * (1 - e * e) / e**3 * (at - e)
        beta0 = 1 / e**2 - (1 - e * e) / e**3 * at
        a_s, b_s, s_s = hydro._lamb_series(e)
        close([a_s, b_s, s_s], [alpha0, beta0, (beta0 - alpha0) / e**2], rtol=1e-11)


@pytest.mark.parametrize(
    "LD,k1,k2,krot",
    # Lamb, Hydrodynamics, section 373, as commonly reproduced (three decimals): a coarse
    # sanity check of the whole chain, within 3e-3
    [(2.00, 0.209, 0.702, 0.240), (4.99, 0.059, 0.895, 0.701), (9.97, 0.021, 0.960, 0.883)],
)
def test_lamb_against_published_table(LD, k1, k2, krot):
    c = hydro.spheroid_lamb_coefficients(LD, 1.0)
    close([c.k1, c.k2, c.k_rot], [k1, k2, krot], atol=3e-3)


def test_spheroid_added_mass_tends_to_slender_body():
    """m22 exact / m22 slender-body -> 1 as L/D grows; pitch inertia too."""
    ratios = []
    for LD in (2.0, 7.0, 30.0, 200.0):
        L, D = LD, 1.0
        am = hydro.spheroid_added_mass(L, D, RHO)
        d = hydro.slender_body_derivatives(hydro.ellipsoid_profile(L, D), 1.0, RHO)
        ratios.append((am.m22 / -d.Z_wdot, am.I55 / -d.M_qdot))
    r = np.array(ratios)
    assert np.all(np.diff(r[:, 0]) > 0) and abs(r[-1, 0] - 1) < 1e-3
    assert abs(r[-1, 1] - 1) < 1e-2


# ---------------------------------------------------------------- Munk, lift slopes, fins
def test_munk_moment_and_its_derivative():
    m11, m22, U = 100.0, 900.0, 3.0
    al = 1e-6
    slope = (hydro.munk_moment(m11, m22, U, al) - hydro.munk_moment(m11, m22, U, -al)) / (2 * al)
    close(slope / U, hydro.munk_moment_derivative(m11, m22, U), rtol=1e-8)  # dM/dw = dM/dal / U


def test_lift_slopes_limits():
    close(hydro.lift_slope_helmbold(1e-4) / hydro.lift_slope_slender_wing(1e-4), 1.0, rtol=1e-4)
    close(hydro.lift_slope_helmbold(1e5), 2 * math.pi, rtol=1e-4)
    for A in (0.5, 1.0, 3.0, 6.0, 10.0):
        h = hydro.lift_slope_helmbold(A)
        assert h < hydro.lift_slope_slender_wing(A) and h < hydro.lift_slope_lifting_line(A)
    close(hydro.lift_slope_helmbold(1.5), 2 * math.pi / 3)  # 2 pi 1.5/(2 + 2.5)


def test_fin_signs_and_neutral_area_by_root():
    U, cla, xf = 2.0, 3.6, -8.5
    f = hydro.fin_derivatives(1.0, cla, xf, U, RHO)
    assert f.Z_w < 0 and f.M_w < 0 and f.M_q < 0
    mw_body = 18000.0
    S = hydro.neutral_fin_area(mw_body, f)
    root = brentq(lambda s: mw_body + hydro.fin_derivatives(s, cla, xf, U, RHO).M_w, 0, 100)
    close(S, root, rtol=1e-9)
    # at that area the aerodynamic centre of body (pure couple) + fin is at the reference
    fin = hydro.fin_derivatives(S, cla, xf, U, RHO)
    close(hydro.aerodynamic_centre(fin.Z_w, mw_body + fin.M_w), 0.0, atol=1e-9)


def test_sail_centre_of_pressure_is_elliptic_centroid():
    c, h, zr = 5.0, 3.0, -2.0
    s = hydro.sail_sway_derivatives(c, h, 4.0, zr, 10.0, RHO)
    num = quad(lambda t: t * math.sqrt(1 - (t / h) ** 2), 0, h)[0]
    den = quad(lambda t: math.sqrt(1 - (t / h) ** 2), 0, h)[0]
    close(s.z_cp, zr - num / den, rtol=1e-9)
    assert s.Y_v < 0 and s.K_v < 0 and s.N_v < 0


# ---------------------------------------------------------------- Jorgensen, Hoerner, stern
def test_jorgensen_linearisation_is_slender_body_with_base():
    L, D, U = 30.0, 4.0, 2.0
    V = math.pi * D * D * L / 6
    rb = 0.8
    Ab = math.pi * rb * rb
    kw = dict(
        length=L,
        volume=V,
        base_area=Ab,
        planform_area=math.pi * L * D / 4,
        x_planform=L / 2,
        x_moment=L / 2,
        reference_area=math.pi * D * D / 4,
    )
    h = 1e-6
    cn_p, cm_p = hydro.jorgensen_coefficients(h, **kw)
    cn_m, cm_m = hydro.jorgensen_coefficients(-h, **kw)
    q = 0.5 * RHO * U * kw["reference_area"]  # (0.5 rho U^2 A) / U
    zw_num = -q * (cn_p - cn_m) / (2 * h)
    mw_num = q * L * (cm_p - cm_m) / (2 * h)
    zw, mw = hydro.jorgensen_derivatives(L, V, Ab, L / 2, U, RHO)
    close([zw, mw], [zw_num, mw_num], rtol=1e-7)
    sbt = hydro.slender_body_derivatives(hydro.ellipsoid_profile(L, D, base_radius=rb), U, RHO)
    close([zw, mw], [sbt.Z_w, sbt.M_w], rtol=1e-9)
    # the cross-flow term adds normal force at large angles only
    cn0, _ = hydro.jorgensen_coefficients(0.3, **(kw | {"eta": 0.0}))
    cn1, _ = hydro.jorgensen_coefficients(0.3, **kw)
    assert cn1 > cn0


def test_hoerner_and_flat_stern_round_trip():
    L, D, U = 35.0, 5.0, 2.0
    zw, mw = hydro.hoerner_derivatives(1.2, 0.53, L, D, U, RHO)
    close(zw, -0.5 * RHO * U * D * D * 1.2)
    V = math.pi * D * D * L / 6
    d = hydro.flat_stern_diameter(mw, V, -L / 2, U, RHO)
    body = hydro.ellipsoid_profile(L, D, base_radius=d / 2)
    close(hydro.slender_body_derivatives(body, U, RHO).M_w, mw, rtol=1e-9)


def test_aerodynamic_centre_needs_lift():
    with pytest.raises(ValueError, match=r"\bZ_w\b.*nonzero"):
        hydro.aerodynamic_centre(0.0, 50.0)
    with pytest.raises(ValueError, match=r"\bZ_w\b"):
        hydro.aerodynamic_centre(-0.0, 0.0)
    close(hydro.aerodynamic_centre(-100.0, 50.0, x_ref=1.0), 1.5)
    # the result container still reports a pointed body's pure couple as a signed inf
    d = hydro.slender_body_derivatives(hydro.cylinder_profile(0.5, 10.0), 2.0, RHO)
    assert d.Z_w == 0.0 and d.aerodynamic_centre == math.inf


def test_spheroid_coefficients_of_extremely_slender_bodies() -> None:
    """L/D up to 1e200: no 'math domain error', and the slender limits k1 -> 0, k2 -> 1."""
    prev = None
    for ratio in (1e-3, 1e-6, 1e-8, 1e-9, 1e-12, 1e-200):
        c = hydro.spheroid_lamb_coefficients(1.0, ratio)
        assert 0.0 <= c.k1 < 1e-5 and 1 - 1e-4 < c.k2 <= 1.0 and 1 - 1e-3 < c.k_rot <= 1.0
        # k1 ~ (D/L)^2 (log(2 L/D) - 1) for a slender spheroid
        if ratio > 1e-150:
            approx = ratio**2 * (np.log(2 / ratio) - 1)
            assert c.k1 == pytest.approx(approx, rel=0.05)
        if prev is not None:
            assert c.k1 <= prev
        prev = c.k1


def test_directly_built_profile_is_validated() -> None:
    with pytest.raises(ValueError, match=r"\blength = x_nose - x_tail must be > 0"):
        hydro.AxisymmetricProfile(lambda x: 1.0, 5.0, -5.0)
    with pytest.raises(ValueError, match=r"\bbase_radius must be >= 0"):
        hydro.AxisymmetricProfile(lambda x: 1.0, -5.0, 5.0, base_radius=-0.1)


def test_negative_radius_between_the_samples_is_caught() -> None:
    dip = lambda x: 1.0 - 2.0 * np.exp(-(((x - 0.0123) / 1e-3) ** 2))
    with pytest.raises(ValueError, match=r"\bradius must be >= 0"):
        hydro.profile_from_callable(dip, -5.0, 5.0)


def test_directly_built_profile_scans_the_radius_and_keeps_breakpoints_inside() -> None:
    dip = lambda x: 1.0 - 2.0 * np.exp(-(((x - 0.0123) / 1e-3) ** 2))
    with pytest.raises(ValueError, match=r"\bradius must be >= 0"):
        hydro.AxisymmetricProfile(dip, -5.0, 5.0)
    with pytest.raises(ValueError, match=r"\bbreakpoints must lie strictly inside"):
        hydro.AxisymmetricProfile(lambda x: 1.0, -5.0, 5.0, breakpoints=(6.0,))
    p = hydro.AxisymmetricProfile(lambda x: 1.0, -5.0, 5.0, breakpoints=[1.0, -1.0])
    assert p.breakpoints == (-1.0, 1.0) and all(type(b) is float for b in p.breakpoints)


def test_profile_from_callable_scans_the_radius_once() -> None:
    """The constructor declares every parameter: the profile it builds is not rescanned."""
    calls = []

    def radius(x: float) -> float:
        calls.append(x)
        return 1.0 + 0.01 * x * x

    hydro.profile_from_callable(radius, -5.0, 5.0)
    assert 2049 <= len(calls) < 2 * 2049


@settings(max_examples=25, deadline=None)
@given(
    L=st.floats(2.0, 40.0),
    ratio=st.floats(3.0, 15.0),
    dx=st.floats(-30.0, 30.0),
    x_ref=st.floats(-5.0, 5.0),
    flat=st.booleans(),
)
def test_a_shifted_body_has_the_same_derivatives_about_the_shifted_station(
    L: float, ratio: float, dx: float, x_ref: float, flat: bool
) -> None:
    """Moving the body and the reference station together changes nothing (the physics
    is translation invariant); the radius moves with the body."""
    D = L / ratio
    body = hydro.ellipsoid_profile(L, D, base_radius=0.3 * D / 2 if flat else 0.0)
    moved = body.shifted(dx)
    assert (moved.x_tail, moved.x_nose) == pytest.approx((body.x_tail + dx, body.x_nose + dx))
    xs = np.linspace(body.x_tail, body.x_nose, 9)[1:-1]  # r'(x) is infinite at the ends
    np.testing.assert_allclose(moved.r(xs + dx), body.r(xs), rtol=1e-9)
    a = hydro.slender_body_derivatives(body, 1.0, RHO, x_ref=x_ref)
    b = hydro.slender_body_derivatives(moved, 1.0, RHO, x_ref=x_ref + dx)
    for name in ("Z_w", "M_w", "Z_q", "M_q"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-7, abs=1e-9 * RHO * L**3)


def test_shifted_keeps_kinks_and_names_dx() -> None:
    cyl = hydro.cylinder_profile(0.5, 10.0, 0.2, taper=2.0).shifted(4.0)
    assert cyl.breakpoints == pytest.approx((1.0, 7.0))
    with pytest.raises(ValueError, match=r"\bdx\b"):
        cyl.shifted(float("nan"))
