"""Metamorphic property tests of the determinant Nyquist test (issue 23).

One plant, given by its zeros, poles and gain, is handed to :func:`det_nyquist` as a
``TransferFunction``, its companion realisation, a real modal realisation, a balanced
realisation (Gramian square-root balancing of its stable and antistable parts), the modal
one in random well-conditioned coordinates, and the modal one time-scaled (s -> a s, the
gain lambda unchanged). Every well-posed case must give one verdict in all of them, equal
to the closed-loop roots computed from the zeros, poles and gain (independent of every
realisation: np.roots polished by Newton steps in 40 digits) and, for a real lambda, to
python-control's ``nyquist_response(...).count`` where that count is on its own ground
(no axis pole, no sharp resonance). How often ``eig(scaled_closed_loop(...))`` of a
realisation itself misses those roots is recorded as a hypothesis event (the modal form
of a high-gain loop does; det_nyquist then takes its poles from the pencil). A case whose
closed-loop roots sit on the imaginary axis to within rounding is ill-posed: there the
function may say "not stable" (with its warning), never "stable" while a root is in the
right half plane. A loop with 1 + lam G(inf) = 0 (an all-pass Pade delay of gain -1/lam)
is not well posed: it has no closed loop to judge, and every realisation must refuse it
with a ValueError.

Plants: up to order 20, Pade delays of order 1-10, resonances with damping down to 1e-4,
up to two integrators, gains over twelve decades; lambda on the unit circle (complex) or
+-1. Draws are derandomised and bounded so that the file runs in seconds.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import control as ct
import mpmath as mp
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

from course_lib import nyquist as ny

SETTINGS = dict(
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
CLEAR = 1e-5
"""A closed-loop root is clear of the axis when |Re z| > CLEAR |z| + 1e-10 rho, rho the
largest open-loop pole magnitude: far beyond rounding in every realisation."""


def _note(what: str) -> None:
    """A hypothesis event (statistics), when called inside a hypothesis test."""
    if currently_in_test_context():
        event(what)


def _finite(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def _log_uniform(lo_exp: float, hi_exp: float) -> st.SearchStrategy[float]:
    return _finite(lo_exp, hi_exp).map(lambda e: float(10.0**e))


@dataclass(frozen=True)
class Plant:
    """G(s) = gain prod(s - z) / prod(s - p): zeros, poles (each complex pole with its
    conjugate), the gain, and the number of integrators among the poles (at most 2)."""

    zeros: np.ndarray
    poles: np.ndarray
    gain: float
    integrators: int

    @property
    def order(self) -> int:
        return self.poles.size

    def tf(self) -> ct.TransferFunction:
        num = self.gain * np.real(np.poly(self.zeros)) if self.zeros.size else [self.gain]
        return ct.tf(num, np.real(np.poly(self.poles)))

    def modal(self) -> tuple[np.ndarray, ...]:
        """Real block-diagonal (A, B, C, D) from the partial fractions (Jordan block for a
        double integrator)."""
        blocks, bs, cs = [], [], []
        rest = self.poles[self.poles != 0]
        if self.integrators:  # the Laurent coefficients at s = 0
            r_top = self._value_times(0.0, self.integrators)
            if self.integrators == 1:
                blocks.append(np.zeros((1, 1)))
                bs.append(np.ones((1, 1)))
                cs.append(np.array([[r_top]]))
            else:
                r_low = r_top * (np.sum(-1.0 / self.zeros) + np.sum(1.0 / rest))
                blocks.append(np.array([[0.0, 1.0], [0.0, 0.0]]))
                bs.append(np.array([[0.0], [1.0]]))
                cs.append(np.array([[r_top, r_low]]))
        for p in rest[rest.imag >= 0]:
            r = self._value_times(p, 1)
            if p.imag == 0:
                blocks.append(np.array([[p.real]]))
                bs.append(np.ones((1, 1)))
                cs.append(np.array([[r.real]]))
            else:  # r/(s-p) + conj: C = [-2 Im r, 2 Re r] with B = [0, 1]^T
                blocks.append(np.array([[p.real, p.imag], [-p.imag, p.real]]))
                bs.append(np.array([[0.0], [1.0]]))
                cs.append(np.array([[-2.0 * r.imag, 2.0 * r.real]]))
        d = self.gain if self.zeros.size == self.poles.size else 0.0
        return sla.block_diag(*blocks), np.vstack(bs), np.hstack(cs), np.array([[d]])

    def _value_times(self, p: complex, k: int) -> complex:
        """lim (s - p)^k G(s) at s = p (the residue for k = 1 at a simple pole)."""
        others = np.delete(self.poles, np.flatnonzero(self.poles == p)[:k])
        return complex(self.gain * np.prod(p - self.zeros) / np.prod(p - others))


@st.composite
def plants(draw: st.DrawFn) -> Plant:
    """Real poles in either half plane, lightly damped resonances (damping 1e-4 .. 0.7, some
    unstable), up to two integrators, real zeros, a Pade delay of order 0-10; order <= 20;
    gain 1e-6 .. 1e6 of either sign."""
    n_real = draw(st.integers(0, 3))
    n_res = draw(st.integers(0, 3))
    n_int = draw(st.integers(0, 2))
    pade = draw(st.integers(0, 10))
    real = [draw(st.one_of(_finite(-5.0, -0.05), _finite(0.05, 3.0))) for _ in range(n_real)]
    real = [p * (1.0 + 0.1 * k) for k, p in enumerate(real)]  # distinct: simple poles
    poles: list[complex] = [complex(p) for p in real] + [0j] * n_int
    for k in range(n_res):
        wn = draw(_log_uniform(-1.0, 1.0)) * (1.0 + 0.1 * k)  # distinct: simple poles
        zeta = draw(_log_uniform(-4.0, np.log10(0.7))) * draw(st.sampled_from([1.0, 1.0, -1.0]))
        p = complex(-zeta * wn, wn * np.sqrt(1 - zeta**2))
        poles += [p, p.conjugate()]
    if not poles and not pade:
        poles = [complex(-1.0)]
    n_zero = draw(st.integers(0, max(0, len(poles) - 1)))
    zeros = [complex(draw(_finite(-4.0, 4.0))) for _ in range(n_zero)]
    zeros = [z if abs(z) > 0.05 else z + 0.1 for z in zeros]
    gain = draw(_log_uniform(-6.0, 6.0)) * draw(st.sampled_from([1.0, -1.0]))
    if pade:
        num, den = ct.pade(draw(_log_uniform(-2.0, 0.0)), pade)
        zeros += list(np.roots(num))
        poles += list(np.roots(den))
        gain *= num[0] / den[0]
    return Plant(np.array(zeros, complex), np.array(poles, complex), gain, n_int)


def _antistable_balanced(a, b, c):
    """Square-root balancing of a block whose poles all lie in one open half plane (an
    antistable block is balanced through its time reversal); None if ill-conditioned."""
    sign = 1.0 if np.max(np.linalg.eigvals(a).real) < 0 else -1.0
    try:
        wc = sla.solve_continuous_lyapunov(sign * a, -b @ b.T)
        wo = sla.solve_continuous_lyapunov(sign * a.T, -c.T @ c)
        lc = np.linalg.cholesky(0.5 * (wc + wc.T))
        lo = np.linalg.cholesky(0.5 * (wo + wo.T))
    except np.linalg.LinAlgError:
        return None
    u, sv, vt = np.linalg.svd(lo.T @ lc)
    if sv[-1] < 1e-9 * sv[0]:
        return None
    t = lc @ vt.T / np.sqrt(sv)
    ti = (u / np.sqrt(sv)).T @ lo.T
    return ti @ a @ t, ti @ b, c @ t


def _balanced(modal: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...] | None:
    """The modal realisation with its stable and its antistable modes balanced (the axis
    modes, integrators, kept): a realisation with well-conditioned Gramians."""
    a, b, c, d = modal
    blocks = _diagonal_blocks(a)
    parts = {"stable": [], "anti": [], "axis": []}
    for sl in blocks:
        re = a[sl, sl][0, 0]
        key = "axis" if re == 0 else "stable" if re < 0 else "anti"
        parts[key].append(sl)
    out_a, out_b, out_c = [], [], []
    for key, sls in parts.items():
        if not sls:
            continue
        idx = np.concatenate([np.arange(s.start, s.stop) for s in sls])
        ab, bb, cb = a[np.ix_(idx, idx)], b[idx], c[:, idx]
        if key != "axis":
            got = _antistable_balanced(ab, bb, cb)
            if got is None:
                return None
            ab, bb, cb = got
        out_a.append(ab)
        out_b.append(bb)
        out_c.append(cb)
    return sla.block_diag(*out_a), np.vstack(out_b), np.hstack(out_c), d


def _diagonal_blocks(a: np.ndarray) -> list[slice]:
    """The diagonal blocks of a block-diagonal matrix (1x1 and 2x2)."""
    out, i, n = [], 0, a.shape[0]
    while i < n:
        size = 2 if i + 1 < n and (a[i + 1, i] != 0 or a[i, i + 1] != 0) else 1
        out.append(slice(i, i + size))
        i += size
    return out


def _similar(modal: tuple[np.ndarray, ...], seed: int) -> tuple[np.ndarray, ...]:
    """The modal realisation in random coordinates T (condition number below 100)."""
    a, b, c, d = modal
    n = a.shape[0]
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    t = q @ np.diag(10.0 ** rng.uniform(-1.0, 1.0, n))
    ti = np.linalg.inv(t)
    return ti @ a @ t, ti @ b, c @ t, d


def _time_scaled(modal: tuple[np.ndarray, ...], factor: float) -> tuple[np.ndarray, ...]:
    """G(s / factor): every pole times ``factor``, the same verdict for the same lambda."""
    a, b, c, d = modal
    return factor * a, factor * b, c, d


def _mp_poly(roots: np.ndarray) -> list:
    """Coefficients of prod(s - r), highest power first, in mpmath (no rounding)."""
    out = [mp.mpc(1)]
    for r in roots:
        r = mp.mpc(complex(r))
        out = [out[0]] + [out[i] - r * out[i - 1] for i in range(1, len(out))] + [-r * out[-1]]
    return out


def _true_roots(plant: Plant, lam: complex) -> np.ndarray:
    """Closed-loop roots of 1 + lam G = 0 from the zeros, poles and gain (independent of
    every realisation): np.roots of the double-precision polynomial, polished by Newton
    steps on the exact polynomial den + lam gain num in 40-digit arithmetic."""
    with mp.workdps(40):
        den = _mp_poly(plant.poles)
        num = [mp.mpc(plant.gain) * x for x in _mp_poly(plant.zeros)]
        lam_mp = mp.mpc(complex(lam))
        char = list(den)
        for k, x in enumerate(num):
            char[len(den) - len(num) + k] += lam_mp * x
        start = np.roots(np.array([complex(x) for x in char]))
        out = []
        for r in start:
            x = mp.mpc(complex(r))
            for _ in range(12):
                f, df = mp.polyval(char, x, derivative=True)
                if df == 0:
                    break
                step = f / df
                x -= step
                if abs(step) <= mp.mpf(10) ** -30 * (1 + abs(x)):
                    break
            out.append(complex(x))
    return np.array(out)


def _judge(res: ny.DetNyquistResult, roots: np.ndarray, rho: float) -> tuple | None:
    """The verdict, checked against the closed-loop roots: the tuple (count, P, Z,
    stable) of a well-posed case, None for an ill-posed one (a root near the axis)."""
    clear = np.abs(roots.real) > CLEAR * np.abs(roots) + 1e-10 * rho
    if not clear.all():
        # ill-posed: "stable" only if every root is in the left half plane
        assert not res.stable or np.all(roots.real < 0)
        return None
    z = int(np.sum(roots.real > 0))
    assert (res.closed_loop_rhp, res.eig_rhp, res.stable) == (z, z, z == 0)
    assert res.agrees and not res.on_axis
    return res.count, res.open_loop_rhp, res.closed_loop_rhp, res.stable


def _verdicts(plant: Plant, lam: complex, seed: int, factor: float) -> dict[str, tuple | None]:
    """The verdict of each realisation of ``plant`` (None where ill-posed)."""
    modal = plant.modal()
    rho = float(np.max(np.abs(plant.poles)))
    tf = plant.tf()
    systems: dict[str, object] = {
        "tf": tf,
        "companion": ct.ss(tf),
        "modal": modal,
        "similar": _similar(modal, seed),
    }
    bal = _balanced(modal)
    if bal is not None:
        systems["balanced"] = bal
    scaled = _time_scaled(modal, factor)
    d = plant.gain if plant.zeros.size == plant.poles.size else 0.0
    if abs(1.0 + lam * d) < 1e-12:  # the loop is not well posed: no closed loop to judge
        _note("not well posed: refused")
        for sys in [*systems.values(), scaled]:
            with pytest.raises(ValueError, match="not well posed"):
                ny.det_nyquist(sys, lam)
        return dict.fromkeys([*systems, "time-scaled"])
    truth = _true_roots(plant, lam)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ny.NyquistAccuracyWarning)
        for name, sys in systems.items():
            out[name] = _judge(ny.det_nyquist(sys, lam), truth, rho)
            own = np.linalg.eigvals(np.atleast_2d(ny.scaled_closed_loop(sys, lam)))
            _note(f"{name}: eig(scaled_closed_loop) off the roots by > 1e-6: "
                  f"{_mismatch(own, truth) > 1e-6 * (1 + rho)}")  # fmt: skip
        out["time-scaled"] = _judge(ny.det_nyquist(scaled, lam), factor * truth, factor * rho)
    return out


def _mismatch(got: np.ndarray, want: np.ndarray) -> float:
    """Largest distance from a wanted root to the nearest got one."""
    return float(np.max(np.min(np.abs(want[:, None] - got[None, :]), axis=1), initial=0.0))


def _same(verdicts: dict[str, tuple | None]) -> tuple | None:
    """The common verdict of the well-posed realisations (they must all agree)."""
    posed = {k: v for k, v in verdicts.items() if v is not None}
    _note(f"well-posed realisations: {len(posed)} of {len(verdicts)}")
    assert len(set(posed.values())) <= 1, posed
    return next(iter(posed.values()), None)


def _all_pass_pade() -> Plant:
    """-e^{-s} to fifth order (Pade): G(inf) = -1, so 1 + G is not well posed (found by a
    random-seed hunt, seed 3)."""
    num, den = ct.pade(1.0, 5)
    return Plant(
        np.roots(num).astype(complex), np.roots(den).astype(complex), 1.0 * num[0] / den[0], 0
    )


@settings(max_examples=25, **SETTINGS)
@given(
    plant=plants(),
    sign=st.sampled_from([1.0, -1.0]),
    seed=st.integers(0, 2**31 - 1),
    factor=_log_uniform(-6.0, 6.0),
)
@example(plant=_all_pass_pade(), sign=1.0, seed=2, factor=1.0)
def test_real_gain_same_verdict_in_every_realisation_and_python_control(
    plant, sign, seed, factor
) -> None:
    verdict = _same(_verdicts(plant, sign, seed, factor))
    if verdict is None:
        return
    count, p_rhp, z, _ = verdict
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pc = ct.nyquist_response(sign * plant.tf(), omega_num=4000).count
    event(f"python-control agrees: {pc == count}, Z = {z}, P = {p_rhp}")
    if plant.integrators == 0 and np.min(np.abs(plant.poles.real)) > 1e-2 * np.min(
        np.abs(plant.poles)
    ):
        assert pc == count  # python-control on its own ground: no axis pole, no sharp peak


@settings(max_examples=20, **SETTINGS)
@given(
    plant=plants(),
    angle=_finite(0.0, 2 * np.pi),
    seed=st.integers(0, 2**31 - 1),
    factor=_log_uniform(-6.0, 6.0),
)
@example(plant=_all_pass_pade(), angle=0.0, seed=2, factor=1.0)
def test_complex_gain_on_the_unit_circle_same_verdict_in_every_realisation(
    plant, angle, seed, factor
) -> None:
    _same(_verdicts(plant, complex(np.cos(angle), np.sin(angle)), seed, factor))


def test_closed_loop_pole_exactly_on_the_axis_is_said_to_be_ill_posed() -> None:
    """8 / (s + 1)^3 closes with poles at +-j sqrt(3) exactly (s^3 + 3 s^2 + 3 s + 9 =
    (s + 3)(s^2 + 3)): a warning naming it, never "stable", in every realisation; and the
    same at 1/1000 of the time scale."""
    plant = Plant(np.zeros(0, complex), -np.ones(3, complex), 1.0, 0)
    tf = ct.tf([1.0], [1.0, 3.0, 3.0, 1.0])
    for sys in (tf, ct.ss(tf), _time_scaled(ny.state_space_matrices(tf), 1e-3)):
        with pytest.warns(ny.NyquistAccuracyWarning, match="imaginary axis"):
            res = ny.det_nyquist(sys, 8.0)
        assert res.on_axis and not res.stable
    assert np.min(np.abs(_true_roots(plant, 8.0).real)) < 1e-12


@pytest.mark.parametrize("order", [2, 6, 10])
def test_pade_orders_same_verdicts_as_modal(order: int) -> None:
    """A lag behind a Pade delay, gains across the stability boundary: the transfer
    function and its modal form agree with each other and with the roots."""
    num, den = ct.pade(0.5, order)
    plant = Plant(np.roots(num).astype(complex), np.concatenate([[-1.0 + 0j], np.roots(den)]),
                  float(num[0] / den[0]), 0)  # fmt: skip
    for gain in (0.3, 1.5, 3.0, 30.0):
        got = _verdicts(Plant(plant.zeros, plant.poles, gain * plant.gain, 0), 1.0, 1, 1e3)
        assert None not in got.values() and len(set(got.values())) == 1, got
