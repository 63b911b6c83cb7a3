import control as ct
import numpy as np
import pytest

from course_lib import steering
from course_lib.plotting import LoopExplorer, loop_curves

A = np.array([[-0.90, -0.42], [-4.8, -2.3]])
B = np.array([-0.13, 1.4])


@pytest.mark.parametrize("kp", [0.05, 0.3, 1.5])
def test_explorer_numbers_satisfy_nyquist_criterion(kp):
    P = steering.heading_transfer_function(A, B)
    ex = LoopExplorer(P, lambda kp: steering.pid_controller(kp, 2.0, 6.0))
    d = ex.update(kp=kp)
    assert d["rhp_closed"] == d["encirclements"] + d["rhp_open"]
    np.testing.assert_allclose(
        np.sort_complex(d["poles"]),
        np.sort_complex(ct.feedback(P * steering.pid_controller(kp, 2, 6), 1).poles()),
    )
    png = ex.redraw(kp=kp)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_explorer_changes_its_picture():
    P = steering.heading_transfer_function(A, B)
    ex = LoopExplorer(P, lambda kp: steering.pid_controller(kp, 2.0, 6.0))
    assert ex.redraw(kp=0.5) != ex.redraw(kp=2.0)


def test_loop_curves_unstable_plant():
    P = ct.tf([1], [1, -1])  # one RHP pole
    d = loop_curves(P, ct.tf([3], [1]), np.logspace(-2, 2, 20), np.linspace(0, 5, 50),
                    np.logspace(-2, 2, 50))  # fmt: skip
    assert d["rhp_open"] == 1 and d["rhp_closed"] == 0 and d["encirclements"] == -1


def test_explorer_rejects_bad_controller():
    with pytest.raises(ValueError, match="controller"):
        LoopExplorer(ct.tf([1], [1, 1]), "not callable")


def _sector_ax():
    from matplotlib.figure import Figure

    return Figure().add_subplot()


@pytest.mark.parametrize("zeta_min", [1.5, -1.01, np.nan, "0.7", None])
def test_draw_sector_zeta_min_in_range(zeta_min):
    from course_lib.plotting import draw_sector

    with pytest.raises(ValueError, match=r"\bsector\b.*\bzeta_min\b"):
        draw_sector(_sector_ax(), (0.3, 0.5, zeta_min))


_P = ct.tf([1.0], [1.0, 1.0, 0.0])
_GOOD = dict(P=_P, C=ct.tf([3.0], [1.0]), gains=np.logspace(-2, 2, 5),
             t=np.linspace(0.0, 5.0, 20), omega=np.logspace(-2, 2, 20))  # fmt: skip


@pytest.mark.parametrize(
    "param, value",
    [
        ("P", "abc"), ("P", ct.tf([[[1.0], [1.0]]], [[[1.0, 1.0], [1.0, 2.0]]])),
        ("C", None), ("C", np.nan),
        ("gains", np.ones((2, 2))), ("gains", []), ("gains", [1.0, np.inf]),
        ("t", np.linspace(5.0, 0.0, 20)), ("t", [0.0, 1.0, 3.0]), ("t", [0.0]), ("t", None),
        ("omega", [-1.0, 1.0]), ("omega", [0.0, 1.0]), ("omega", [np.nan]), ("omega", "abc"),
    ],
)  # fmt: skip
def test_loop_curves_names_the_bad_argument(param, value):
    with pytest.raises(ValueError, match=rf"(?<![A-Za-z0-9_]){param}(?![A-Za-z0-9_])"):
        loop_curves(**{**_GOOD, param: value})


def test_loop_curves_accepts_state_space_and_a_static_gain():
    tf_d = loop_curves(**_GOOD)
    ss_d = loop_curves(**{**_GOOD, "P": ct.ss(_P), "C": 3.0})
    assert ss_d["rhp_closed"] == tf_d["rhp_closed"] == 0
    np.testing.assert_allclose(ss_d["nyquist"], tf_d["nyquist"], rtol=1e-10)


@pytest.mark.parametrize(
    "param, value",
    [
        ("P", None), ("P", "abc"),
        ("gain_range", (0.0, 1.0)), ("gain_range", (10.0, 1.0)), ("gain_range", (1.0,)),
        ("gain_range", (np.inf, 1.0)),
        ("omega", (-1.0, 1.0)), ("omega", "ab"), ("omega", None),
    ],
)  # fmt: skip
def test_explorer_names_the_bad_argument(param, value):
    kwargs = dict(P=_P, controller=lambda kp: steering.pid_controller(kp, 2.0, 6.0))
    with pytest.raises(ValueError, match=rf"(?<![A-Za-z0-9_]){param}(?![A-Za-z0-9_])"):
        LoopExplorer(**{**kwargs, param: value})


def test_explorer_labels_every_axis_with_its_unit():
    ex = LoopExplorer(_P, lambda kp: steering.pid_controller(kp, 2.0, 6.0))
    rl, st, ny = ex.ax_rl, ex.ax_st, ex.ax_ny
    assert (rl.get_xlabel(), rl.get_ylabel()) == ("Re s (1/s)", "Im s (1/s)")
    assert (st.get_xlabel(), st.get_ylabel()) == ("time t (s)", "output / reference (–)")
    assert (ny.get_xlabel(), ny.get_ylabel()) == ("Re L (–)", "Im L (–)")
    nd = LoopExplorer(
        _P, lambda kp: steering.pid_controller(kp, 2.0, 6.0), time_unit="nondimensional"
    )
    assert nd.ax_rl.get_xlabel() == "Re s (nondimensional)"
    assert nd.ax_st.get_xlabel() == "time t (nondimensional)"
    with pytest.raises(ValueError, match="time_unit"):
        LoopExplorer(_P, lambda kp: steering.pid_controller(kp, 2.0, 6.0), time_unit=1.0)
