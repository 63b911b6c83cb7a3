"""Small notebooks for the handout tests, written the way CONTRIBUTING's "Handout
conventions" say (title ``# NN · Title``, bold lead, ``## N. Title (P..)`` sections,
LaTeX math, a ``handout_slider`` figure), plus one written the old way (no lead, no
problem numbers, no slider) that the tools must still handle.

They are built here rather than stored as ``.ipynb`` files, so that nbval does not collect
them and they never go stale.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from tools.nbtools import KERNELSPEC, LANGUAGE_INFO

LEAD = (
    "# 91 · A first-order lag under proportional control\n\n"
    "**Problems P90 and P91.** A fixture for the handout tools: a lag, its step response "
    "under a proportional gain, and the gain's margin. Nothing here is course material."
)

MATH = r"""## 1. The lag and its step response (P90)

**P90.1** The plant is $G(s) = K/(\tau s + 1)$ with $K = 2$ and a price of \$5; the code
name `$not_math$` is not math. The loop closed by $u = k_p (r - y)$ reads

$$
\begin{aligned}
\tau \dot y &= -y + K u \\
u &= k_p (r - y)
\end{aligned}
$$

in state space with $x = [y, \dot y]^T$,
$$A = \begin{bmatrix} 0 & 1 \\ -k_p K/\tau & -1/\tau \end{bmatrix},$$
and the sign function is
$$\operatorname{sgn} x = \begin{cases} 1 & x > 0 \\ -1 & x < 0 \end{cases}.$$

\begin{equation}
y(\infty) = \frac{k_p K}{1 + k_p K} \label{eq:final}
\end{equation}

The final value \eqref{eq:final} is below one for every gain (section 2 has the margin;
[the old notebook](92_old_style.ipynb) has none, nor has notebook 92).
"""

SETUP = """import matplotlib.pyplot as plt
import numpy as np

import course_lib
from course_lib.notebook import handout_slider

rng = course_lib.setup()"""

SLIDER = """def draw(kp, K=2.0, tau=1.0):
    t = np.linspace(0, 5, 200)
    a = (1 + kp * K) / tau
    y = kp * K / (1 + kp * K) * (1 - np.exp(-a * t))
    fig, ax = plt.subplots(figsize=(4, 2.5))
    ax.plot(t, y)
    ax.set_ylim(0, 1)
    ax.set_title(f"kp = {kp:.3g}")
    return fig


handout_slider(draw, "kp", np.linspace(0.5, 5.0, 20), 2.0)
print(f"final value at kp = 2: {2 * 2 / (1 + 2 * 2):.4f}")"""

MARGIN = """## 2. The gain's margin (P91)

**P91.1** With a delay $e^{-s T}$ the loop has a finite gain margin $g_m$.

**P91.2** Where does $|L(i\\omega)| = 1$?"""

LATEX_OUT = """from IPython.display import Math, display

display(Math(r"L(s) = \\frac{k_p K}{\\tau s + 1} e^{-sT}"))"""

DISCUSSION = """## Discussion

The margin $g_m = 1/|L(i\\omega_{180})|$ falls as $T$ grows."""


def _nb(cells) -> nbformat.NotebookNode:
    nb = new_notebook(cells=cells)
    nb.metadata = nbformat.from_dict({"kernelspec": KERNELSPEC, "language_info": LANGUAGE_INFO})
    return nb


CAPTION = "The step response $y(t)$ under the gain $k_p$ (the slider's value)."


def converted() -> nbformat.NotebookNode:
    """A notebook that follows the handout conventions."""
    discussion = new_markdown_cell(DISCUSSION)
    discussion.metadata["tags"] = ["solution"]
    slider = new_code_cell(SLIDER)
    slider.metadata["handout"] = {"caption": CAPTION}
    return _nb(
        [
            new_markdown_cell(LEAD),
            new_code_cell(SETUP),
            new_markdown_cell(MATH),
            slider,
            new_markdown_cell(MARGIN),
            new_code_cell(LATEX_OUT),
            discussion,
        ]
    )


def old_style() -> nbformat.NotebookNode:
    """The way notebooks were before: unnumbered title, no lead, no slider, no problems."""
    return _nb(
        [
            new_code_cell("x = 1 + 1\nprint(x)"),
            new_markdown_cell("# An old notebook\n\nIt has $x^2$ and no lead paragraph."),
            new_markdown_cell("## Something\n\nText with $$\\frac{a}{b}$$ display math."),
            new_code_cell("import sys\nprint('to stderr', file=sys.stderr)"),
        ]
    )


def write(folder: Path) -> list[Path]:
    """Write the fixture notebooks into ``folder``; returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, nb in [("91_lag_demo.ipynb", converted()), ("92_old_style.ipynb", old_style())]:
        p = folder / name
        nbformat.write(nb, p)
        paths.append(p)
    return paths
