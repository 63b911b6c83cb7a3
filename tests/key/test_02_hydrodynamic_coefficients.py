"""Every [P8], [P14], [P15], [P17], [P19] key entry checked a second, independent way.

The notebook uses course_lib.hydro (scipy quadrature, Lamb's closed forms, sympy). These
tests take other routes: finite differences on dense grids, closed forms typed from the
derivation, Gauss-Legendre quadrature, high-precision mpmath integrals of Lamb's
ellipsoidal integrals, an elliptic spanwise load integrated for the sail's moment (on the
7 m / 10 m / 15 m sail of MIT 13.49 (2004), Homework 3, and on the former substitute), an
independent implementation of Jorgensen's formulas differentiated numerically, and
root finding where the notebook uses a closed form.
"""

import math

import method_tests  # tests/ is on sys.path (pytest's rootdir insertion)
import mpmath
import numpy as np
import pytest
from scipy.optimize import brentq

from course_lib.answers import expected
from course_lib.data import load_data, values

GIVEN = {k: values(v) for k, v in load_data("hydro_problems").items()}
HOERNER = values(load_data("hoerner")["body_of_revolution"])
RHO = GIVEN["common"]["rho"]


def close(got, want, rtol=1e-6, atol=0.0):
    np.testing.assert_allclose(got, want, rtol=rtol, atol=atol)


# ---------------------------------------------------------------- P8 force curves
P8 = GIVEN["P8"]


def drag(u):
    return -P8["drag_coefficient"] * u * np.abs(u)


def lift(al):
    s = P8["stall_angle"]
    return -P8["lift_slope"] * al * np.exp(-(al**2) / (2 * s * s))


def restoring(x):
    return -P8["cubic_linear"] * x - P8["cubic_cubic"] * x**3


def munk(al):
    return P8["munk_amplitude"] * np.sin(2 * al) / 2


def grid_slope(f, x0, span, n=400001):
    """Slope at x0 (np.gradient on a local grid centred on x0) and the largest slope."""
    local = x0 + np.linspace(-1e-3, 1e-3, 2001)
    slope = float(np.gradient(f(local), local)[1000])
    x = np.linspace(*span, n)
    return slope, float(np.max(np.abs(np.gradient(f(x), x))))


def verdict(slope, largest):
    if abs(slope) <= 1e-6 * largest:
        return "zero"
    if abs(slope) < P8["small_fraction"] * largest:
        return "small"
    return "finite positive" if slope > 0 else "finite negative"


@pytest.mark.parametrize(
    "name,f,span,points",
    [
        ("drag", drag, (-1.5, 1.5), {"O": 0.0, "A": P8["drag_point_A"]}),
        ("lift", lift, (-0.6, 0.6), {"O": 0.0, "A": P8["stall_angle"]}),
        ("restoring", restoring, (-1.5, 1.5), {"O": 0.0, "A": P8["cubic_point_A"]}),
        ("Munk", munk, (-math.pi / 2, math.pi / 2), {"O": 0.0, "A": P8["munk_point_A"]}),
    ],
)
def test_p8_slopes_and_classes(name, f, span, points):
    for label, x0 in points.items():
        slope, largest = grid_slope(f, x0, span)
        close(slope, expected("P8", f"{name}_slope_{label}"), rtol=1e-6, atol=1e-5)
        assert verdict(slope, largest) == expected("P8", f"{name}_class_{label}")


# ---------------------------------------------------------------- P14 cylinder hull
P14 = GIVEN["P14"]
a14, L14, U14, rt14 = P14["radius"], P14["length"], P14["U"], P14["tail_radius"]


def test_p14_closed_forms():
    # typed from the derivation: m_a = rho pi a^2 on the whole length, base at -L/2
    close(expected("P14", "Z_wdot"), -RHO * math.pi * a14**2 * L14)
    close(expected("P14", "M_qdot"), -RHO * math.pi * a14**2 * L14**3 / 12)
    close(expected("P14", "M_w_pointed"), U14 * RHO * math.pi * a14**2 * L14)
    assert expected("P14", "Z_w_pointed") == 0.0
    close(expected("P14", "Z_w_flat"), -U14 * RHO * math.pi * rt14**2)
    mw = U14 * RHO * math.pi * (a14**2 * L14 - rt14**2 * L14 / 2)
    close(expected("P14", "M_w_flat"), mw)
    close(expected("P14", "x_ac_flat"), (a14**2 * L14 - rt14**2 * L14 / 2) / rt14**2)
    assert expected("P14", "stable_flat") is (mw < 0)


def test_p14_added_mass_coupling_and_pitch_damping_by_gauss_legendre():
    """M_wdot = int x m_a dx and M_q = -U int x m_a dx - U x_t^2 m_b, by Gauss-Legendre."""
    xg, wg = np.polynomial.legendre.leggauss(40)
    x = L14 / 2 * xg
    ma = RHO * math.pi * a14**2 * np.ones_like(x)
    first_moment = L14 / 2 * np.sum(wg * x * ma)
    assert abs(first_moment) < 1e-9
    assert abs(expected("P14", "M_wdot") - first_moment) < 1e-9
    assert abs(expected("P14", "M_q_pointed") - (-U14 * first_moment)) < 1e-9
    x_t, m_b = -L14 / 2, RHO * math.pi * rt14**2
    close(expected("P14", "M_q_flat"), -U14 * first_moment - U14 * x_t**2 * m_b, rtol=1e-9)
    # the same from the base alone: a pitch rate q moves the base down at -x_t q, its lift
    # Z = -U m_b (-x_t q) acts at x_t, and the moment of a force Z at x is M = -x Z
    close(expected("P14", "M_q_flat"), -x_t * (-U14 * m_b) * (-x_t), rtol=1e-10)


def test_p14_taper_limit_by_trapezoid():
    """A finely discretised hull with a short real taper converges to the key."""
    for taper, tol in ((1e-3, 2e-4), (1e-4, 2e-5)):
        x = np.concatenate(
            [
                np.linspace(-L14 / 2, -L14 / 2 + taper, 2001),
                np.linspace(-L14 / 2 + taper, L14 / 2 - taper, 20001)[1:-1],
                np.linspace(L14 / 2 - taper, L14 / 2, 2001),
            ]
        )
        r = np.where(
            x < -L14 / 2 + taper,
            rt14 + (a14 - rt14) * (x + L14 / 2) / taper,
            np.where(x > L14 / 2 - taper, a14 * (L14 / 2 - x) / taper, a14),
        )
        ma = RHO * math.pi * r**2
        mw = U14 * np.trapezoid(ma, x) + U14 * (-L14 / 2) * RHO * math.pi * rt14**2
        close(mw, expected("P14", "M_w_flat"), rtol=tol)


def test_p14_fin_area_by_root_finding():
    mw_hull = expected("P14", "M_w_flat")

    def net(S):
        return mw_hull + 0.5 * RHO * U14 * S * P14["fin_lift_slope"] * P14["x_fin"]

    close(brentq(net, 0.0, 50.0, xtol=1e-14), expected("P14", "fin_area"), rtol=1e-9)


# ---------------------------------------------------------------- P15 sail
P15 = GIVEN["P15"]


def helmbold_rearranged(A):
    """pi A / (1 + sqrt(1 + (A/2)^2)), algebraically Helmbold's 2 pi A/(2 + sqrt(A^2 + 4))."""
    return math.pi * A / (1 + math.sqrt(1 + (A / 2) ** 2))


def sail_by_elliptic_load(c, h, z_root):
    """(C_La, Y_v, z_cp, K_v) with the roll moment of an elliptic spanwise load on the wall."""
    cla = helmbold_rearranged(2 * h / c)
    yv = -0.5 * RHO * P15["U"] * c * h * cla
    s = np.linspace(0.0, h, 400001)
    load = np.sqrt(np.clip(1 - (s / h) ** 2, 0.0, None))
    share = load / np.trapezoid(load, s)  # force per unit span / total force
    z_cp = np.trapezoid((z_root - s) * share, s)
    return cla, yv, z_cp, -z_cp * yv


def test_p15_sail_by_elliptic_load():
    c, h = P15["chord"], P15["height"]
    z_root = P15["z_tip"] + h
    assert (c, h, -P15["z_tip"]) == (7.0, 10.0, 15.0)  # the labels of the homework figure
    cla, yv, z_cp, kv = sail_by_elliptic_load(c, h, z_root)
    close(expected("P15", "lift_slope"), cla, rtol=1e-12)
    assert cla < math.pi * (2 * h / c) / 2  # below the slender-wing value
    close(expected("P15", "Y_v"), yv)
    close(expected("P15", "z_cp"), z_cp, rtol=1e-5)
    close(expected("P15", "K_v"), kv, rtol=1e-5)
    close(expected("P15", "N_v"), P15["x_sail"] * yv)


def test_p15_substitute_and_the_factor():
    c, h = P15["substitute_chord"], P15["substitute_height"]
    cla_s, _, z_s, kv_s = sail_by_elliptic_load(c, h, P15["substitute_z_root"])
    close(expected("P15", "K_v_substitute"), kv_s, rtol=1e-5)
    cla, _, z, kv = sail_by_elliptic_load(P15["chord"], P15["height"], P15["z_tip"] + P15["height"])
    close(expected("P15", "K_v_ratio"), kv / kv_s, rtol=1e-5)
    close(expected("P15", "K_v_ratio_area"), P15["chord"] * P15["height"] / (c * h), rtol=1e-10)
    close(expected("P15", "K_v_ratio_lift_slope"), cla / cla_s, rtol=1e-10)
    close(expected("P15", "K_v_ratio_lever_arm"), z / z_s, rtol=1e-5)
    assert expected("P15", "K_v_ratio") > 10  # "a large factor"


def test_p15_slender_limit_is_the_long_chord_limit():
    """-(pi/2) rho U h^2 |z_cp| is K_v of the elliptic-load sail as the chord grows."""
    h, z_root = P15["height"], P15["z_tip"] + P15["height"]
    limits = [sail_by_elliptic_load(f * h, h, z_root)[3] for f in (1e4, 1e5)]
    close(expected("P15", "K_v_slender_limit"), limits[0], rtol=1e-4)
    close(limits[0], limits[1], rtol=1e-4)  # independent of the chord
    # the homework sail is short of the limit by 2c/(c + sqrt(c^2 + h^2)) < 1
    c = P15["chord"]
    close(expected("P15", "K_v") / expected("P15", "K_v_slender_limit"),
          2 * c / (c + math.hypot(c, h)), rtol=1e-5)  # fmt: skip


# ---------------------------------------------------------------- P17 Lamb, mpmath
mpmath.mp.dps = 30


def lamb_mp(LD):
    """alpha0, beta0, k1, k2, k' from the ellipsoidal integrals at 30 digits."""
    a, b = mpmath.mpf(LD), mpmath.mpf(1)
    al = (
        a
        * b
        * b
        * mpmath.quad(lambda t: 1 / ((a * a + t) ** 1.5 * (b * b + t)), [0, a * a, mpmath.inf])
    )
    be = (
        a
        * b
        * b
        * mpmath.quad(lambda t: 1 / ((a * a + t) ** 0.5 * (b * b + t) ** 2), [0, a * a, mpmath.inf])
    )
    e2 = 1 - (b / a) ** 2
    k1 = al / (2 - al)
    k2 = be / (2 - be)
    if e2 == 0:
        krot = mpmath.mpf(0)
    else:
        krot = e2 * e2 * (be - al) / ((2 - e2) * (2 * e2 - (2 - e2) * (be - al)))
    return float(al), float(be), float(k1), float(k2), float(krot)


def slender_k2_gauss(LD, n=64):
    """int pi r^2 dx / V for an ellipsoid by Gauss-Legendre quadrature."""
    xg, wg = np.polynomial.legendre.leggauss(n)
    a, b = LD / 2, 0.5
    x = a * xg
    integral = a * np.sum(wg * math.pi * b * b * (1 - (x / a) ** 2))
    return integral / (4 / 3 * math.pi * a * b * b)


def test_p17_ellipsoid():
    LD = GIVEN["P17"]["L_over_D"]
    _, _, k1, k2, krot = lamb_mp(LD)
    close(expected("P17", "k1"), k1, rtol=1e-9)
    close(expected("P17", "k2"), k2, rtol=1e-9)
    close(expected("P17", "k_rot"), krot, rtol=1e-9)
    close(expected("P17", "sbt_over_exact"), slender_k2_gauss(LD) / k2, rtol=1e-9)


def test_p17_sphere():
    al, be, k1, k2, _ = lamb_mp(1.0)
    close(al, 2 / 3, rtol=1e-12)
    close(expected("P17", "k2_sphere"), k2, rtol=1e-9)
    close(expected("P17", "k1_sphere"), k1, rtol=1e-9)
    close(expected("P17", "sbt_over_exact_sphere"), slender_k2_gauss(1.0) / k2, rtol=1e-9)


# ---------------------------------------------------------------- P19 submarine
P19 = GIVEN["P19"]
L19 = P19["length"]
D19 = L19 / P19["L_over_D"]
V19 = math.pi * D19**2 * L19 / 6
XF = -L19 / 2 + P19["fin_offset"]
S19 = P19["n_fins"] * P19["fin_area"]


def jorgensen_mine(alpha, base_area):
    """Jorgensen's C_N, C_m (reference area pi D^2/4, length L, moments about L/2)."""
    A = math.pi * D19**2 / 4
    Ap = math.pi * L19 * D19 / 4
    xm = xp = L19 / 2
    pot = math.sin(2 * alpha) * math.cos(alpha / 2)
    visc = P19["eta"] * P19["crossflow_drag"] * Ap / A * math.sin(alpha) ** 2
    cn = base_area / A * pot + visc
    cm = (V19 - base_area * (L19 - xm)) / (A * L19) * pot + visc * (xm - xp) / L19
    return cn, cm, A


def jorgensen_Mw_prime(base_area, h=1e-6):
    """M'_w by a central difference of the nonlinear C_m (alpha = w/U)."""
    cp = jorgensen_mine(h, base_area)
    cm_ = jorgensen_mine(-h, base_area)
    A = cp[2]
    dcm = (cp[1] - cm_[1]) / (2 * h)
    # M = 0.5 rho U^2 A L C_m, dM/dw = 0.5 rho U A L dC_m/dalpha; M' = that/(0.5 rho U L^3)
    return A * L19 * dcm / L19**3


def test_p19_fins():
    A = P19["fin_reflection_factor"] * P19["fin_aspect_ratio"]
    cla = helmbold_rearranged(A)
    close(expected("P19", "fin_lift_slope"), cla, rtol=1e-12)
    close(expected("P19", "Mw_fins"), S19 * cla * XF / L19**3)


def test_p19_body_methods():
    close(expected("P19", "Mw_slender_body"), slender_k2_gauss(P19["L_over_D"]) * 2 * V19 / L19**3)
    _, _, k1, k2, _ = lamb_mp(P19["L_over_D"])
    close(expected("P19", "Mw_munk"), (k2 - k1) * 2 * V19 / L19**3, rtol=1e-9)
    close(expected("P19", "Mw_munk_1mk1"), (1 - k1) * 2 * V19 / L19**3, rtol=1e-9)
    close(expected("P19", "Mw_jorgensen"), jorgensen_Mw_prime(0.0), rtol=1e-7)
    close(expected("P19", "Mw_hoerner"), HOERNER["C_m"] * (D19 / L19) ** 2)


def test_p19_net_and_aerodynamic_centre():
    cla = helmbold_rearranged(P19["fin_reflection_factor"] * P19["fin_aspect_ratio"])
    mw = HOERNER["C_m"] * (D19 / L19) ** 2 + S19 * cla * XF / L19**3
    zw = -HOERNER["C_z"] * (D19 / L19) ** 2 - S19 * cla / L19**2
    close(expected("P19", "Mw_net"), mw)
    close(expected("P19", "Zw_net"), zw)
    # the station about which the net moment vanishes, found by root finding
    x_ac = brentq(lambda xp: mw * L19 + xp * zw, -L19, L19, xtol=1e-13)
    close(expected("P19", "x_ac_net"), x_ac, rtol=1e-9)
    assert x_ac > 0  # forward of the midpoint: unstable
    S = brentq(
        lambda s: HOERNER["C_m"] * (D19 / L19) ** 2 + s * cla * XF / L19**3, 0.0, 100.0, xtol=1e-13
    )
    close(expected("P19", "fin_area_needed"), S, rtol=1e-9)
    close(expected("P19", "fin_area_increase"), S - S19, rtol=1e-9)


def test_p19_flat_sterns():
    target = HOERNER["C_m"] * (D19 / L19) ** 2  # M'_w of Hoerner

    def sbt(d, volume=V19):
        return 2 * (volume - L19 / 2 * math.pi * d * d / 4) / L19**3

    close(
        expected("P19", "d_stern_slender_body"),
        brentq(lambda d: sbt(d) - target, 0.0, D19, xtol=1e-13),
        rtol=1e-9,
    )
    d_j = brentq(lambda d: jorgensen_Mw_prime(math.pi * d * d / 4) - target, 0.0, D19, xtol=1e-12)
    close(expected("P19", "d_stern_jorgensen"), d_j, rtol=1e-6)
    _, _, k1, k2, _ = lamb_mp(P19["L_over_D"])
    d_m = brentq(lambda d: sbt(d, (k2 - k1) * V19) - target, 0.0, D19, xtol=1e-13)
    close(expected("P19", "d_stern_munk"), d_m, rtol=1e-9)


def finned_circle_carryover(a, s):
    """Lift of fins and hull due to the fins over the exposed fins' lift, slender body:
    from the cross-flow added mass rho pi s^2 (1 - a^2/s^2 + a^4/s^4) of a circle of
    radius a with two flat fins to semi-span s, less the hull's rho pi a^2, over that of
    the exposed fins joined, rho pi (s - a)^2."""
    return (s**2 * (1 - a**2 / s**2 + a**4 / s**4) - a**2) / (s - a) ** 2


def test_p19_carryover_from_the_finned_circle():
    a19 = L19 / 2
    radius = D19 / 2 * math.sqrt(a19**2 - XF**2) / a19  # hull radius at the fin station
    span = lambda area: math.sqrt(P19["fin_aspect_ratio"] * area)  # noqa: E731
    close(expected("P19", "fin_a_over_s"), radius / (radius + span(P19["fin_area"])), rtol=1e-12)
    factor = lambda area: finned_circle_carryover(radius, radius + span(area))  # noqa: E731
    close(expected("P19", "fin_carryover_factor"), factor(P19["fin_area"]), rtol=1e-10)
    cla = helmbold_rearranged(P19["fin_reflection_factor"] * P19["fin_aspect_ratio"])
    target = HOERNER["C_m"] * (D19 / L19) ** 2
    mw = target + factor(P19["fin_area"]) * S19 * cla * XF / L19**3
    zw = -HOERNER["C_z"] * (D19 / L19) ** 2 - factor(P19["fin_area"]) * S19 * cla / L19**2
    x_ac = brentq(lambda xp: mw * L19 + xp * zw, -L19, L19, xtol=1e-13)
    close(expected("P19", "x_ac_net_carryover"), x_ac, rtol=1e-9)
    S = S19
    for _ in range(200):  # fixed point S = target / (factor(S) * fin moment per area)
        S = target / (factor(S / P19["n_fins"]) * cla * -XF / L19**3)
    close(expected("P19", "fin_area_needed_carryover"), S, rtol=1e-9)
    # the carry-over lifts the fin force above the doubled case, so the two cases of the
    # table are no bracket: less fin area than either
    assert factor(P19["fin_area"]) > 1 and S < expected("P19", "fin_area_needed")


def test_p19_lift_slope_models_by_root_finding():
    """Lifting line at A = 6 and Helmbold at A = 3, written as 2 pi/(1 + 2/A) and the
    rearranged Helmbold; the fin area by brentq on the net moment."""
    target = HOERNER["C_m"] * (D19 / L19) ** 2
    zh = -HOERNER["C_z"] * (D19 / L19) ** 2
    A6 = P19["fin_reflection_factor"] * P19["fin_aspect_ratio"]
    cla_ll = 2 * math.pi / (1 + 2 / A6)
    cla_nr = helmbold_rearranged(P19["fin_aspect_ratio"])
    close(expected("P19", "fin_lift_slope_lifting_line"), cla_ll, rtol=1e-12)
    close(expected("P19", "fin_lift_slope_no_reflection"), cla_nr, rtol=1e-12)
    for name, cla in (("lifting_line", cla_ll), ("no_reflection", cla_nr)):
        S = brentq(lambda s, cla=cla: target + s * cla * XF / L19**3, 0.0, 100.0, xtol=1e-13)
        close(expected("P19", f"fin_area_needed_{name}"), S, rtol=1e-9)
    mw = target + S19 * cla_nr * XF / L19**3
    zw = zh - S19 * cla_nr / L19**2
    x_ac = brentq(lambda xp: mw * L19 + xp * zw, -L19, L19, xtol=1e-13)
    close(expected("P19", "x_ac_net_no_reflection"), x_ac, rtol=1e-9)


# ------------------------------------------------------------------ method tests
# Each method test of the notebook (a verify_method call in a hidden block) is run here
# on its own unseen cases twice: an independent implementation (finite differences, root
# finding, mpmath integrals) must pass it, and a function with one typical mistake must
# fail it. Cheap: no kernel, no nbgrader.


def _slope(f, h=1e-5):
    return (f(h) - f(-h)) / (2 * h)


def _sail(chord, height, x_sail, z_root, U, rho, cp_fraction, doubled=True):
    """Side force differenced in v; K_v and N_v as its moments about the axes."""
    aspect = (2 if doubled else 1) * height / chord
    cla = helmbold_rearranged(aspect)
    yv = _slope(lambda v: -0.5 * rho * U**2 * chord * height * cla * v / U)
    z_cp = z_root - cp_fraction * height
    return cla, yv, -z_cp * yv, x_sail * yv, z_cp


def _lamb(length, diameter, swapped=False):
    if length == diameter:
        al, be, k1, k2, krot = 2 / 3, 2 / 3, 0.5, 0.5, 0.0
    else:
        al, be, k1, k2, krot = lamb_mp(length / diameter)
    if swapped:
        k1, k2 = k2, k1
    return math.sqrt(1 - (diameter / length) ** 2), al, be, k1, k2, krot


def _fins(area, lift_slope, x_fin, U, rho, q_sign=1.0):
    def lift(w, q):
        return -0.5 * rho * U**2 * area * lift_slope * (w - q_sign * x_fin * q) / U

    def moment(w, q):  # bow-up moment of a downward force at x_fin about the midpoint
        return -x_fin * lift(w, q)

    zw, zq = _slope(lambda w: lift(w, 0.0)), _slope(lambda q: lift(0.0, q))
    return zw, _slope(lambda w: moment(w, 0.0)), zq, _slope(lambda q: moment(0.0, q))


def _jorgensen(length, volume, base_area, x_moment, U, rho, lever=None):
    """Jorgensen's potential terms (cross flow is O(alpha^2)) differenced at 0; A = 1."""
    lever = length - x_moment if lever is None else lever

    def coefficients(al):
        pot = math.sin(2 * al) * math.cos(al / 2)
        return base_area * pot, (volume - base_area * lever) / length * pot

    dcn = _slope(lambda al: coefficients(al)[0])
    dcm = _slope(lambda al: coefficients(al)[1])
    return -0.5 * rho * U * dcn, 0.5 * rho * U * length * dcm


def _hoerner(C_z, C_m, length, diameter, U, rho, area=None):
    area = diameter**2 if area is None else area
    zw = _slope(lambda w: -0.5 * rho * U**2 * area * C_z * math.tan(w / U))
    mw = _slope(lambda w: 0.5 * rho * U**2 * diameter**2 * length * C_m * math.tan(w / U))
    return zw, mw


def _stern_by_root(M_w_target, volume, x_tail, U, rho):
    def mw(d):
        return rho * U * (volume + x_tail * math.pi * d * d / 4) - M_w_target

    return brentq(mw, 0.0, math.sqrt(4 * volume / (math.pi * abs(x_tail))), xtol=1e-14)


RIGHT = {
    "sail_derivatives": _sail,
    "lamb_coefficients": _lamb,
    "fin_derivatives": _fins,
    "jorgensen_derivatives": _jorgensen,
    "hoerner_derivatives": _hoerner,
    "flat_stern_diameter": _stern_by_root,
    "helmbold": helmbold_rearranged,
    "lifting_line": lambda A: 2 * math.pi / (1 + 2 / A),
}

WRONG = {  # one typical mistake each
    "sail_derivatives": lambda *a: _sail(*a, doubled=False),  # no reflection in the hull
    "lamb_coefficients": lambda *a: _lamb(*a, swapped=True),  # alpha0 and beta0 mixed up
    "fin_derivatives": lambda *a: _fins(*a, q_sign=-1.0),  # alpha = (w + x q) / U
    # the lever of the base from the nose, not from the moment station
    "jorgensen_derivatives": lambda L, V, Ab, xm, U, rho: _jorgensen(L, V, Ab, xm, U, rho, xm),
    # the side area D L where Hoerner's coefficient is referred to D^2
    "hoerner_derivatives": lambda cz, cm, L, D, U, rho: _hoerner(cz, cm, L, D, U, rho, D * L),
    "flat_stern_diameter": lambda *a: _stern_by_root(*a) / 2,  # a radius, not a diameter
    "helmbold": lambda A: 2 * math.pi * A / (A + 2),  # lifting-line theory instead
    "lifting_line": lambda A: math.pi * A / 2,  # the slender-wing value instead
}


(
    test_every_method_test_is_covered_here,
    test_an_independent_right_function_passes_the_hidden_cases,
    test_a_typical_mistake_fails_the_hidden_cases,
) = method_tests.key_tests("02_hydrodynamic_coefficients.ipynb", RIGHT, WRONG)
