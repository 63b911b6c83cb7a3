"""Property tests (hypothesis) of the second-order formulas of course_lib.dynamics.

Coefficients A, B, C over twelve decades and of either sign, against mpmath in 50 digits:

* ``second_order_roots``: each root within its own condition number times a few eps of
  the exact root (so a stiff equation, B^2 >> 4 A C, keeps its small root);
* ``second_order_free``: the closed form against the exact modal solution
  ``c1 e^{r1 t} + c2 e^{r2 t}``, to 1e-9 of the size of the two modal terms (their
  cancellation is the problem's own conditioning), wherever the solution is finite;
* the roll poles with fin feedback (``submarine``) and the yaw-rate factors of a
  two-state ship (``steering``), the course's other quadratics, likewise.

Draws are derandomised so that every run sees the same examples.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from course_lib import dynamics as dyn
from course_lib import steering, submarine

SETTINGS = dict(
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
EPS = np.finfo(float).eps


def _signed_log(lo: float, hi: float) -> st.SearchStrategy[float]:
    """+-10^e, e uniform in [lo, hi]."""
    return st.builds(
        lambda e, s: s * 10.0**e,
        st.floats(lo, hi, allow_nan=False),
        st.sampled_from([1.0, -1.0]),
    )


def _exact_roots(a: float, b: float, c: float) -> list:
    with mp.workdps(50):
        return mp.polyroots([mp.mpf(a), mp.mpf(b), mp.mpf(c)], maxsteps=200, extraprec=200)


@settings(max_examples=60, **SETTINGS)
@given(a=_signed_log(-3.0, 3.0), b=_signed_log(-6.0, 8.0), c=_signed_log(-6.0, 8.0))
@example(a=1.0, b=1e8, c=1.0)  # stiff: the small root -1e-8 (the plain formula: -7.45e-9)
def test_roots_are_accurate_to_their_condition_number(a, b, c) -> None:
    got = dyn.second_order_roots(a, b, c)
    with mp.workdps(50):
        exact = _exact_roots(a, b, c)
        for r in exact:
            # relative condition number of the root: sum |c_k| |r|^k / (|r| |p'(r)|)
            dp = abs(2 * a * r + b)
            assume(dp > 0)
            kappa = (abs(a) * abs(r) ** 2 + abs(b) * abs(r) + abs(c)) / (abs(r) * dp)
            err = min(abs(mp.mpc(complex(g)) - r) for g in got) / abs(r)
            assert float(err) <= 8 * EPS * (1.0 + float(kappa)), (complex(r), got)


def _exact_free(a: float, b: float, c: float, x0: float, v0: float, t: float):
    """x(t) from the exact roots and the size of its two modal terms, in 50 digits (None
    for a double root, where the modal form does not apply)."""
    with mp.workdps(50):
        r1, r2 = _exact_roots(a, b, c)
        if abs(r1 - r2) < mp.mpf(10) ** -30 * (abs(r1) + abs(r2)):
            return None
        c1 = (mp.mpf(v0) - r2 * x0) / (r1 - r2)
        c2 = (r1 * x0 - mp.mpf(v0)) / (r1 - r2)
        e1, e2 = c1 * mp.exp(r1 * t), c2 * mp.exp(r2 * t)
        return mp.re(e1 + e2), abs(e1) + abs(e2)


@settings(max_examples=60, **SETTINGS)
@given(
    a=_signed_log(-3.0, 3.0),
    b=_signed_log(-6.0, 8.0),
    c=_signed_log(-6.0, 8.0),
    x0=st.floats(-2.0, 2.0),
    v0=st.floats(-2.0, 2.0),
    tau=st.floats(0.0, 5.0),
)
@example(a=1.0, b=2000.0, c=1999.0, x0=1.0, v0=0.0, tau=1.0)  # was nan: 0 x inf at t = 1
# stiff and unstable (roots 12228.1 and -8.18e-5): x0 cosh + (v0 - alpha x0) sinh / beta
# cancelled to 5.8e-9 relative (hunt, seed 8)
@example(a=-1.0000000002302585, b=12228.108461740667, c=1.0, x0=-1.1386117641931317e-154,
         v0=4.7836762437277135e-259, tau=3.5336087132990446e-06)  # fmt: skip
def test_free_response_equals_the_exact_modal_solution(a, b, c, x0, v0, tau) -> None:
    roots = dyn.second_order_roots(a, b, c)
    slow = float(np.min(np.abs(roots)))
    assume(slow > 0)
    t = tau / slow  # up to five time constants of the slowest mode
    assume(float(np.max(roots.real)) * t < 600.0)  # the solution itself is finite
    want = _exact_free(a, b, c, x0, v0, t)
    assume(want is not None)
    value, size = want
    got = dyn.second_order_free(np.array([t]), a, b, c, x0, v0)[0]
    assert np.isfinite(got)
    # argument error of exp(r t): eps |r t| relative, |r t| up to |fast / slow| x tau
    tol = 1e-9 + 4 * EPS * float(np.max(np.abs(roots))) * t
    assert abs(got - float(value)) <= tol * float(size) + 1e-300, (got, float(value))


@settings(max_examples=30, **SETTINGS)
@given(
    inertia=_signed_log(-2.0, 3.0).map(abs),
    damping=_signed_log(-3.0, 5.0).map(abs),
    c=_signed_log(-6.0, 6.0),
)
@example(inertia=1.0, damping=1e4, c=1e-3)  # the small root -1e-7 (plain formula: -9.99999e-8)
def test_roll_poles_and_rate_factors_keep_the_small_root(inertia, damping, c) -> None:
    """The other two quadratics of the course (roll with fin feedback, the yaw-rate
    factors of a two-state ship) go through second_order_roots: each root to a few eps
    times its condition number of the exact one."""
    roll = submarine.roll_closed_loop_poles(0.0, inertia, damping, c, 1.0)
    # a two-state ship with the eigenvalues of the roll equation: companion form
    a = np.array([[0.0, 1.0], [-c / inertia, -damping / inertia]])
    f = steering.rate_transfer_factors(a, np.array([0.0, 1.0]), np.array([1.0, 1.0]))
    rate = -np.array([f.p1, f.p2], dtype=complex)
    with mp.workdps(50):
        for r in _exact_roots(inertia, damping, c):
            dp = abs(2 * inertia * r + damping)
            assume(dp > 0 and abs(r) > 0)
            kappa = float((inertia * abs(r) ** 2 + damping * abs(r) + abs(c)) / (abs(r) * dp))
            for got in (roll, rate):
                err = min(abs(mp.mpc(complex(g)) - r) for g in got) / abs(r)
                # the companion entries c / inertia, damping / inertia: one more rounding
                assert float(err) <= 16 * EPS * (1.0 + kappa), (complex(r), got)
