"""Keys and claims of notebook 08_formation_nyquist for any variant of its data (instructor only).

``key(tables)`` computes every ``[formation]`` entry of ``data/answers.toml`` from the data
tables of ``data/formation_thesis.toml`` (as :func:`course_lib.data.load_data` returns them,
under any variant: the formation gains ``P_Kp``, ``PI1_Ti``, ``PI2_Ti`` vary) and the Kelly
vehicle of ``data/kelly_vehicle.toml`` (which does not), with course_lib and routes of its
own: characteristic polynomials for the coefficients of ``P(s)`` (the notebook converts
state space to transfer functions), the PBH test for the thesis's column-wise pole count
(the notebook factors each column's denominator), the closed form ``-(I + Kp L)^-1 Z_ref``
for the P controller's stationary error (the notebook reads it off a simulation; the slow
test runs the notebook and its verify compares the two), course_lib's exact gain and delay
margins, and ``course_lib.formation.simulate_formation`` for the PI runs of case 1.

The entries that only the PID simulations give (cases 1 and 2, equation 3, the delay
bracket: twelve runs, seven of equation 3, minutes of computing) depend on data that no
variant changes (:data:`PID_INPUTS`); while those are the printed ones, ``key`` takes them
from the printed key, and :func:`simulated_pid_entries` computes them (the slow test
checks that it reproduces ``data/answers.toml``); should a variant ever change one of those
inputs, ``key`` computes them.

``CLAIMS`` are the statements of the notebook's prose that depend on the data, each a check
of the data and the key.

Examples
--------
>>> from course_lib.data import load_data
>>> k = key(load_data("formation_thesis"))["formation"]
>>> k["count_PI1"], k["stable_PI2"], round(k["g_star_PI1"], 4)
([0, 0, 2], True, 1.588)
>>> failed_claims(load_data("formation_thesis"), {"formation": k})
[]
"""

from __future__ import annotations

import functools
import math
import tomllib
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from course_lib import formation as fm
from course_lib import kelly
from course_lib.answers import _decode, load_key
from course_lib.data import data_dir, values
from course_lib.formation_sim import default_rho_grid
from course_lib.variants import declarations

from . import claims

STEM = "08_formation_nyquist"
LAMS = (0.5, 1.5, 2.0)  # the distinct nonzero eigenvalues of the ring of six
N_RING = 6
T_FINAL = 60.0  # s, the notebook's runs
CLOCK_SPACING = 1.4 / 3  # m, the notebook's reading of InitForm.m's z_r1 = -1.4
AMPLITUDES = (0.1, 0.2, 0.3, 0.4, 0.6, 1.0)  # the notebook's sweep of equation 3
RAMP_TIME = 20.0  # s, the notebook's ramp of the offsets
SEMICIRCLE = 1e-3 * np.exp(1j * np.linspace(-np.pi / 2, np.pi / 2, 101))  # question 4
RHP = 1e-9  # a real part above it is in the right half plane (the notebook's threshold)
#: the data behind the PID simulations: the PID gains, the cases and the vehicle
PID_INPUTS = ("controllers.PID_Kp", "controllers.PID_Ti", "controllers.PID_Td", "case1", "case2")
SIMULATED_PID = (
    "case1_PID_error_20s",
    "case1_PID_final_error",
    "case1_min_separation",
    "case2_PID_final_error",
    "case2_min_separation",
    "nonlinear_converges",
    "nonlinear_case1_ramped_converges",
    "delay_bracket_decays_grows",
)


# --- the model and the controllers -------------------------------------------------------------


@functools.lru_cache(maxsize=4)
def plant(which: str = "stabiltest", model: str = "thesis") -> kelly.ClosedLoopPlant:
    """The LQR-closed vehicle of a parameter set of ``data/kelly_vehicle.toml`` (not varied)."""
    return kelly.closed_loop_plant(*kelly.load_params(which), model)


def controllers_of(tables: dict[str, Any]) -> dict[str, fm.PID]:
    """The notebook's four formation controllers (section 5) from the data tables."""
    c = values(tables["controllers"])
    return {
        "P": fm.PID(c["P_Kp"]),
        "PI1": fm.PID(c["PI1_Kp"], c["PI1_Ti"]),
        "PI2": fm.PID(c["PI2_Kp"], c["PI2_Ti"]),
        "PID": fm.PID(c["PID_Kp"], c["PID_Ti"], c["PID_Td"]),
    }


def _ring() -> np.ndarray:
    return fm.laplacian(fm.ring_adjacency(N_RING), normalise=True)


def _rho_ref() -> float:
    return kelly.load_params("stabiltest")[1]


def _case1(tables: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The hexagon's initial state (rates zero, theta = beta) and offsets ``Z_ref``."""
    c1 = values(tables["case1"])
    x0 = np.zeros((N_RING, 6))
    x0[:, 0], x0[:, 1], x0[:, 2] = c1["r0"], c1["beta0"], c1["beta0"]
    return x0, fm.formation_offsets(_ring(), fm.hexagon_target(N_RING, _rho_ref()))


def _sim_kwargs(tables: dict[str, Any]) -> dict[str, Any]:
    omega = values(tables["case1"])["omega_ref"]
    return dict(plant="lpv", model="thesis", rho_ref=_rho_ref(), omega_ref=omega, t_final=T_FINAL)


def _simulate(*args: Any, **kwargs: Any) -> fm.FormationSim:
    with warnings.catch_warnings():  # the schedule's hold below its table is expected
        warnings.filterwarnings("ignore", message="rho_grid", category=RuntimeWarning)
        return fm.simulate_formation(*args, **kwargs)


@functools.lru_cache(maxsize=64)
def _case1_run(
    kp: float, ti: float | None, td: float, r0: tuple, beta0: tuple, omega: float
) -> fm.FormationSim:
    """Case 1 with one controller (cached: the key and the claims read the same run)."""
    tables = {"case1": {"r0": {"value": list(r0)}, "beta0": {"value": list(beta0)},
                        "omega_ref": {"value": omega}}}  # fmt: skip
    x0, zref = _case1(tables)
    params = kelly.load_params("stabiltest")[0]
    return _simulate(params, _ring(), zref, x0, fm.PID(kp, ti, td), **_sim_kwargs(tables))


def case1_run(tables: dict[str, Any], name: str) -> fm.FormationSim:
    """The notebook's case-1 run (question 6.2) of controller ``name``."""
    k, c1 = controllers_of(tables)[name], values(tables["case1"])
    return _case1_run(k.Kp, k.Ti, k.Td, tuple(c1["r0"]), tuple(c1["beta0"]), float(c1["omega_ref"]))


def growth_rate(sim: fm.FormationSim, t0: float = 20.0, t1: float = 60.0) -> float:
    """Least-squares slope of ln max |Z - Z_ref| (both channels) over t0..t1, 1/s."""
    sel = (sim.t > t0 - 1e-9) & (sim.t < t1 + 1e-9)
    return float(np.polyfit(sim.t[sel], np.log(sim.formation_error()[sel].max(axis=1)), 1)[0])


# --- the linear entries --------------------------------------------------------------------------


def p_coefficients(p: kelly.ClosedLoopPlant) -> dict[str, list[float]]:
    """Denominator and numerators of ``P(s)`` by characteristic polynomials:
    ``c_i adj(sI - A) b_j = det(sI - A + b_j c_i) - det(sI - A)``."""
    a, b, c = (np.asarray(m, dtype=float) for m in (p.P.A, p.P.B, p.P.C))
    den = np.poly(a)
    out = {"P_den": den.tolist()}
    for i in range(2):
        for j in range(2):
            num = np.poly(a - np.outer(b[:, j], c[i])) - den
            out[f"P_num{i + 1}{j + 1}"] = np.where(np.abs(num) < 1e-9, 0.0, num).tolist()
    return out


def _closed_lambda_poles(loop: Any, lam: float) -> np.ndarray:
    return np.linalg.eigvals(loop.A - lam * loop.B @ loop.C)  # D = 0 for these loops


def _pbh_rhp_per_column(loop: Any, lam: float) -> int:
    """RHP poles that each column of the closed lambda loop carries (controllable from its
    input and observable, the PBH test), summed over the columns."""
    a = loop.A - lam * loop.B @ loop.C
    n = a.shape[0]
    total = 0
    for j in range(loop.B.shape[1]):
        b = lam * loop.B[:, [j]]
        for z in np.linalg.eigvals(a):
            if z.real <= RHP:
                continue
            ctrb = np.linalg.matrix_rank(np.hstack([z * np.eye(n) - a, b]), tol=1e-8)
            obsv = np.linalg.matrix_rank(np.vstack([z * np.eye(n) - a, loop.C]), tol=1e-8)
            total += int(ctrb == n and obsv == n)
    return total


def _semicircle_j(loop: Any, lam: float) -> float:
    """Median real part of det[I + lam G(s)] s^2 on the small semicircle of question 4."""
    a, b, c = loop.A, loop.B, loop.C
    dets = [
        np.linalg.det(np.eye(2) + lam * (c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b))) * s**2
        for s in SEMICIRCLE
    ]
    return float(np.median(np.real(dets)))


def _verdict_entries(name: str, loop: Any) -> dict[str, Any]:
    rows = fm.verdicts(loop, np.array(LAMS))
    rhp = [int(np.sum(_closed_lambda_poles(loop, lam).real > RHP)) for lam in LAMS]
    return {
        f"count_{name}": [int(r.count) for r in rows],
        f"rhp_poles_{name}": rhp,
        f"stable_{name}": bool(all(r.stable for r in rows) and not any(rhp)),
    }


def sigma_of(loop: Any) -> float:
    """Largest real part of the closed lambda loops (every lambda of the ring), 1/s."""
    return max(float(np.max(_closed_lambda_poles(loop, lam).real)) for lam in LAMS)


def key_formation(tables: dict[str, Any]) -> dict[str, Any]:
    """The ``[formation]`` key (every entry of notebook 08) for the data ``tables``."""
    params, rho, xidot = kelly.load_params("stabiltest")
    a_de, b_de, _ = kelly.linearise(params, rho, xidot, "derived")
    a_th, b_th, _ = kelly.linearise(params, rho, xidot, "thesis")
    alpha0, _ = kelly.equilibrium(params, rho, xidot)
    k_thesis = kelly.lqr_gain(a_th, b_th)
    design = plant("stabiltest", "thesis")
    ks = controllers_of(tables)
    loops = {name: fm.loop_transfer(design.P, k) for name, k in ks.items()}
    derived = plant("stabiltest", "derived").P
    out: dict[str, Any] = {
        "laplacian_eigenvalues": np.sort(fm.ring_eigenvalues(N_RING)).tolist(),
        "A_derived_r_to_betaddot": float(a_de[4, 0]),
        "B_derived_betaddot": float(b_de[4, 0]),
        "B_thesis_betaddot": float(b_th[4, 0]),
        "alpha0_deg": math.degrees(alpha0),
        "thesis_lqr_on_eq3_max_real": float(np.max(np.linalg.eigvals(a_de - b_de @ k_thesis).real)),
        **p_coefficients(design),
        "P_den_compute_set": p_coefficients(plant("compute", "thesis"))["P_den"],
        "T_precompensator": np.asarray(design.T).tolist(),
        "J_small_semicircle_PI1_lam05": _semicircle_j(loops["PI1"], 0.5),
    }
    for name in ("P", "PI1", "PI2", "PID"):
        out.update(_verdict_entries(name, loops[name]))
    out["rhp_PI1_lambda2_columnwise"] = _pbh_rhp_per_column(loops["PI1"], 2.0)
    x0, zref = _case1(tables)
    lap = _ring()
    kp = ks["P"].Kp  # steady state of Y = P(0) Kp (Z_ref - L Y) with P(0) = I
    out["case1_P_stationary_error"] = (-np.linalg.solve(np.eye(N_RING) + kp * lap, zref)).tolist()
    out["case1_PI2_final_error"] = case1_run(tables, "PI2").formation_error()[-1].tolist()
    rate = growth_rate(case1_run(tables, "PI1"))
    sigma = sigma_of(loops["PI1"])
    out["case1_PI1_growth_rate"] = rate
    out["case1_PI1_diverges"] = bool(rate > 0 and rate >= sigma / 2)
    for name in ("PI2", "PID"):
        rows = fm.verdicts(fm.loop_transfer(derived, ks[name]), np.array(LAMS))
        out[f"count_{name}_derived"] = [int(r.count) for r in rows]
    g_star = fm.max_stable_gain(loops["PID"])
    out["g_star_PID"] = g_star
    out["gain_margin_PID"] = (g_star / (ks["PID"].Kp * np.array(LAMS))).tolist()
    out["Kp_max_ring6_PID"] = g_star / max(LAMS)
    out["g_star_PI1"] = fm.max_stable_gain(loops["PI1"])
    out["delay_margin_PID"] = [fm.delay_margin(loops["PID"], lam) for lam in LAMS]
    out.update(_pid_entries(tables))
    return {name: out[name] for name in load_key()["formation"]}  # the key's order


def key(tables: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Every key entry of notebook 08 for ``tables`` (``load_data("formation_thesis")``)."""
    return {"formation": key_formation(tables)}


# --- the PID simulations -----------------------------------------------------------------------


def _printed_tables() -> dict[str, Any]:
    with open(Path(data_dir()) / "formation_thesis.toml", "rb") as fh:
        return tomllib.load(fh)


def pid_inputs_printed(tables: dict[str, Any]) -> bool:
    """True when every input of the PID simulations is the printed problem's (and the
    vehicle's data declare no variation)."""
    if declarations("kelly_vehicle"):
        return False
    printed = _printed_tables()
    for label in PID_INPUTS:
        table, _, name = label.partition(".")
        names = [name] if name else list(printed[table])
        for n in names:
            if tables[table][n]["value"] != printed[table][n]["value"]:
                return False
    return True


def _pid_entries(tables: dict[str, Any]) -> dict[str, Any]:
    if pid_inputs_printed(tables):
        stored = load_key()["formation"]
        return {name: _decode(stored[name]) for name in SIMULATED_PID}
    return simulated_pid_entries(tables)


def simulated_pid_entries(tables: dict[str, Any]) -> dict[str, Any]:
    """The PID simulations' entries (sections 6 and 8), computed (a few minutes)."""
    params, rho, xidot = kelly.load_params("stabiltest")
    alpha0, _ = kelly.equilibrium(params, rho, xidot)
    pid, lap = controllers_of(tables)["PID"], _ring()
    kwargs = _sim_kwargs(tables)
    x0, zref = _case1(tables)
    sim1 = case1_run(tables, "PID")
    c2 = values(tables["case2"])
    x2 = np.zeros((N_RING, 6))
    x2[:, 0], x2[:, 1], x2[:, 2] = c2["r0"], c2["beta0"], c2["beta0"]
    z2 = fm.formation_offsets(
        lap, fm.clock_hand_target(N_RING, rho - 2.5 * CLOCK_SPACING, CLOCK_SPACING)
    )
    sim2 = _simulate(params, lap, z2, x2, pid, **kwargs)
    nonlinear = {**kwargs, "plant": "nonlinear", "model": "derived"}
    converges = []
    for scale in AMPLITUDES:
        xs = x0.copy()
        xs[:, 0] = rho + scale * (xs[:, 0] - rho)
        xs[:, 2] += alpha0
        try:
            run = _simulate(params, lap, scale * zref, xs, pid, **nonlinear)
        except RuntimeError:
            converges.append(False)
            continue
        rel = run.formation_error()[-1].max() / max(np.abs(scale * zref).max(), 1e-12)
        converges.append(bool(rel < 1e-3))
    xr = x0.copy()
    xr[:, 2] += alpha0
    ramp = _simulate(
        params, lap, zref, xr, pid, **{**nonlinear, "t_final": RAMP_TIME + T_FINAL},
        ramp_time=RAMP_TIME,
    )  # fmt: skip
    loop = fm.loop_transfer(plant("stabiltest", "thesis").P, pid)
    h = min(fm.delay_margin(loop, lam) for lam in LAMS)
    bracket = []
    for factor in (0.9, 1.1):
        run = _simulate(
            params, lap, zref, x0, pid, **{**kwargs, "t_final": 150.0, "schedule": "fixed"},
            delay=factor * h,
        )  # fmt: skip
        err = run.formation_error().max(axis=1)
        mid, late = err[(run.t > 30) & (run.t < 60)].max(), err[run.t > 120].max()
        bracket.append(bool(late < mid) if factor < 1 else bool(late > mid))
    return {
        "case1_PID_error_20s": sim1.formation_error()[200].tolist(),
        "case1_PID_final_error": sim1.formation_error()[-1].tolist(),
        "case1_min_separation": float(sim1.min_separation.min()),
        "case2_PID_final_error": sim2.formation_error()[-1].tolist(),
        "case2_min_separation": float(sim2.min_separation.min()),
        "nonlinear_converges": converges,
        "nonlinear_case1_ramped_converges": bool(ramp.formation_error()[-1].max() < 1e-5),
        "delay_bracket_decays_grows": bracket,
    }


# --- the claims of the notebook's prose (each: data tables, key -> holds) ---------------------


def _pi1_unstable_at_two_only(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§5 and the thesis's figure 19: PI1 is unstable at lambda = 2 only, N = 2 clockwise,
    and the Nyquist count agrees with the closed-loop poles."""
    f = k["formation"]
    return f["count_PI1"] == [0, 0, 2] == f["rhp_poles_PI1"] and not f["stable_PI1"]


def _others_stable(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§5: 'P, PI with Ti = 2 and PID are stable for every eigenvalue'."""
    f = k["formation"]
    return all(
        f[f"stable_{n}"] and f[f"count_{n}"] == [0, 0, 0] == f[f"rhp_poles_{n}"]
        for n in ("P", "PI2", "PID")
    )


def _four_poles_are_two(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§5.2: the thesis's 'four poles' are the two of lambda = 2, counted per column."""
    f = k["formation"]
    return f["rhp_PI1_lambda2_columnwise"] == 4 == 2 * f["rhp_poles_PI1"][2]


def _semicircle_formula(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§4: 'J on the small semicircle is (lambda Kp/Ti)^2, as the thesis's approximation
    says' (within the 1 % of the entry's rule)."""
    pi1 = controllers_of(t)["PI1"]
    assert pi1.Ti is not None
    formula = (0.5 * pi1.Kp / pi1.Ti) ** 2
    return abs(k["formation"]["J_small_semicircle_PI1_lam05"] / formula - 1) < 1e-2


def _pi1_diverges(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6.2 and its discussion: the PI1 run diverges, its error growing 'at a rate close to
    the real part sigma of its unstable pole pair' (between sigma/2 and 2 sigma)."""
    f = k["formation"]
    loop = fm.loop_transfer(plant().P, controllers_of(t)["PI1"])
    sigma = sigma_of(loop)
    return bool(f["case1_PI1_diverges"]) and sigma / 2 <= f["case1_PI1_growth_rate"] <= 2 * sigma


def _pi1_leaves_the_table(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6.2 discussion: 'its scheduled radius rises above the table (which grows) and falls
    below it (where the gains are held)'."""
    sim = case1_run(t, "PI1")
    grid = default_rho_grid(_rho_ref())
    return bool(
        sim.schedule_held and sim.rho_scheduled[0] < grid[0] < grid[-1] < sim.rho_scheduled[1]
    )


def _pi2_settles(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6.2 discussion: 'PI with Ti = 2: the error goes, with oscillations', to the residual
    its key entry treats as zero (3e-4), without holding the gains."""
    sim = case1_run(t, "PI2")
    return max(k["formation"]["case1_PI2_final_error"]) < 3e-4 and not sim.schedule_held


def _p_settles_on_the_table(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§6.2: P stops 'exactly at the stationary error -(I + Kp L)^-1 Z_ref' by 60 s (its
    slowest mode decays by e^-10 or more) and its largest command, at t = 0, keeps the
    scheduled radius on the gain table (no gains held, as printed)."""
    p = controllers_of(t)["P"]
    x0, zref = _case1(t)
    command = p.Kp * np.abs(zref[:, 0] - _ring() @ x0[:, 0]).max()  # radius channel, t = 0
    sigma = sigma_of(fm.loop_transfer(plant().P, p))
    return sigma * T_FINAL < -10 and _rho_ref() - command > default_rho_grid(_rho_ref())[0]


def _only_the_ring_of_three(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§8.2.3: 'of all rings only the smallest is stable with it' (PI1, N = 3 .. 40)."""
    g_star, kp = k["formation"]["g_star_PI1"], controllers_of(t)["PI1"].Kp
    stable = [n for n in range(3, 41) if np.max(fm.ring_eigenvalues(n)) * kp < g_star]
    return stable == [3]


def _pi2_derived_barely_unstable(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§8.1 discussion: on the derived model PI2 'has right-half-plane poles at the largest
    eigenvalue (barely: the largest real part printed above is close to zero)'; PID stays
    stable."""
    f = k["formation"]
    sigma = sigma_of(fm.loop_transfer(plant("stabiltest", "derived").P, controllers_of(t)["PI2"]))
    return (
        f["count_PI2_derived"] == [0, 0, 2]
        and 0 < sigma < 0.05
        and f["count_PID_derived"] == [0, 0, 0]
    )


def _pi2_tolerates_far_less_delay(t: dict[str, Any], k: dict[str, Any]) -> bool:
    """§8.3 discussion: 'the PI controller with Ti = 2 tolerates far less' delay than the
    PID (under half its smallest margin)."""
    loop = fm.loop_transfer(plant().P, controllers_of(t)["PI2"])
    pi2 = min(fm.delay_margin(loop, lam) for lam in LAMS)
    return pi2 < 0.5 * min(k["formation"]["delay_margin_PID"])


CLAIMS: dict[str, claims.Claim] = {
    "PI1 unstable at lambda = 2 only, N = [0, 0, 2]": _pi1_unstable_at_two_only,
    "P, PI2 and PID stable at every eigenvalue": _others_stable,
    "the thesis's four poles are two, counted per column": _four_poles_are_two,
    "J on the small semicircle is (lambda Kp / Ti)^2": _semicircle_formula,
    "the PI1 run diverges at a rate close to sigma": _pi1_diverges,
    "the PI1 run leaves the gain table both ways": _pi1_leaves_the_table,
    "the PI2 run settles below the 3e-4 residual": _pi2_settles,
    "P settles at -(I + Kp L)^-1 Z_ref, on the table": _p_settles_on_the_table,
    "of all rings only the ring of three is stable with PI1": _only_the_ring_of_three,
    "PI2 barely unstable on the derived model, PID stable": _pi2_derived_barely_unstable,
    "PI2 tolerates far less delay than the PID": _pi2_tolerates_far_less_delay,
}


#: The names of the claims that the data tables and their key break (``claims.failed_claims``).
failed_claims = functools.partial(claims.failed_claims, CLAIMS)
