"""The LQR gain's refusal of a tiny R is decided by the accuracy of the Riccati solution
(its relative residual), not by whether the solver happens to fail (issue 23)."""

from __future__ import annotations

import re

import control
import numpy as np
import pytest

from course_lib import kelly, lqg

A = np.array([[0.0, 1.0], [-2.0, -3.0]])
B = np.array([[0.0], [1.0]])
Q = np.diag([1.0, 0.0])


def _closed_form(r: float) -> np.ndarray:
    """(2 + k1)^2 = 4 + 1/R, (3 + k2)^2 = 5 + 2 (2 + k1) (the return difference)."""
    k1 = np.sqrt(4.0 + 1.0 / r) - 2.0
    return np.array([[k1, np.sqrt(5.0 + 2.0 * (2.0 + k1)) - 3.0]])


@pytest.mark.parametrize("r", [1e-13, 3e-14, 1e-14, 3e-15, 1e-15, 1e-16])
def test_a_tiny_r_is_refused_naming_r_and_the_allowed_range(r: float) -> None:
    # between 1e-13 and 1e-15 the solver fails for some R and returns for others (1e-14:
    # a residual of 3e-7); the refusal is the same either way
    for design in (kelly.lqr_gain, lqg.lqr_gain):
        with pytest.raises(ValueError, match=r"(?<![A-Za-z])R is too small") as err:
            design(A, B, Q, r)
        message = str(err.value)
        assert f"smallest eigenvalue {r:.3g})" in message
        found = re.search(r"R with smallest eigenvalue >= (\S+) is solved to it", message)
        assert found is not None, message
        bound = float(found.group(1))  # the allowed range it names: R >= bound works
        assert r < bound <= 1e-10
        np.testing.assert_allclose(design(A, B, Q, bound), _closed_form(bound), rtol=1e-6)


def test_the_smallest_allowed_r_is_accurate() -> None:
    K = lqg.lqr_gain(A, B, Q, 1e-12)
    np.testing.assert_allclose(K, _closed_form(1e-12), rtol=1e-7)


def test_an_inaccurate_solution_is_refused_even_when_the_solver_returns(monkeypatch) -> None:
    """A solver that returns a stabilising but wrong X (1e-6 off): refused by the residual."""
    true_lqr = control.lqr

    def sloppy(*args):
        k, x, e = true_lqr(*args)
        return k, x * (1 + 1e-6), e

    monkeypatch.setattr(lqg.control, "lqr", sloppy)
    with pytest.raises(ValueError, match=r"relative residual is \d\.\de-0[67], above the 3e-08"):
        lqg.lqr_gain(A, B, Q, 1e-2)
    monkeypatch.setattr(lqg.control, "lqr", true_lqr)
    K = lqg.lqr_gain(A, B, Q, 1e-2)
    np.testing.assert_allclose(K, _closed_form(1e-2), rtol=1e-10)
    assert lqg._riccati_residual(A, B, Q, np.array([[1e-2]]), control.lqr(A, B, Q, 1e-2)[1]) < 1e-14
