"""course_lib: the helper package behind the marine-vehicle control workbook.

Modules are named for the course's ideas:

* :mod:`course_lib.answers`      - the answer key, ``verify`` and ``check``
* :mod:`course_lib.notebook`     - ``setup()`` for stable output, handout sliders, plot axes
* :mod:`course_lib.data`         - the source data in ``data/*.toml``
* :mod:`course_lib.constants`    - physical constants shared by every module (g, densities)
* :mod:`course_lib.dynamics`     - imbalance, dead reckoning, weather vane, 2nd-order systems
* :mod:`course_lib.navigation`   - roll and pitch from an accelerometer's gravity reading
* :mod:`course_lib.hydro`        - hydrodynamic coefficients (every name of the four below):
* :mod:`course_lib.hydro_profiles` - bodies of revolution (``AxisymmetricProfile``)
* :mod:`course_lib.hydro_slender`  - slender-body (strip) theory heave/pitch derivatives
* :mod:`course_lib.hydro_spheroid` - exact spheroid added mass (Lamb) and the Munk moment
* :mod:`course_lib.hydro_lifting`  - lift slopes, fins, sails, Jorgensen and Hoerner formulas
* :mod:`course_lib.submarine`    - pitch/heave (DSRV) and roll models
* :mod:`course_lib.cables`       - towing-cable statics, axial and lateral modes, strumming
* :mod:`course_lib.cables_lumped` - lumped-mass cable models, the numerical check of cables
* :mod:`course_lib.cables_properties` - the cable and its load case (both of the above use it)
* :mod:`course_lib.steering`     - ship sway/yaw models, heading autopilots, spiral curves
* :mod:`course_lib.pid`          - the one PID controller type (``.tf()``, ``.ss()``)
* :mod:`course_lib.pendulum`     - the inverted pendulum on a cart
* :mod:`course_lib.poles`        - pole regions: the slow poles and the design sector
* :mod:`course_lib.lqg`          - LQR/Kalman checks, LQG compensator, loop transfer recovery
* :mod:`course_lib.kelly`        - the Kelly vehicle of the Caltech testbed (formation thesis)
* :mod:`course_lib.formation`    - vehicle formations (every name of the three below):
* :mod:`course_lib.graphs`       - sensing graphs: Laplacians, eigenvalues, target shapes
* :mod:`course_lib.formation_stability` - the per-eigenvalue stability test, margins
* :mod:`course_lib.formation_sim` - simulation of N vehicles in formation
* :mod:`course_lib.nyquist`      - MIMO determinant Nyquist (winding numbers, indented contours)
* :mod:`course_lib.nyquist_poles` - its poles, error bounds and axis tests (any realisation)
* :mod:`course_lib.plotting`     - plotting helpers and the fast loop explorer
* :mod:`course_lib._validate`    - the declared argument checks (``checked`` and its rules)
* :mod:`course_lib._checks`      - their building blocks (scalar and array checks)

Examples
--------
>>> import course_lib
>>> callable(course_lib.verify) and callable(course_lib.setup)
True
"""

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .answers import AnswerMismatch, check, expected, verify
    from .data import load_data
    from .notebook import setup

# imported on first use (PEP 562): ``import course_lib.grader.state`` (a no-change
# ``make autograde``) then costs no numpy or matplotlib import
_LAZY = {
    "AnswerMismatch": "answers",
    "check": "answers",
    "expected": "answers",
    "verify": "answers",
    "load_data": "data",
    "setup": "notebook",
}


def __getattr__(name: str):
    """The six names above, and any submodule (``course_lib.answers.verify_method`` after
    a bare ``import course_lib``, as the notebooks write it), imported on first use."""
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    if not name.startswith("__"):
        try:
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise  # the submodule exists and failed to import: say why
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["AnswerMismatch", "check", "expected", "verify", "setup", "load_data"]
__version__ = "0.1.0"
