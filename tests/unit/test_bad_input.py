"""Bad input to every public course_lib function must raise a ValueError naming the parameter.

The table below lists, for every public function (and validating class) in each
module's ``__all__``: the function, one good set of keyword arguments (called once by
``test_good_call``, which proves the good call works), and the parameters to break
with the kind of bad values to try. ``_expand`` turns a kind into explicit bad values:

* ``POS``    a positive physical quantity: negative, zero, NaN, inf, a string, None
* ``NONNEG`` a quantity >= 0: negative, NaN, inf, a string, None
* ``REAL``   any finite real: NaN, inf, a string, None
* ``INT(k)`` an integer >= k: a float, k - 1, a string, None
* ``ARR(bad_shape)`` an array: the given wrong shape, NaN and inf entries, an empty array,
  a string, None
* ``OBJ``    an object of a given class: a string, None

A function that declares its parameters' rules with ``_validate.checked`` gets further
rows generated from the declaration (``_validate.bad_input_rows``) for every declared
parameter the table does not list by hand: a wrong type must raise ``TypeError``, a
wrong value ``ValueError``.

Every (function, parameter, bad value) becomes one test row, which calls the function
with the good arguments except the broken one and expects ``ValueError`` whose message
names the parameter (``match`` on the name as a whole word). Rows where a function does
not yet reject the input properly are marked ``xfail(strict=True)`` in ``KNOWN_GAPS``
with what happens instead, so the owners of the modules can fix them (a fix turns the
row into an XPASS, which fails, so the mark must then be removed).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import control as ct
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.figure import Figure  # noqa: E402

from course_lib import (  # noqa: E402
    _validate,
    answers,
    cables,
    data,
    dynamics,
    formation,
    hydro,
    kelly,
    lqg,
    navigation,
    nyquist,
    pendulum,
    plotting,
    poles,
    steering,
    submarine,
)

NAN, INF = math.nan, math.inf

# NaN accepted silently (the xfail rows) makes numpy warn; the rows say so already.
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


# ---------------------------------------------------------------------------
# kinds of bad value
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Kind:
    name: str
    arg: Any = None


POS = Kind("pos")
# a design sector (wn_min, wn_max, zeta_min): each field wrong in turn, the fields swapped,
# too few of them, not a sector at all
BAD_SECTOR = [("wn_min_negative", (-0.3, 0.5, 0.7)), ("swapped", (0.5, 0.3, 0.7)),
              ("zeta_above_one", (0.3, 0.5, 2.0)), ("nan", (NAN, 0.5, 0.7)),
              ("short", (0.3, 0.5)), ("str", "abc"), ("none", None)]  # fmt: skip
NONNEG = Kind("nonneg")
REAL = Kind("real")
OBJ = Kind("obj")
POS_OR_NONE = Kind("pos", "optional")  # None is the documented default: not a bad value
NONNEG_OR_NONE = Kind("nonneg", "optional")


def INT(minimum: int) -> Kind:  # noqa: N802 - reads as a kind, like POS
    return Kind("int", minimum)


ANY_SHAPE = "any shape"  # an array whose shape is free: no wrong-shape row


def ARR(bad_shape: Any) -> Kind:  # noqa: N802
    return Kind("arr", bad_shape)


def ARR_OR_NONE(bad_shape: Any) -> Kind:  # noqa: N802
    return Kind("arr_opt", bad_shape)


def _with_first(good: Any, value: float) -> Any:
    arr = np.array(good, dtype=complex if np.iscomplexobj(good) else float, copy=True)
    arr.reshape(-1)[0] = value
    return arr


def _expand(kind: Kind, good: Any) -> list[tuple[str, Any]]:
    if isinstance(kind.arg, str) and kind.arg == "optional":
        return [b for b in _expand(Kind(kind.name), good) if b[0] != "none"]
    if kind.name == "arr_opt":
        return [b for b in _expand(Kind("arr", kind.arg), good) if b[0] != "none"]
    if kind.name == "pos":
        return [("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("inf", INF)] + _types()
    if kind.name == "nonneg":
        return [("negative", -1.0), ("nan", NAN), ("inf", INF)] + _types()
    if kind.name == "real":
        return [("nan", NAN), ("inf", INF)] + _types()
    if kind.name == "int":
        return [("float", 2.5), ("below_min", kind.arg - 1)] + _types()
    if kind.name == "arr":
        shape = [] if isinstance(kind.arg, str) and kind.arg == ANY_SHAPE else [("shape", kind.arg)]
        return (
            shape
            + [
                ("nan", _with_first(good, NAN)),
                ("inf", _with_first(good, INF)),
                ("empty", np.zeros((0,) * max(1, np.ndim(good)))),
            ]
            + _types()
        )
    if kind.name == "obj":
        return _types()
    raise AssertionError(kind)


def _types() -> list[tuple[str, Any]]:
    return [("str", "abc"), ("none", None)]


# ---------------------------------------------------------------------------
# shared good inputs
# ---------------------------------------------------------------------------

CABLE = cables.cable_properties(diameter=0.02, modulus=1e11, density=5000.0)
HEAVING = cables.HeavingCable(CABLE, length=1000.0, omega=0.5, amplitude=1.0, end_mass=100.0)
KP, K_RHO, K_XIDOT = kelly.load_params("stabiltest")
A2 = np.array([[-1.0, 0.5], [0.0, -2.0]])
B2 = np.array([[0.0], [1.0]])
C2 = np.array([[1.0, 0.0]])
A_UNST = np.array([[0.0, 1.0], [2.0, -1.0]])
LOOP = ct.ss(ct.tf([2.0], [1.0, 3.0, 2.0]))  # SISO loop used where a loop is wanted
LOOP_TF = ct.tf([1.0], [1.0, 1.0, 0.0])
RING6 = formation.laplacian(formation.ring_adjacency(6), normalise=True)
DSRV = dict(data.values(data.load_data("dsrv")["coefficients"]))
DSRV["M_theta"] = DSRV.pop("M_theta_U2") / 2.0**2  # at U = 2 m/s, as in test_submarine.py
A4 = np.diag([-1.0, -2.0, -3.0, -4.0])
B4 = np.ones((4, 1))
SHIP = dict(
    m=0.00792, Iz=0.000456, xG=-0.05, Yvdot=-0.00705, Yrdot=0.0, Yv=-0.0116, Yr=0.00242,
    Ydelta=-0.00258, Nvdot=0.0, Nrdot=-0.000419, Nv=-0.00385, Nr=-0.00222, Ndelta=0.00126,
)  # fmt: skip
SPIRAL = steering.SpiralCurve(K=1.0, n1=1.0, n3=1.0)
P_SHIP = steering.heading_transfer_function(
    np.array([[-0.90, -0.42], [-4.8, -2.3]]), np.array([-0.13, 1.4])
)
PHD = dict(DSRV)
PROFILE = hydro.ellipsoid_profile(10.0, 1.0)
JORG = dict(
    alpha=0.1, length=10.0, volume=5.0, base_area=0.1, planform_area=7.0, x_planform=5.0,
    x_moment=5.0, reference_area=0.8,
)  # fmt: skip


def _ax():
    return Figure().add_subplot()


def _six():
    lap = RING6
    zr = formation.formation_offsets(lap, formation.hexagon_target(6, 2.0))
    x0 = np.zeros((6, 6))
    x0[:, 0] = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    return lap, zr, x0


LAP6, ZR6, X06 = _six()
KELLY_LOOP = kelly.closed_loop_plant(KP, K_RHO, K_XIDOT).P


def _coeff(key: str, value: Any) -> dict[str, Any]:
    c = dict(DSRV)
    c[key] = value
    return c


# ---------------------------------------------------------------------------
# the table: name -> (function, good kwargs, {parameter: kind or explicit list})
# an explicit list holds (label, bad value) or (label, bad value, name to match)
# ---------------------------------------------------------------------------

Spec = dict[str, Any]
TABLE: dict[str, tuple[Callable[..., Any], dict[str, Any], Spec]] = {
    # ---- cables ----
    "cables.CableProperties": (
        cables.CableProperties,
        dict(diameter=0.02, modulus=1e11, density=5000.0),
        dict(diameter=POS, modulus=POS, density=POS, rho_water=POS, g=POS,
             added_mass_coefficient=NONNEG),
    ),
    "cables.cable_properties": (
        cables.cable_properties,
        dict(diameter=0.02, modulus=1e11, density=5000.0),
        dict(diameter=POS, modulus=POS, density=POS, rho_water=POS, g=POS,
             added_mass_coefficient=NONNEG),
    ),
    "cables.axial_eigenvalues": (
        cables.axial_eigenvalues,
        dict(mass_ratio=0.5, n_modes=3),
        dict(mass_ratio=NONNEG, n_modes=INT(1)),
    ),
    "cables.axial_natural_frequencies": (
        cables.axial_natural_frequencies,
        dict(length=1000.0, cable=CABLE, end_mass=100.0, n_modes=2),
        dict(length=POS, cable=OBJ, end_mass=NONNEG, n_modes=INT(1)),
    ),
    "cables.axial_threshold_length": (
        cables.axial_threshold_length,
        dict(wave_period=8.0, cable=CABLE, end_mass=100.0),
        dict(wave_period=POS, cable=OBJ, end_mass=NONNEG),
    ),
    "cables.HeavingCable": (
        cables.HeavingCable,
        dict(cable=CABLE, length=1000.0, omega=0.5, amplitude=1.0, end_mass=100.0),
        dict(cable=OBJ, length=POS, omega=POS, amplitude=POS, end_mass=NONNEG),
    ),
    "cables.dynamic_tension": (
        cables.dynamic_tension,
        dict(s=np.array([0.0, 500.0]), heaving=HEAVING),
        dict(s=[("negative", -1.0), ("beyond", 2000.0), ("nan", NAN), ("inf", INF),
                ("str", "abc"), ("none", None)],
             heaving=[("cable", CABLE, "heaving", TypeError), ("str", "abc", "heaving", TypeError),
                      ("none", None, "heaving", TypeError)],
             resonance_tol=[("negative", -1.0), ("zero", 0.0), ("one", 1.0), ("nan", NAN),
                            ("str", "abc"), ("none", None)]),
    ),
    "cables.static_tension": (
        cables.static_tension,
        dict(s=np.array([0.0, 100.0]), cable=CABLE, vehicle_wet_weight=1000.0),
        dict(s=[("negative", -1.0), ("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)],
             cable=OBJ, vehicle_wet_weight=NONNEG),
    ),
    "cables.critical_angle": (
        cables.critical_angle,
        dict(speed=2.0, cable=CABLE, normal_drag_coefficient=1.2),
        dict(speed=POS, cable=OBJ, normal_drag_coefficient=POS),
    ),
    "cables.towing_speed_at_critical_angle": (
        cables.towing_speed_at_critical_angle,
        dict(phi_c=0.5, cable=CABLE, normal_drag_coefficient=1.2),
        dict(phi_c=[("negative", -0.5), ("zero", 0.0), ("right_angle", math.pi / 2),
                    ("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)],
             cable=OBJ, normal_drag_coefficient=POS),
    ),
    "cables.lateral_natural_frequencies": (
        cables.lateral_natural_frequencies,
        dict(length=1000.0, cable=CABLE, n_modes=2),
        dict(length=POS, cable=OBJ, n_modes=INT(1)),
    ),
    "cables.lateral_mode_shape": (
        cables.lateral_mode_shape,
        dict(s=np.array([0.0, 500.0]), length=1000.0, mode=2),
        dict(s=[("negative", -1.0), ("beyond", 2000.0), ("nan", NAN), ("inf", INF),
                ("str", "abc"), ("none", None)],
             length=POS, mode=INT(1)),
    ),
    "cables.strumming_speeds": (
        cables.strumming_speeds,
        dict(length=1000.0, cable=CABLE, n_modes=3, strouhal=0.2),
        dict(length=POS, cable=OBJ, n_modes=INT(1), strouhal=POS),
    ),
    "cables.axial_lumped_model": (
        cables.axial_lumped_model,
        dict(length=1000.0, cable=CABLE, n_elements=10, end_mass=100.0),
        dict(length=POS, cable=OBJ, n_elements=INT(1), end_mass=NONNEG),
    ),
    "cables.lateral_lumped_model": (
        cables.lateral_lumped_model,
        dict(length=1000.0, cable=CABLE, n_elements=10, vehicle_wet_weight=100.0),
        dict(length=POS, cable=OBJ, n_elements=INT(1), vehicle_wet_weight=NONNEG),
    ),
    "cables.lumped_frequencies": (
        cables.lumped_frequencies,
        dict(K=np.array([[2.0, -1.0], [-1.0, 1.0]]), M=np.eye(2), n_modes=1),
        dict(K=ARR(np.ones((2, 3))), M=ARR(np.ones(2)), n_modes=INT(1),
             method=[("unknown", "sparse"), ("none", None)]),
    ),
    "cables.lumped_frequencies-structure": (
        cables.lumped_frequencies,
        dict(K=np.array([[2.0, -1.0], [-1.0, 1.0]]), M=np.eye(2), n_modes=1),
        dict(K=[("non_symmetric", np.array([[2.0, -1.0], [-0.5, 1.0]])),
                ("indefinite", np.array([[-2.0, 0.0], [0.0, 1.0]]))],
             M=[("singular", np.diag([1.0, 0.0])), ("non_symmetric", [[1.0, 0.5], [0.0, 1.0]]),
                ("indefinite", np.diag([1.0, -1.0]))]),
    ),
    "cables.axial_lumped_forced_tension": (
        cables.axial_lumped_forced_tension,
        dict(heaving=HEAVING, n_elements=10),
        dict(heaving=[("cable", CABLE, "heaving", TypeError), ("str", "abc", "heaving", TypeError),
                      ("none", None, "heaving", TypeError)],
             n_elements=INT(1)),
    ),
    # ---- dynamics ----
    "dynamics.imbalance_force": (
        dynamics.imbalance_force,
        dict(mass=100.0, offset=0.001, rpm=3000.0),
        dict(mass=POS, offset=NONNEG, rpm=NONNEG),
    ),
    "dynamics.heading_profile": (
        dynamics.heading_profile,
        dict(t=np.linspace(0.0, 300.0, 5)),
        dict(t=ARR(ANY_SHAPE), psi_max=REAL, t_up=POS, t_hold_end=REAL, t_end=REAL),
    ),
    "dynamics.dead_reckoning_track": (
        dynamics.dead_reckoning_track,
        dict(t=np.linspace(0.0, 300.0, 5), speed=1.0),
        dict(t=ARR(ANY_SHAPE), speed=NONNEG, psi_max=REAL, t_up=POS, t_hold_end=REAL, t_end=REAL),
    ),
    "dynamics.vane_derivatives": (
        dynamics.vane_derivatives,
        dict(rho=1.2, speed=10.0, area=0.1, lift_slope=5.0, arm=0.5),
        dict(rho=POS, speed=POS, area=POS, lift_slope=POS, arm=REAL),
    ),
    "dynamics.weather_vane_coefficients": (
        dynamics.weather_vane_coefficients,
        dict(inertia=1.0, n_theta=-2.0, n_thetadot=-0.5),
        dict(inertia=POS, n_theta=REAL, n_thetadot=REAL, n_thetaddot=REAL),
    ),
    "dynamics.state_matrix": (
        dynamics.state_matrix,
        dict(A=1.0, B=0.5, C=2.0),
        dict(A=REAL, B=REAL, C=REAL),
    ),
    "dynamics.second_order_roots": (
        dynamics.second_order_roots,
        dict(A=1.0, B=0.5, C=2.0),
        dict(A=[("zero", 0.0), ("nan", NAN), ("inf", INF),
                                        ("str", "abc"), ("none", None)],
             B=REAL, C=REAL),
    ),
    "dynamics.second_order_parameters": (
        dynamics.second_order_parameters,
        dict(m=1.0, b=0.5, k=2.0),
        dict(m=POS, b=NONNEG, k=POS),
    ),
    "dynamics.classify_second_order": (
        dynamics.classify_second_order,
        dict(A=1.0, B=0.5, C=2.0),
        dict(A=[("zero", 0.0), ("nan", NAN), ("str", "abc"), ("none", None)], B=REAL, C=REAL),
    ),
    "dynamics.second_order_free": (
        dynamics.second_order_free,
        dict(t=np.linspace(0.0, 5.0, 5), A=1.0, B=0.5, C=2.0, x0=1.0, v0=0.0),
        dict(t=ARR(ANY_SHAPE), A=[("zero", 0.0), ("nan", NAN), ("none", None)], B=REAL, C=REAL,
             x0=REAL, v0=REAL),
    ),
    "dynamics.second_order_impulse": (
        dynamics.second_order_impulse,
        dict(t=np.linspace(0.0, 5.0, 5), A=1.0, B=0.5, C=2.0),
        dict(t=ARR(ANY_SHAPE), A=[("zero", 0.0), ("nan", NAN), ("none", None)], B=REAL, C=REAL),
    ),
    "dynamics.second_order_step": (
        dynamics.second_order_step,
        dict(t=np.linspace(0.0, 5.0, 5), A=1.0, B=0.5, C=2.0),
        dict(t=ARR(ANY_SHAPE), A=[("zero", 0.0), ("nan", NAN), ("none", None)], B=REAL,
             C=[("zero", 0.0), ("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)]),
    ),
    # ---- formation ----
    "formation.laplacian": (
        formation.laplacian,
        dict(graph=formation.ring_adjacency(4), normalise=True),
        dict(graph=[("shape", np.ones((2, 3)), "adjacency"),
                    ("nan", _with_first(formation.ring_adjacency(4), NAN), "adjacency"),
                    ("inf", _with_first(formation.ring_adjacency(4), INF), "adjacency"),
                    ("negative", -formation.ring_adjacency(4), "adjacency"),
                    ("str", "abc", "adjacency"), ("none", None, "adjacency")]),
    ),
    "formation.check_laplacian": (
        formation.check_laplacian,
        dict(lap=RING6),
        dict(lap=[("shape", np.ones((2, 3)), "L"), ("nan", _with_first(RING6, NAN), "L"),
                  ("inf", _with_first(RING6, INF), "L"), ("str", "abc", "L"),
                  ("none", None, "L")],
             tol=POS),
    ),
    "formation.ring_adjacency": (formation.ring_adjacency, dict(n=6), dict(n=INT(3))),
    "formation.ring_eigenvalues": (formation.ring_eigenvalues, dict(n=6), dict(n=INT(3))),
    "formation.interconnection": (
        formation.interconnection,
        dict(lap=RING6, k=2),
        dict(lap=[("shape", np.ones((2, 3)), "L"), ("nan", _with_first(RING6, NAN), "L"),
                  ("str", "abc", "L"), ("none", None, "L")],
             k=INT(1)),
    ),
    "formation.distinct_eigenvalues": (
        formation.distinct_eigenvalues,
        dict(eig=np.array([0.0, 1.0, 1.0, 2.0])),
        dict(eig=ARR(np.ones((2, 2))), tol=POS),
    ),
    "formation.PID": (
        formation.PID,
        dict(Kp=1.0, Ti=2.0, Td=1.0, tau=0.1),
        dict(Kp=POS, Ti=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("str", "abc")],
             Td=NONNEG, tau=NONNEG),
    ),
    "formation.loop_transfer": (
        formation.loop_transfer,
        dict(plant=LOOP, k=formation.PID(1.0, 2.0)),
        dict(plant=[("str", "abc", "plant"), ("none", None, "plant"),
                    ("nan", (np.array([[NAN]]), np.ones((1, 1)), np.ones((1, 1)),
                             np.zeros((1, 1))), "plant")],
             k=OBJ),
    ),
    "formation.lambda_loop_poles": (
        formation.lambda_loop_poles,
        dict(loop=LOOP, lam=1.0),
        dict(loop=[("str", "abc", "loop"), ("none", None, "loop")],
             lam=[("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None),
                  ("shape", np.ones(2))]),
    ),
    "formation.verdicts": (
        formation.verdicts,
        dict(loop=LOOP, lams=[0.5, 1.5]),
        dict(loop=[("str", "abc", "loop"), ("none", None, "loop")],
             lams=[("nan", [0.5, NAN]), ("inf", [0.5, INF]), ("zero", [0.0, 1.5]),
                   ("str", "abc"), ("none", None), ("shape", np.ones((2, 2)))]),
    ),
    "formation.brute_force_poles": (
        formation.brute_force_poles,
        dict(loop=LOOP, lap=RING6),
        dict(loop=[("str", "abc", "loop"), ("none", None, "loop")],
             lap=[("shape", np.ones((2, 3)), "L"), ("nan", _with_first(RING6, NAN), "L"),
                  ("str", "abc", "L"), ("none", None, "L")]),
    ),
    "formation.brute_force_stable": (
        formation.brute_force_stable,
        dict(loop=LOOP, lap=RING6),
        dict(loop=[("str", "abc", "loop"), ("none", None, "loop")],
             lap=[("shape", np.ones((2, 3)), "L"), ("nan", _with_first(RING6, NAN), "L"),
                  ("str", "abc", "L"), ("none", None, "L")]),
    ),
    "formation.formation_offsets": (
        formation.formation_offsets,
        dict(lap=RING6, y_target=formation.hexagon_target(6, 2.0)),
        dict(lap=[("shape", np.ones((2, 3)), "L"), ("str", "abc", "L"), ("none", None, "L")],
             y_target=ARR(np.ones((6, 3)))),
    ),
    "formation.hexagon_target": (
        formation.hexagon_target,
        dict(n=6, radius=2.0),
        dict(n=INT(2), radius=POS, beta0=REAL,
             direction=[("zero", 0), ("two", 2), ("str", "abc"), ("none", None)]),
    ),
    "formation.clock_hand_target": (
        formation.clock_hand_target,
        dict(n=6, r_first=1.0, spacing=0.5),
        dict(n=INT(2), r_first=POS, spacing=REAL, beta=REAL),
    ),
    "formation.gust_disturbance": (
        formation.gust_disturbance,
        dict(rng=np.random.default_rng(1), n=3, t_final=10.0, sigma=0.2),
        dict(rng=OBJ, n=INT(1), t_final=POS, sigma=NONNEG, corr_time=POS, dt=POS),
    ),
    "formation.simulate_formation": (
        formation.simulate_formation,
        dict(params=KP, lap=LAP6, z_ref=ZR6, x0=X06, controller=formation.PID(1.0, 2.0, 1.0),
             schedule="fixed", t_final=0.2, dt=0.02),
        dict(params=OBJ,
             lap=[("shape", np.ones((2, 3)), "L"), ("str", "abc", "L"), ("none", None, "L")],
             z_ref=ARR(np.ones((6, 3))), x0=ARR(np.ones((6, 5))), controller=OBJ,
             plant=[("unknown", "linear"), ("none", None)],
             schedule=[("unknown", "gain"), ("none", None)],
             rho_ref=POS, omega_ref=[("zero", 0.0), ("nan", NAN), ("str", "abc")],
             t_final=POS, dt=POS, delay=NONNEG, output_every=POS, beta_ref0=REAL,
             command_limit=[("negative", [-1.0, 1.0]), ("nan", [NAN, 1.0]),
                            ("shape", [1.0, 1.0, 1.0]), ("str", "abc")]),
    ),
    "formation.delay_margin": (
        formation.delay_margin,
        dict(loop=ct.ss(ct.tf([2.0], [1.0, 1.0, 0.0])), lam=1.0),
        dict(loop=[("str", "abc", "loop"), ("none", None, "loop")],
             lam=[("zero", 0.0), ("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)],
             w=[("negative", [-1.0, 1.0]), ("decreasing", [2.0, 1.0]), ("nan", [NAN, 1.0]),
                ("str", "abc"), ("shape", np.ones((2, 2)))]),
    ),
    "formation.max_stable_gain": (
        formation.max_stable_gain,
        dict(loop=ct.ss(ct.tf([1.0], [1.0, 3.0, 3.0, 1.0]))),
        dict(loop=[("str", "abc", "loop"), ("none", None, "loop")],
             g_max=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("inf", INF),
                    ("str", "abc")],  # None: the derived search range
             tol=POS),
    ),
    "formation.max_real_per_eigenvalue": (
        formation.max_real_per_eigenvalue,
        dict(loop=LOOP, lams=[0.5, 1.5]),
        dict(loop=[("str", "abc", "loop"), ("none", None, "loop")],
             lams=[("nan", [NAN]), ("inf", [INF]), ("str", "abc"), ("none", None),
                   ("shape", np.ones((2, 2)))],
             chunk=INT(1)),
    ),
    "formation.ring_verdict": (
        formation.ring_verdict,
        dict(loop=LOOP, n=6),
        dict(loop=[("str", "abc", "loop"), ("none", None, "loop")], n=INT(3)),
    ),
    "formation.offline_jshtml": (
        formation.offline_jshtml,
        None,  # needs a real animation; the good call is in test_formation.py
        dict(html=[("no_player", "<p>no player</p>"), ("none", None), ("number", 3.0)]),
    ),
    # ---- hydro ----
    "hydro.cylinder_profile": (
        hydro.cylinder_profile,
        dict(radius=0.5, length=10.0, tail_radius=0.1, taper=2.0),
        dict(radius=POS, length=POS, tail_radius=NONNEG, taper=NONNEG),
    ),
    "hydro.ellipsoid_profile": (
        hydro.ellipsoid_profile,
        dict(length=10.0, diameter=1.0, base_radius=0.1),
        dict(length=POS, diameter=POS, base_radius=NONNEG),
    ),
    "hydro.profile_from_callable": (
        hydro.profile_from_callable,
        dict(radius=lambda x: 0.5, x_tail=-5.0, x_nose=5.0),
        dict(radius=[("negative", lambda x: -1.0), ("nan", lambda x: NAN),
                     ("str", "abc"), ("none", None)],
             x_tail=REAL, x_nose=REAL, base_radius=NONNEG_OR_NONE,
             breakpoints=[("outside", [10.0]), ("nan", [NAN]), ("str", "abc")]),
    ),
    "hydro.profile_from_callable-dip": (
        hydro.profile_from_callable,
        dict(radius=lambda x: 0.5, x_tail=-5.0, x_nose=5.0),
        dict(radius=[("dip_between_samples",
                      lambda x: 1.0 - 2.0 * math.exp(-(((x - 0.0123) / 1e-3) ** 2)))]),
    ),
    "hydro.AxisymmetricProfile": (
        hydro.AxisymmetricProfile,
        dict(radius=lambda x: 0.5, x_tail=-5.0, x_nose=5.0, base_radius=0.1),
        dict(x_nose=[("behind_tail", -6.0, "length"), ("nan", NAN), ("str", "abc")],
             x_tail=[("ahead_of_nose", 6.0, "length")],
             base_radius=[("negative", -1.0), ("nan", NAN), ("str", "abc")],
             radius=[("negative", lambda x: -1.0), ("str", "abc")],
             breakpoints=[("outside", (10.0,))]),
    ),
    "hydro.profile_from_points": (
        hydro.profile_from_points,
        dict(x=[0.0, 1.0, 2.0], r=[0.0, 0.5, 0.0]),
        dict(x=[("shape", [[0.0, 1.0, 2.0]]), ("nan", [0.0, NAN, 2.0]),
                ("inf", [0.0, 1.0, INF]), ("decreasing", [2.0, 1.0, 0.0]), ("str", "abc"),
                ("none", None)],
             r=[("shape", [0.0, 0.5]), ("nan", [0.0, NAN, 0.0]), ("negative", [0.0, -0.5, 0.0]),
                ("str", "abc"), ("none", None)],
             base_radius=NONNEG_OR_NONE),
    ),
    "hydro.added_mass_per_length": (
        hydro.added_mass_per_length,
        dict(profile=PROFILE, x=np.array([0.0, 1.0])),
        dict(profile=OBJ,
             x=[("outside", 100.0), ("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)],
             rho=POS),
    ),
    "hydro.slender_body_derivatives": (
        hydro.slender_body_derivatives,
        dict(profile=PROFILE, U=2.0),
        dict(profile=OBJ, U=POS, rho=POS, x_ref=REAL),
    ),
    "hydro.spheroid_lamb_coefficients": (
        hydro.spheroid_lamb_coefficients,
        dict(length=10.0, diameter=1.0),
        dict(length=POS,
             diameter=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("inf", INF),
              ("oblate", 20.0), ("str", "abc"), ("none", None)]),
    ),
    "hydro.spheroid_added_mass": (
        hydro.spheroid_added_mass,
        dict(length=10.0, diameter=1.0),
        dict(length=POS, diameter=POS, rho=POS),
    ),
    "hydro.munk_moment": (
        hydro.munk_moment,
        dict(m11=10.0, m22=100.0, U=2.0, alpha=np.array([0.0, 0.1])),
        dict(m11=NONNEG, m22=NONNEG, U=POS, alpha=ARR(ANY_SHAPE)),
    ),
    "hydro.munk_moment_derivative": (
        hydro.munk_moment_derivative,
        dict(m11=10.0, m22=100.0, U=2.0),
        dict(m11=NONNEG, m22=NONNEG, U=POS),
    ),
    "hydro.lift_slope_helmbold": (
        hydro.lift_slope_helmbold,
        dict(aspect_ratio=2.0),
        dict(aspect_ratio=POS, section_slope=POS),
    ),
    "hydro.lift_slope_lifting_line": (
        hydro.lift_slope_lifting_line, dict(aspect_ratio=6.0), dict(aspect_ratio=POS)
    ),
    "hydro.lift_slope_slender_wing": (
        hydro.lift_slope_slender_wing, dict(aspect_ratio=1.0), dict(aspect_ratio=POS)
    ),
    "hydro.fin_derivatives": (
        hydro.fin_derivatives,
        dict(area=0.5, lift_slope=3.0, x_fin=-4.0, U=2.0),
        dict(area=NONNEG, lift_slope=POS, x_fin=REAL, U=POS, rho=POS, x_ref=REAL),
    ),
    "hydro.neutral_fin_area": (
        hydro.neutral_fin_area,
        dict(M_w_body=100.0, unit_fin=hydro.fin_derivatives(1.0, 3.0, -4.0, 2.0)),
        dict(M_w_body=NONNEG,
             unit_fin=[("forward", hydro.fin_derivatives(1.0, 3.0, 1.0, 2.0)),
                       ("at_reference", hydro.fin_derivatives(1.0, 3.0, 0.0, 2.0)),
                       ("plain_tuple", (-3e3, -12e3, -12e3, -48e3), "unit_fin", TypeError),
                       ("str", "abc", "unit_fin", TypeError),
                       ("none", None, "unit_fin", TypeError)]),
    ),
    "hydro.sail_sway_derivatives": (
        hydro.sail_sway_derivatives,
        dict(chord=2.0, height=1.5, x_sail=2.0, z_root=-0.5, U=2.0),
        dict(chord=POS, height=POS, x_sail=REAL,
             z_root=[("positive", 0.5), ("nan", NAN), ("str", "abc"), ("none", None)],
             U=POS, rho=POS,
             cp_fraction=[("zero", 0.0), ("one", 1.0), ("nan", NAN), ("str", "abc")],
             x_ref=REAL),
    ),
    "hydro.jorgensen_coefficients": (
        hydro.jorgensen_coefficients,
        JORG,
        dict(alpha=ARR(ANY_SHAPE), length=POS, volume=POS, base_area=NONNEG, planform_area=NONNEG,
             x_planform=NONNEG, x_moment=NONNEG, reference_area=POS, crossflow_drag=NONNEG,
             eta=[("negative", -0.1), ("above_one", 1.5), ("nan", NAN), ("str", "abc")]),
    ),
    "hydro.jorgensen_derivatives": (
        hydro.jorgensen_derivatives,
        dict(length=10.0, volume=5.0, base_area=0.1, x_moment=5.0, U=2.0),
        dict(length=POS, volume=POS, base_area=NONNEG, x_moment=NONNEG, U=POS, rho=POS),
    ),
    "hydro.hoerner_derivatives": (
        hydro.hoerner_derivatives,
        dict(C_z=-0.5, C_m=0.1, length=10.0, diameter=1.0, U=2.0),
        dict(C_z=REAL, C_m=REAL, length=POS, diameter=POS, U=POS, rho=POS),
    ),
    "hydro.aerodynamic_centre": (
        hydro.aerodynamic_centre,
        dict(Z_w=-100.0, M_w=50.0),
        dict(Z_w=[("zero", 0.0), ("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)],
             M_w=REAL, x_ref=REAL),
    ),
    "hydro.flat_stern_diameter": (
        hydro.flat_stern_diameter,
        dict(M_w_target=-1000.0, volume=5.0, x_tail=-5.0, U=2.0),
        dict(M_w_target=REAL, volume=POS,
             x_tail=[("positive", 5.0), ("nan", NAN), ("str", "abc"), ("none", None)],
             U=POS, rho=POS),
    ),
    # ---- kelly ----
    "kelly.KellyParams": (
        kelly.KellyParams,
        dict(m=1.0, mu=0.5, J=0.1, psi=0.05, r_f=0.2),
        dict(m=POS, mu=POS, J=POS, psi=POS, r_f=POS),
    ),
    "kelly.load_params": (
        kelly.load_params,
        dict(which="stabiltest"),
        dict(which=[("unknown", "other"), ("none", None), ("number", 1.0)]),
    ),
    "kelly.polar_dynamics": (
        kelly.polar_dynamics,
        dict(x=np.array([2.0, 0.0, 0.0, 0.0, 0.1, 0.2]), u=np.array([0.1, 0.1]), p=KP),
        dict(x=[("shape", np.ones(5)), ("nan", [NAN, 0, 0, 0, 0, 0]),
                ("inf", [INF, 0, 0, 0, 0, 0]), ("zero_radius", [0.0, 0, 0, 0, 0, 0]),
                ("str", "abc"), ("none", None)],
             u=ARR(np.ones(3)), p=OBJ),
    ),
    "kelly.equilibrium": (
        kelly.equilibrium,
        dict(p=KP, rho=K_RHO, xidot=K_XIDOT),
        dict(p=OBJ, rho=POS,
             xidot=[("zero", 0.0), ("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)]),
    ),
    "kelly.linearise": (
        kelly.linearise,
        dict(p=KP, rho=K_RHO, xidot=K_XIDOT),
        dict(p=OBJ, rho=POS, xidot=[("zero", 0.0), ("nan", NAN), ("str", "abc")],
             model=[("unknown", "other"), ("none", None)]),
    ),
    "kelly.numerical_jacobian": (
        kelly.numerical_jacobian,
        dict(p=KP, rho=K_RHO, xidot=K_XIDOT),
        dict(p=OBJ, rho=POS, xidot=[("zero", 0.0), ("nan", NAN), ("str", "abc")], step=POS),
    ),
    "kelly.output_matrix": (kelly.output_matrix, dict(), dict()),
    "kelly.lqr_weights": (kelly.lqr_weights, dict(), dict()),
    "kelly.lqr_gain": (
        kelly.lqr_gain,
        dict(A=A_UNST, B=B2, Q=np.eye(2), R=np.eye(1)),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))),
             Q=[("shape", np.eye(3)), ("nan", _with_first(np.eye(2), NAN)),
                ("negative", -np.eye(2)), ("str", "abc")],
             R=[("shape", np.eye(2)), ("nan", [[NAN]]), ("zero", [[0.0]]), ("str", "abc")]),
    ),
    "kelly.precompensator": (
        kelly.precompensator,
        dict(A=A_UNST, B=B2, C=C2, K=np.array([[3.0, 2.0]])),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))), C=ARR(np.ones((1, 3))),
             K=[("shape", np.ones((1, 3))), ("nan", [[NAN, 2.0]]), ("unstable", [[0.0, 0.0]]),
                ("str", "abc"), ("none", None)]),
    ),
    "kelly.closed_loop_plant": (
        kelly.closed_loop_plant,
        dict(p=KP, rho=K_RHO, xidot=K_XIDOT),
        dict(p=OBJ, rho=POS, xidot=[("zero", 0.0), ("nan", NAN), ("str", "abc")],
             model=[("unknown", "other"), ("none", None)]),
    ),
    # ---- lqg ----
    "lqg.check_plant": (
        lqg.check_plant,
        dict(A=A2, B=B2, C=C2),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))), C=ARR(np.ones((1, 3)))),
    ),
    "lqg.uncontrollable_modes": (
        lqg.uncontrollable_modes,
        dict(A=A2, B=B2),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))), tol=POS),
    ),
    "lqg.lqr_gain": (
        lqg.lqr_gain,
        dict(A=A_UNST, B=B2, Q=np.eye(2), R=1.0),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))),
             Q=[("shape", np.eye(3)), ("nan", _with_first(np.eye(2), NAN)),
                ("inf", _with_first(np.eye(2), INF)), ("negative", -np.eye(2)),
                ("str", "abc"), ("none", None)],
             R=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("inf", INF),
                ("shape", np.eye(2)), ("str", "abc"), ("none", None)]),
    ),
    "lqg.kalman_gain": (
        lqg.kalman_gain,
        dict(A=A_UNST, C=C2, V1=np.eye(2), V2=1.0),
        dict(A=ARR(np.ones((2, 3))), C=ARR(np.ones((1, 3))),
             V1=[("shape", np.eye(3)), ("nan", _with_first(np.eye(2), NAN)),
                 ("negative", -np.eye(2)), ("str", "abc"), ("none", None)],
             V2=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("inf", INF),
                 ("shape", np.eye(2)), ("str", "abc"), ("none", None)],
             G=ARR_OR_NONE(np.ones((3, 2)))),
    ),
    "lqg.lqg_compensator": (
        lqg.lqg_compensator,
        dict(A=A2, B=B2, C=C2, K=np.array([[1.0, 1.0]]), H=np.array([[1.0], [1.0]])),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))), C=ARR(np.ones((1, 3))),
             K=ARR(np.ones((2, 2))), H=ARR(np.ones((2, 2)))),
    ),
    "lqg.kf_loop": (
        lqg.kf_loop,
        dict(A=A2, C=C2, H=np.array([[1.0], [1.0]])),
        dict(A=ARR(np.ones((2, 3))), C=ARR(np.ones((1, 3))), H=ARR(np.ones((2, 2)))),
    ),
    "lqg.lqr_tracking_system": (
        lqg.lqr_tracking_system,
        dict(A=A2, B=B2, C=C2, K=np.array([[1.0, 1.0]])),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))), C=ARR(np.ones((1, 3))),
             K=ARR(np.ones((2, 2)))),
    ),
    "lqg.kf_closed_loop": (
        lqg.kf_closed_loop,
        dict(A=A2, C=C2, H=np.array([[1.0], [1.0]])),
        dict(A=ARR(np.ones((2, 3))), C=ARR(np.ones((1, 3))), H=ARR(np.ones((2, 2)))),
    ),
    "lqg.ltr_sweep": (
        lqg.ltr_sweep,
        dict(A=A2, B=B2, C=np.array([[1.0, 1.0]]), H=np.array([[1.0], [1.0]]),
             rho=[1.0, 1e-3], omega=[0.1, 1.0]),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))), C=ARR(np.ones((1, 3))),
             H=ARR(np.ones((2, 2))),
             rho=[("negative", [1.0, -1.0]), ("zero", [0.0]), ("nan", [NAN]), ("inf", [INF]),
                  ("str", "abc"), ("none", None)],
             omega=[("negative", [-1.0]), ("nan", [NAN]), ("inf", [INF]), ("str", "abc"),
                    ("none", None)],
             Q=[("shape", np.eye(3)), ("negative", -np.eye(2)), ("nan", [[NAN, 0], [0, 1]]),
                ("str", "abc")]),
    ),
    "lqg.ltr_frequencies": (
        lqg.ltr_frequencies,
        dict(A=A2, H=np.array([[1.0], [1.0]]), C=C2),
        dict(),
    ),
    "lqg.lqg_ltr_design": (
        lqg.lqg_ltr_design,
        dict(A=A2, B=B2, C=np.array([[1.0, 1.0]]), rho=[1.0, 1e-3], V1=np.eye(2), V2=0.01,
             omega=[0.1, 1.0]),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))), C=ARR(np.ones((1, 3))),
             rho=[("negative", [-1.0]), ("nan", [NAN]), ("str", "abc"), ("none", None)],
             V1=[("shape", np.eye(3)), ("negative", -np.eye(2)), ("str", "abc"),
                 ("none", None)],
             V2=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("str", "abc"),
                 ("none", None)],
             G=ARR_OR_NONE(np.ones((3, 2))),
             omega=[("negative", [-1.0]), ("nan", [NAN]), ("str", "abc")]),
    ),
    # ---- navigation ----
    "navigation.roll_pitch_from_gravity": (
        navigation.roll_pitch_from_gravity,
        dict(f=[0.5, -0.3, -9.7]),
        dict(f=[("shape", [1.0, 2.0]), ("nan", [NAN, 0.0, -9.8]), ("inf", [INF, 0.0, -9.8]),
                ("zero", [0.0, 0.0, 0.0]), ("str", "abc"), ("none", None)],
             g=POS, tolerance=NONNEG),
    ),
    "navigation.small_angle_roll_pitch": (
        navigation.small_angle_roll_pitch,
        dict(f=[0.5, -0.3, -9.7]),
        dict(f=[("shape", [1.0, 2.0]), ("nan", [NAN, 0.0, -9.8]), ("zero", [0.0, 0.0, 0.0]),
                ("str", "abc"), ("none", None)],
             g=POS),
    ),
    "navigation.specific_force_at_rest": (
        navigation.specific_force_at_rest,
        dict(roll=0.1, pitch=0.2),
        dict(roll=REAL, pitch=REAL, g=POS),
    ),
    "navigation.gravity_magnitude_check": (
        navigation.gravity_magnitude_check,
        dict(f=[0.5, -0.3, -9.7]),
        dict(f=[("shape", [1.0, 2.0]), ("nan", [NAN, 0.0, -9.8]), ("str", "abc"),
                ("none", None)],
             g=POS, tolerance=NONNEG),
    ),
    # ---- nyquist ----
    "nyquist.state_space_matrices": (
        nyquist.state_space_matrices,
        dict(sys=LOOP),
        dict(sys=[("str", "abc"), ("none", None),
                  ("nan", (np.array([[NAN]]), np.ones((1, 1)), np.ones((1, 1)),
                           np.zeros((1, 1)))),
                  ("shape", (np.ones((2, 2)), np.ones((3, 1)), np.ones((1, 2)),
                             np.zeros((1, 1)))),
                  ("non_square", (np.eye(2), np.ones((2, 1)), np.ones((2, 2)),
                                  np.zeros((2, 1))))]),
    ),
    "nyquist.scaled_closed_loop": (
        nyquist.scaled_closed_loop,
        dict(sys=LOOP, lam=1.0),
        dict(sys=[("str", "abc", "sys", TypeError), ("none", None, "sys", TypeError)],
             lam=[("nan", NAN), ("str", "abc", "lam", TypeError)]),
    ),
    "nyquist.axis_poles": (
        nyquist.axis_poles,
        dict(A=np.array([[0.0, 1.0], [-1.0, 0.0]])),
        dict(A=ARR(np.ones((2, 3))), tol=POS),
    ),
    "nyquist.d_contour": (
        nyquist.d_contour,
        dict(poles_on_axis=np.array([0.0j]), radius=10.0, indent=0.01, n=20),
        dict(poles_on_axis=[("nan", np.array([NAN])), ("inf", np.array([INF * 1j])),
                            ("beyond_radius", np.array([20j])), ("str", "abc"),
                            ("none", None)],
             radius=POS, indent=POS, n=INT(8)),
    ),
    "nyquist.evaluate": (
        nyquist.evaluate,
        dict(A=A2, B=B2, C=C2, D=np.zeros((1, 1)), s=np.array([1j, 2j])),
        dict(A=ARR(np.ones((2, 3))), B=ARR(np.ones((3, 1))), C=ARR(np.ones((1, 3))),
             D=ARR(np.ones((2, 2))), s=ARR(ANY_SHAPE)),
    ),
    "nyquist.det_nyquist": (
        nyquist.det_nyquist,
        dict(sys=LOOP, lam=1.0),
        dict(sys=[("str", "abc"), ("none", None)],
             lam=[("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)],
             radius=POS_OR_NONE, indent=POS_OR_NONE, n=INT(8),
             max_step=[("negative", -0.1), ("zero", 0.0), ("big", 3.0), ("nan", NAN),
                       ("str", "abc")],
             max_iter=INT(1), tol=POS, axis_tol=POS),
    ),
    "nyquist.det_nyquist-small-radius": (
        nyquist.det_nyquist,
        dict(sys=ct.tf([-100.0], [1.0, 1.0]), lam=1.0, radius=200.0),
        dict(radius=[("below_pole", 10.0)]),
    ),
    "nyquist.det_nyquist-indent": (
        nyquist.det_nyquist,
        dict(sys=LOOP_TF, lam=1.0),
        dict(indent=[("too_big", 5.0)]),
    ),
    "nyquist.det_nyquist_many": (
        nyquist.det_nyquist_many,
        dict(sys=LOOP, lams=np.array([1.0, 2.0])),
        dict(sys=[("str", "abc"), ("none", None)],
             lams=[("nan", [NAN]), ("inf", [INF]), ("empty", []), ("shape", np.ones((2, 2))),
                   ("str", "abc"), ("none", None)],
             radius=POS_OR_NONE, indent=POS_OR_NONE, n=INT(8),
             max_step=[("zero", 0.0), ("big", 3.0), ("nan", NAN)],
             max_iter=INT(1), tol=POS, axis_tol=POS),
    ),
    # ---- pendulum ----
    "pendulum.pendulum_rhs": (
        pendulum.pendulum_rhs,
        dict(x=[0.1, 0.0], u=0.0),
        dict(x=ARR([0.1, 0.0, 0.0]), u=REAL, g=POS, l=POS),
    ),
    "pendulum.pendulum_on_cart": (pendulum.pendulum_on_cart, dict(), dict(g=POS, l=POS)),
    # ---- steering ----
    "steering.sway_yaw_matrices": (
        steering.sway_yaw_matrices,
        SHIP,
        dict(m=POS, Iz=POS, xG=REAL, Yvdot=REAL, Yrdot=REAL, Yv=REAL, Yr=REAL, Ydelta=REAL,
             Nvdot=REAL, Nrdot=REAL, Nv=REAL, Nr=REAL, Ndelta=REAL,
             convention=[("unknown", "mss"), ("none", None)]),
    ),
    "steering.sway_yaw_matrices-mapping": (
        steering.sway_yaw_matrices,
        dict(m=SHIP),
        dict(m=[("missing", {"m": 1.0}, "coefficients"), ("unknown_key", dict(SHIP, Xu=1.0),
                "coefficients"), ("nan", dict(SHIP, Yv=NAN), "Yv"),
                ("str", dict(SHIP, Nr="abc"), "Nr", TypeError)]),
    ),
    "steering.rate_transfer_factors": (
        steering.rate_transfer_factors,
        dict(A=A2, B=[0.5, 1.0]),
        dict(A=ARR(np.ones((3, 3))), B=ARR(np.ones(3)), C=ARR_OR_NONE(np.ones(3))),
    ),
    "steering.heading_transfer_function": (
        steering.heading_transfer_function,
        dict(A=A2, B=[0.5, 1.0]),
        dict(A=ARR(np.ones((3, 3))), B=ARR(np.ones(3)), C=ARR_OR_NONE(np.ones(3))),
    ),
    "steering.pid_controller": (
        steering.pid_controller,
        dict(kp=1.0, tau_d=2.0, tau_i=6.0, tau_f=0.1),
        dict(kp=REAL, tau_d=NONNEG,
             tau_i=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("str", "abc"),
                    ("none", None)],
             tau_f=NONNEG),
    ),
    "poles.slow_poles": (
        poles.slow_poles,
        dict(poles=[-1.0, -2.0, -3.0 + 1j, -3.0 - 1j], n=3),
        dict(poles=ARR(np.ones((2, 2))), n=INT(1)),
    ),
    "poles.Sector": (
        poles.Sector,
        dict(wn_min=0.3, wn_max=0.5, zeta_min=0.7),
        dict(wn_min=POS, wn_max=POS,
             zeta_min=[("above_one", 2.0), ("nan", NAN), ("str", "abc"), ("none", None)]),
    ),
    "poles.sector_check": (
        poles.sector_check,
        dict(poles=[-0.3 + 0.2j, -0.3 - 0.2j], sector=(0.3, 0.5, 0.7)),
        dict(poles=ARR(np.ones((2, 2))), sector=BAD_SECTOR),
    ),
    "steering.sector_gain_interval": (
        steering.sector_gain_interval,
        dict(P=P_SHIP, tau_d=2.0, tau_i=6.0, sector=(0.3, 0.5, 0.7), n_grid=40),
        dict(P=[("str", "abc"), ("none", None)], tau_d=NONNEG,
             tau_i=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("str", "abc")],
             sector=BAD_SECTOR, n_slow=INT(1), kp_max=POS, n_grid=INT(10)),
    ),
    "steering.sector_excess": (
        steering.sector_excess,
        dict(P=P_SHIP, tau_d=2.0, tau_i=6.0, kp=1.3, sector=(0.3, 0.5, 0.7)),
        dict(P=[("str", "abc"), ("none", None)], tau_d=NONNEG, kp=REAL,
             tau_i=[("negative", -1.0), ("zero", 0.0), ("nan", NAN), ("str", "abc")],
             sector=BAD_SECTOR, n_slow=INT(1)),
    ),
    "steering.loopshaping_controller": (
        steering.loopshaping_controller,
        dict(P=P_SHIP, wc=0.2),
        dict(P=[("str", "abc"), ("none", None)], wc=POS),
    ),
    "steering.dimensional_pid_gains": (
        steering.dimensional_pid_gains,
        dict(kp=1.0, tau_d=2.0, tau_i=6.0, L=100.0, U=5.0),
        dict(kp=REAL, tau_d=NONNEG, L=POS, U=POS),  # tau_i (inf allowed): from @checked
    ),
    "steering.SpiralCurve": (
        steering.SpiralCurve,
        dict(K=1.0, n1=1.0, n3=1.0),
        dict(K=POS, n1=REAL, n3=POS, T=POS),
    ),
    "steering.spiral_test_simulation": (
        steering.spiral_test_simulation,
        dict(curve=SPIRAL, delta_max=0.5, n_steps=5, settle=20.0),
        dict(curve=OBJ, delta_max=POS, n_steps=INT(3), settle=POS),
    ),
    # ---- submarine ----
    "submarine.pitch_heave_matrices": (
        submarine.pitch_heave_matrices,
        PHD,
        dict({k: REAL for k in submarine.PITCH_HEAVE_KEYS}, m=POS, I_y=POS),
    ),
    "submarine.pitch_heave_from_mapping": (
        submarine.pitch_heave_from_mapping,
        dict(coeffs=DSRV),
        dict(coeffs=[("str", "abc"), ("none", None),
                     ("missing", {k: v for k, v in DSRV.items() if k != "M_q"}),
                     ("nan", _coeff("Z_w", NAN), "Z_w"), ("inf", _coeff("M_q", INF), "M_q"),
                     ("negative_mass", _coeff("m", -1.0), "m"),
                     ("str_value", _coeff("I_y", "abc"), "I_y")]),
    ),
    "submarine.vertical_stability_parameter": (
        submarine.vertical_stability_parameter,
        dict(coeffs=DSRV),
        dict(coeffs=[("str", "abc"), ("none", None),
                     ("missing", {k: v for k, v in DSRV.items() if k != "M_w"}),
                     ("nan", _coeff("Z_w", NAN), "Z_w"),
                     ("negative_mass", _coeff("m", -1.0), "m")]),
    ),
    "submarine.hydrostatic_BG": (
        submarine.hydrostatic_BG,
        dict(M_theta=-0.001, m=0.0364, U=2.0),
        dict(M_theta=REAL, m=POS, U=POS, g=POS),
    ),
    "submarine.state_scale": (submarine.state_scale, dict(U=2.0, L=15.0), dict(U=POS, L=POS)),
    "submarine.to_dimensional": (
        submarine.to_dimensional,
        dict(A=A4, B=B4, U=2.0, L=15.0),
        dict(A=ARR(np.ones((3, 3))), B=ARR(np.ones(3)), U=POS, L=POS),
    ),
    "submarine.to_nondimensional": (
        submarine.to_nondimensional,
        dict(A_d=A4, B_d=B4, U=2.0, L=15.0),
        dict(A_d=ARR(np.ones((3, 3))), B_d=ARR(np.ones(3)), U=POS, L=POS),
    ),
    "submarine.dimensional_time": (
        submarine.dimensional_time,
        dict(t_prime=np.array([0.0, 1.0]), U=2.0, L=15.0),
        dict(t_prime=ARR(ANY_SHAPE), U=POS, L=POS),
    ),
    "submarine.nondimensional_time": (
        submarine.nondimensional_time,
        dict(t=np.array([0.0, 1.0]), U=2.0, L=15.0),
        dict(t=ARR(ANY_SHAPE), U=POS, L=POS),
    ),
    "submarine.dimensional_states": (
        submarine.dimensional_states,
        dict(x_prime=np.ones(4), U=2.0, L=15.0),
        dict(x_prime=ARR(np.ones(3)), U=POS, L=POS),
    ),
    "submarine.nondimensional_states": (
        submarine.nondimensional_states,
        dict(x=np.ones(4), U=2.0, L=15.0),
        dict(x=ARR(np.ones(3)), U=POS, L=POS),
    ),
    "submarine.dimensional_gain": (
        submarine.dimensional_gain,
        dict(K_prime=np.ones(4), U=2.0, L=15.0),
        dict(K_prime=ARR(np.ones(3)), U=POS, L=POS),
    ),
    "submarine.nondimensional_gain": (
        submarine.nondimensional_gain,
        dict(K=np.ones(4), U=2.0, L=15.0),
        dict(K=ARR(np.ones(3)), U=POS, L=POS),
    ),
    "submarine.roll_restoring_stiffness": (
        submarine.roll_restoring_stiffness,
        dict(weight=1e5, g_above_b=-0.1),
        dict(weight=POS, g_above_b=REAL),
    ),
    "submarine.fin_derivative_at_speed": (
        submarine.fin_derivative_at_speed,
        dict(K_delta_ref=100.0, U_ref=2.0, U=3.0),
        dict(K_delta_ref=REAL, U_ref=POS, U=NONNEG),
    ),
    "submarine.roll_gain_range": (
        submarine.roll_gain_range,
        dict(stiffness=1e4, K_delta=100.0),
        dict(stiffness=REAL,
             K_delta=[("zero", 0.0), ("nan", NAN), ("inf", INF), ("str", "abc"), ("none", None)]),
    ),
    "submarine.roll_closed_loop_poles": (
        submarine.roll_closed_loop_poles,
        dict(k=1.0, inertia=1e3, damping=100.0, stiffness=1e4, K_delta=100.0),
        dict(k=REAL, inertia=POS, damping=NONNEG, stiffness=REAL, K_delta=REAL),
    ),
    "submarine.settling_time": (
        submarine.settling_time,
        dict(t=np.linspace(0.0, 10.0, 50), y=1.0 - np.exp(-np.linspace(0.0, 10.0, 50))),
        dict(t=[("shape", np.linspace(0.0, 10.0, 49)), ("nan", _with_first(np.zeros(50), NAN)),
                ("decreasing", np.linspace(10.0, 0.0, 50)), ("str", "abc"), ("none", None)],
             y=ARR(np.ones((50, 2))),
             threshold=[("negative", -0.1), ("zero", 0.0), ("one", 1.0), ("nan", NAN),
                        ("str", "abc"), ("none", None)]),
    ),
    # ---- plotting ----
    "plotting.draw_sector": (
        plotting.draw_sector,
        dict(ax=_ax, sector=(0.3, 0.5, 0.7)),
        dict(sector=BAD_SECTOR),
    ),
    "plotting.mark_poles": (
        plotting.mark_poles,
        dict(ax=_ax, poles=[-1.0, -2.0 + 1j]),
        dict(poles=ARR(np.ones((2, 2)))),
    ),
    "plotting.LoopExplorer": (
        plotting.LoopExplorer,
        dict(P=P_SHIP, controller=lambda kp: steering.pid_controller(kp, 2.0, 6.0)),
        dict(P=[("str", "abc"), ("none", None)],
             controller=[("str", "abc"), ("none", None)],
             t_final=POS, n_gains=INT(10),
             gain_range=[("negative", (-1.0, 1.0)), ("nan", (NAN, 1.0)), ("str", "abc")],
             omega=[("negative", (-1.0, 1.0)), ("nan", (NAN, 1.0)), ("str", "abc")]),
    ),
    "plotting.loop_curves": (
        plotting.loop_curves,
        dict(P=P_SHIP, C=ct.tf([3.0], [1.0]), gains=np.logspace(-2, 2, 5),
             t=np.linspace(0.0, 5.0, 20), omega=np.logspace(-2, 2, 20)),
        dict(P=[("str", "abc"), ("none", None)], C=[("str", "abc"), ("none", None)],
             gains=ARR(np.ones((2, 2))), t=ARR(np.ones((2, 2))), omega=ARR(np.ones((2, 2)))),
    ),
    # ---- answers and data ----
    "answers.answers_path": (answers.answers_path, dict(), dict()),
    "answers.load_key": (answers.load_key, dict(), dict()),
    "answers.expected": (
        answers.expected,
        dict(problem="P1", name="F_bearing"),
        dict(problem=[("none", None), ("number", 1.0)], name=[("none", None), ("number", 1.0)]),
    ),
    "answers.verify": (
        answers.verify,
        dict(problem="P1", name="F_bearing", value=219324.542246),
        dict(problem=[("none", None, "None", answers.AnswerMismatch),
                      ("number", 1.0, "1.0", answers.AnswerMismatch)],
             name=[("none", None, "None", answers.AnswerMismatch),
                   ("number", 1.0, "1.0", answers.AnswerMismatch)],
             value=[("nan", NAN, "not finite", answers.AnswerMismatch),
                    ("str", "abc", "abc", answers.AnswerMismatch),
                    ("none", None, "None", answers.AnswerMismatch)],
             rtol=NONNEG, atol=NONNEG),
    ),
    "answers.check": (
        answers.check,
        dict(problem="P1", name="F_bearing", value=219324.542246),
        dict(),  # check never raises (documented): see test_check_never_raises
    ),
    # the rule and the hand-in: no declared checks (accepts and to_plain never raise on a
    # student's value; hand_in raises AnswerMismatch by design, see test_answers.py)
    "answers.accepts": (
        answers.accepts,
        dict(problem="T", name="x", value=2.0,
             entry=answers.quantised_hashes("T", "x", 2.0)),
        dict(),
    ),
    "answers.entry_rule": (answers.entry_rule, dict(raw=2.0), dict()),
    "answers.grid_steps": (answers.grid_steps, dict(rtol=1e-3), dict()),
    "answers.to_plain": (answers.to_plain, dict(value=[1.0, 2.0]), dict()),
    "answers.hand_in": (
        answers.hand_in,
        dict(problem="P1", name="F_bearing", value=219324.542246),
        dict(),
    ),
    "answers.hand_in_results": (
        answers.hand_in_results,
        dict(problem="P1", name="f", function=abs, cases=[(-1.0,)], reference="math:fabs"),
        dict(),
    ),
    "answers.verify_method": (
        answers.verify_method,
        dict(problem="P1", name="f", function=abs, cases=[(-1.0,)], reference="math:fabs"),
        dict(),
    ),
    "answers.quantised_hashes": (
        answers.quantised_hashes,
        dict(problem="P1", name="x", value=2.0),
        dict(problem=[("none", None), ("number", 1.0)], name=[("none", None), ("number", 1.0)],
             value=[("nan", NAN, "finite"), ("none", None), ("object", object())],
             atol=NONNEG),
    ),
    "answers.student_key_path": (answers.student_key_path, dict(), dict()),
    "answers.load_student_key": (answers.load_student_key, dict(), dict()),
    "data.data_dir": (data.data_dir, dict(), dict()),
    "data.load_data": (
        data.load_data,
        dict(name="dsrv"),
        dict(name=[("unknown", "no_such_file"), ("path", "../answers"), ("none", None),
                   ("number", 1.0)]),
    ),
    # ---- _validate (the checks themselves, with a user-chosen name) ----
    "_validate.finite_scalar": (
        _validate.finite_scalar,
        dict(name="speed", value=1.0),
        dict(value=[("nan", NAN, "speed"), ("inf", INF, "speed"), ("str", "abc", "speed"),
                    ("none", None, "speed"), ("bool", True, "speed"),
                    ("complex", 1j, "speed")]),
    ),
    "_validate.positive": (
        _validate.positive,
        dict(name="speed", value=1.0),
        dict(value=[("negative", -1.0, "speed"), ("zero", 0.0, "speed"),
                    ("nan", NAN, "speed"), ("none", None, "speed")]),
    ),
    "_validate.nonnegative": (
        _validate.nonnegative,
        dict(name="mass", value=0.0),
        dict(value=[("negative", -1.0, "mass"), ("nan", NAN, "mass"), ("str", "abc", "mass")]),
    ),
    "_validate.in_range": (
        _validate.in_range,
        dict(name="zeta", value=0.5, low=0.0, high=1.0),
        dict(value=[("above", 2.0, "zeta"), ("below", -1.0, "zeta"), ("nan", NAN, "zeta"),
                    ("none", None, "zeta")]),
    ),
    "_validate.finite_array": (
        _validate.finite_array,
        dict(name="x", value=[1.0, 2.0], shape=(2,)),
        dict(value=[("shape", [1.0, 2.0, 3.0], "x"), ("nan", [NAN, 1.0], "x"),
                    ("inf", [INF, 1.0], "x"), ("ragged", [[1.0], [1.0, 2.0]], "x"),
                    ("str", "abc", "x"), ("none", None, "x"), ("complex", [1j, 1.0], "x")]),
    ),
    "_validate.square_matrix": (
        _validate.square_matrix,
        dict(name="A", value=np.eye(2)),
        dict(value=[("shape", np.ones((2, 3)), "A"), ("nan", [[NAN]], "A"),
                    ("vector", np.ones(2), "A"), ("str", "abc", "A"), ("none", None, "A")]),
    ),
    "_validate.integer": (
        _validate.integer,
        dict(name="n", value=3, minimum=1),
        dict(value=[("float", 2.5, "n"), ("below_min", 0, "n"), ("bool", True, "n"),
                    ("str", "3", "n"), ("none", None, "n")]),
    ),
}  # fmt: skip


# ---------------------------------------------------------------------------
# lib-arch block (issue 14): the split formation modules, the PID type, the gain
# schedule, edge weights, tiny LQR weights and singular matrices
# ---------------------------------------------------------------------------

import networkx as nx  # noqa: E402

from course_lib import formation_sim, formation_stability, graphs, pid  # noqa: E402


def _ring_with_weight(weight: Any) -> nx.Graph:
    g = nx.cycle_graph(4)
    g.edges[0, 1]["weight"] = weight
    return g


_A_LQR = np.array([[0.0, 1.0], [-2.0, -3.0]])
_B_LQR = np.array([[0.0], [1.0]])

TABLE.update(
    {
        "formation.laplacian[weights]": (
            formation.laplacian,
            dict(graph=_ring_with_weight(2.0), normalise=False),
            dict(graph=[("str_weight", _ring_with_weight("abc")),
                        ("none_weight", _ring_with_weight(None)),
                        ("nan_weight", _ring_with_weight(NAN)),
                        ("negative_weight", _ring_with_weight(-1.0), "adjacency")],
                 normalise=[("str", "yes"), ("none", None), ("number", 1.0)]),
        ),
        "formation.simulate_formation[rho_grid]": (
            formation.simulate_formation,
            dict(params=KP, lap=LAP6, z_ref=ZR6, x0=X06, controller=formation.PID(1.0),
                 t_final=0.2, dt=0.02),
            dict(rho_grid=[("unsorted", [1.0, 3.0, 2.0]), ("one_point", [2.0]),
                           ("repeated", [1.0, 1.0, 2.0]), ("zero", [0.0, 1.0]),
                           ("nan", [NAN, 1.0]), ("str", "abc"), ("shape", np.ones((2, 2)))],
                 model=[("unknown", "other"), ("none", None)],
                 disturbance=[("str", "abc"), ("number", 1.0)]),
        ),
        "formation.GainSchedule": (
            formation.GainSchedule,
            dict(params=KP, grid=np.array([1.0, 2.0, 3.0]), omega=K_XIDOT, model="thesis"),
            dict(params=OBJ,
                 grid=[("unsorted", [1.0, 3.0, 2.0]), ("one_point", [2.0]), ("zero", [0.0, 1.0]),
                       ("nan", [NAN, 1.0]), ("str", "abc"), ("none", None)],
                 omega=[("zero", 0.0), ("nan", NAN), ("str", "abc"), ("none", None)],
                 model=[("unknown", "other"), ("none", None)],
                 fixed=[("zero", 0.0), ("nan", NAN), ("str", "abc")],
                 max_points=INT(2)),
        ),
        "formation.distinct_eigenvalues[include_zero]": (
            formation.distinct_eigenvalues,
            dict(eig=np.array([0.0, 1.0]), include_zero=False),
            dict(include_zero=[("str", "no"), ("none", None), ("number", 0.0)]),
        ),
        "pid.PID.ss": (
            lambda tau: pid.PID(1.0, 2.0, 1.0, tau).ss(),
            dict(tau=0.1),
            dict(tau=[("improper", 0.0), ("negative", -1.0), ("nan", NAN), ("str", "abc")]),
        ),
        # R = 1e-12 is solved (scipy 1.17: the gain is right to 5e-9, test_lqg checks it)
        "kelly.lqr_gain[tiny R]": (
            kelly.lqr_gain,
            dict(A=_A_LQR, B=_B_LQR, Q=np.diag([1.0, 0.0]), R=1e-6),
            dict(R=[("tinier", 1e-16)]),
        ),
        "lqg.lqr_gain[tiny R]": (
            lqg.lqr_gain,
            dict(A=_A_LQR, B=_B_LQR, Q=np.diag([1.0, 0.0]), R=1e-6),
            dict(R=[("tinier", 1e-16)]),
        ),
        "lqg.ltr_sweep[tiny rho]": (
            lqg.ltr_sweep,
            dict(A=_A_LQR, B=_B_LQR, C=np.array([[1.0, 0.0]]), H=np.array([[1.0], [1.0]]),
                 rho=[1.0], omega=[0.1, 1.0]),
            dict(rho=[("tinier", [1.0, 1e-16])]),
        ),
        "kelly.precompensator[singular]": (
            kelly.precompensator,
            dict(A=np.diag([-1.0, -2.0]), B=np.eye(2), C=np.eye(2), K=np.zeros((2, 2))),
            dict(B=[("singular_dc_gain", np.array([[1.0, 0.0], [0.0, 0.0]]), "C")]),
        ),
        "formation.delay_margin[complex]": (
            formation.delay_margin,
            dict(loop=ct.ss(ct.tf([2.0], [1.0, 1.0, 0.0])), lam=0.5 + 0.5j),
            dict(lam=[("shape", np.ones(2)), ("nan", complex(NAN, 1.0))],
                 w=[("zero", [0.0, 1.0]), ("empty_str", "")]),
        ),
    }
)  # fmt: skip
# the split modules' public names are all re-exported by formation (rows above)
assert all(
    set(m.__all__) <= set(formation.__all__)
    for m in (graphs, pid, formation_stability, formation_sim)
)


# ---------------------------------------------------------------------------
# rows that do not (yet) reject the input properly: (function, parameter, label) -> what
# happens instead. Filled in from running the table; see the report of this file.
# ---------------------------------------------------------------------------

KNOWN_GAPS: dict[tuple[str, str, str], str] = {}


def _resolve(kwargs: dict[str, Any]) -> dict[str, Any]:
    """Call factories (e.g. a fresh Axes) so every call gets its own object."""
    return {k: (v() if v is _ax else v) for k, v in kwargs.items()}


def _rows() -> list[Any]:
    rows = []
    for fname, (_func, good, spec) in TABLE.items():
        for param, kind in spec.items():
            good_value = None if good is None else good.get(param)
            bads = _expand(kind, good_value) if isinstance(kind, Kind) else kind
            for bad in bads:
                label, value = bad[0], bad[1]
                match = bad[2] if len(bad) > 2 else param
                exc = bad[3] if len(bad) > 3 else ValueError
                marks = []
                gap = KNOWN_GAPS.get((fname, param, label))
                if gap is not None:
                    marks.append(pytest.mark.xfail(strict=True, reason=gap))
                rows.append(
                    pytest.param(fname, param, value, match, exc,
                                 id=f"{fname}-{param}-{label}", marks=marks)
                )  # fmt: skip
        # rows generated from the parameter rules the function declares (@checked)
        for param, label, value, exc in _validate.bad_input_rows(_func, good or {}):
            kind = spec.get(param)
            by_hand = isinstance(kind, Kind) and kind.name in ("arr", "arr_opt")  # has "empty"
            if param in spec and (label != "empty" or by_hand):
                continue  # listed by hand; a declared array's empty value is added all the same
            marks = []
            gap = KNOWN_GAPS.get((fname, param, label))
            if gap is not None:
                marks.append(pytest.mark.xfail(strict=True, reason=gap))
            rows.append(
                pytest.param(fname, param, value, param, exc,
                             id=f"{fname}-{param}-{label}-declared", marks=marks)
            )  # fmt: skip
    return rows


ROWS = _rows()
EXPECTED_PUBLIC = {
    mod.__name__.split(".")[-1]: mod
    for mod in (cables, dynamics, formation, hydro, kelly, lqg, navigation, nyquist, pendulum,
                poles, steering, submarine, plotting, answers, data, _validate)
}  # fmt: skip


def test_table_counts() -> None:
    """The table holds hundreds of bad inputs (the count is reported in the commit)."""
    assert len(ROWS) >= 500


@pytest.mark.parametrize(
    "fname", [name for name, (_, good, _) in TABLE.items() if good is not None]
)
def test_good_call(fname: str) -> None:
    func, good, _ = TABLE[fname]
    func(**_resolve(good))


@pytest.mark.parametrize("fname, param, value, match, exc", ROWS)
def test_bad_input_names_the_parameter(
    fname: str, param: str, value: Any, match: str, exc: type[Exception]
) -> None:
    func, good, _ = TABLE[fname]
    kwargs = _resolve(good or {})
    kwargs[param] = value
    with pytest.raises(exc, match=rf"(?<![A-Za-z0-9_]){re.escape(match)}(?![A-Za-z0-9_])"):
        func(**kwargs)


CHECK_BAD = [
    ("problem", None), ("problem", 1.0), ("name", None), ("name", 1.0), ("value", NAN),
    ("value", "abc"), ("value", None), ("value", [..., ...]), ("value", [1.0, "a"]),
]  # fmt: skip
# (check takes no tolerance at all: test_answers.py)


@pytest.mark.parametrize("param, value", CHECK_BAD)
def test_check_never_raises(param: str, value: Any, capsys: pytest.CaptureFixture) -> None:
    """``check`` is the student's self-check: documented never to raise, it says False."""
    kwargs: dict[str, Any] = dict(problem="P1", name="F_bearing", value=219324.542246)
    kwargs[param] = value
    assert answers.check(**kwargs) is False
    assert capsys.readouterr().out.strip()


# Result containers and exceptions carry no argument checks of their own.
NOT_CALLED = {
    "cables": {"SEAWATER_DENSITY", "GRAVITY", "ResonanceWarning"},
    "formation": {"Verdict", "FormationSim", "UnresolvedLoop"},
    "hydro": {"RHO_SEAWATER", "SlenderBodyDerivatives", "HeaveDerivatives",
              "LambCoefficients", "SpheroidAddedMass", "FinDerivatives", "SailDerivatives"},
    "dynamics": {"SecondOrderClass"},
    "lqg": {"LTRResult", "LQGDesign"},
    "navigation": {"STANDARD_GRAVITY", "AttitudeEstimate"},
    "nyquist": {"DetNyquistResult", "NyquistAccuracyWarning"},
    "steering": {"GainInterval", "RateFactors", "SectorSearchWarning", "PIDGains"},
    "plotting": {"LoopCurves"},
    "submarine": {"PITCH_HEAVE_KEYS", "STATE_NAMES"},
    "answers": {"AnswerMismatch", "GRID_STEP", "DEFAULT_RTOL", "HAND_IN_MIME"},
    # the declaration mechanism itself (tested in test_validate.py)
    "_validate": {"ArgumentTypeError", "Rule", "Real", "Positive", "NonNegative", "Integer",
                  "Boolean", "Gain", "Array", "Square", "Weight", "Instance", "OneOf",
                  "Coefficients", "LTI", "Text", "Record", "States", "Compare",
                  "Relation", "checked",
                  "unchecked", "declared", "bad_input_rows", "as_state_space"},
}  # fmt: skip


@pytest.mark.parametrize("modname", sorted(EXPECTED_PUBLIC))
def test_every_public_function_is_in_the_table(modname: str) -> None:
    mod = EXPECTED_PUBLIC[modname]
    listed = {name.split(".", 1)[1] for name in TABLE if name.split(".", 1)[0] == modname}
    missing = set(mod.__all__) - listed - NOT_CALLED.get(modname, set())
    assert not missing, f"{modname}: public names without a bad-input row: {sorted(missing)}"
