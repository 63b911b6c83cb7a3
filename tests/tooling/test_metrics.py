"""tools/metrics.py counts every way a body check can be written (so none hides)."""

from __future__ import annotations

from pathlib import Path

from tools import metrics

SOURCE = '''
from dataclasses import dataclass
from . import _validate as v
from ._validate import positive, as_array, checked, Positive


def f(x, y):
    """Docstring lines do not count."""
    v.positive("x", x)
    y = positive("y", y)
    z = as_array(y)
    if z.size == 0:
        raise ValueError("y must not be empty")
    return z


@checked(m=Positive())
@dataclass
class C:
    m: float
'''


def test_every_form_of_body_check_is_counted(tmp_path: Path) -> None:
    (tmp_path / "mod.py").write_text(SOURCE)
    (fig,) = metrics.collect(tmp_path)
    # body: 6 lines (v.positive, y =, z =, if, raise, return); checks: 4 of them
    assert (fig.body, fig.checks) == (6, 4)
    assert fig.decl == 1  # the class's @checked line


def test_report_states_the_share_with_the_vocabulary(tmp_path: Path) -> None:
    (tmp_path / "mod.py").write_text(SOURCE)
    (tmp_path / "_rules.py").write_text("def g(x):\n    if x:\n        raise ValueError(x)\n")
    text = metrics.report(metrics.collect(tmp_path))
    assert "with them: 6 check lines of 8 body lines = 75.0%" in text
    assert "total" in text and "66.7%" in text


TABLES = """
from . import _validate as v

RULE = v.Positive()
FLOW = dict(U=v.Positive(), rho=v.Positive())
PLAIN = dict(a=1)


def f(x, U):
    x = RULE("x", x)
    U = FLOW["U"].check("U", U)
    y = FLOW["U"].coerce(U)
    z = PLAIN["a"]
    return x + y + z
"""


def test_a_rule_applied_in_a_body_is_a_check(tmp_path: Path) -> None:
    (tmp_path / "mod.py").write_text(TABLES)
    (fig,) = metrics.collect(tmp_path)
    assert (fig.body, fig.checks) == (5, 2)  # RULE(...) and .check(...); not coerce/PLAIN
