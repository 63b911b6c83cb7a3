"""Speed of the cable models (``python -m benchmarks cables``).

Target (issue 5): the lumped-mass model with 400 elements gives its lowest 10 modes in
under 1 s. Also timed: the same for the lateral string, the analytic calls, the forced
solution, and one frame of the notebook's explore cell (computation only).
"""

from __future__ import annotations

import math

from benchmarks.timing import median_time, report
from course_lib import cables as cb


def main() -> None:
    cable = cb.cable_properties(0.03, 100e9, 5000.0)
    L, M = 4000.0, 100.0

    def axial_400() -> object:
        K, Mm = cb.axial_lumped_model(L, cable, 400, M)
        return cb.lumped_frequencies(K, Mm, 10)

    def lateral_400() -> object:
        K, Mm = cb.lateral_lumped_model(L, cable, 400)
        return cb.lumped_frequencies(K, Mm, 10)

    report("axial lumped model, 400 elements, lowest 10 modes", median_time(axial_400), 1.0)
    report(
        "  the same with the dense generalized eigh (method='dense')",
        median_time(
            lambda: cb.lumped_frequencies(
                *cb.axial_lumped_model(L, cable, 400, M), 10, method="dense"
            )
        ),
        1.0,
    )
    report("lateral lumped model, 400 elements, lowest 10 modes", median_time(lateral_400), 1.0)
    report(
        "axial lumped model, 800 elements, lowest 10 modes",
        median_time(lambda: cb.lumped_frequencies(*cb.axial_lumped_model(L, cable, 800, M), 10)),
    )
    report(
        "forced lumped solution, 800 elements",
        median_time(
            lambda: cb.axial_lumped_forced_tension(cb.HeavingCable(cable, L, 1.4, 2.0, M), 800)
        ),
    )
    report(
        "analytic axial frequencies with end mass, 10 modes (root finder)",
        median_time(lambda: cb.axial_natural_frequencies(L, cable, M, 10), repeat=21),
    )
    report(
        "threshold depth (root finder in a root finder)",
        median_time(lambda: cb.axial_threshold_length(4.0, cable, M), repeat=21),
    )

    def explore_frame() -> None:
        import numpy as np

        s = np.linspace(0.0, L, 401)
        cb.dynamic_tension(s, cb.HeavingCable(cable, L, 2 * math.pi / 4.5, 2.0, M))
        cb.static_tension(s, cable)
        cb.axial_natural_frequencies(L, cable, M)

    report("explore cell computations, one frame", median_time(explore_frame, repeat=21), 0.05)


if __name__ == "__main__":
    main()
