"""One call that every notebook makes first: stable printing and figure style.

Also the handout sliders (:func:`handout_slider`, :func:`slider_frames`,
:func:`offline_jshtml`) and :func:`axes_or_new`, the ``ax=None`` of the results' ``plot``.

Examples
--------
>>> from matplotlib.figure import Figure
>>> ax = Figure().add_subplot()
>>> axes_or_new(ax) is ax
True
"""

from __future__ import annotations

import hashlib
import random
import re
from collections.abc import Callable
from html import escape as html_escape
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from numpy.typing import ArrayLike

from ._validate import Array, Compare, Integer, Real, Text, checked

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["setup", "SEED", "handout_slider", "redrawn", "slider_frames", "offline_jshtml"]

SEED = 20261214


def setup(
    seed: int = SEED, *, student: str | None = None, variant_file: str | None = None
) -> np.random.Generator:
    """Fix print options, figure style, the inline backend and the random seeds.

    Parameters
    ----------
    seed : int, optional
        Seed of the returned generator, of ``random`` and of sympy's own generators, the
        course's by default. sympy draws on its generators (``sympy.core.random``, seeded
        afresh at import) in some algorithms: multivariate factorisation picks
        random evaluation points, and the assumptions system shuffles the facts it
        checks. Seeded, a notebook takes the same path in every kernel, so its run time
        does not vary between runs (03's ``factor`` of a polynomial in 12 symbols took
        0.1 s for most draws and 60 s for one in 13).
    student, variant_file : str, optional
        A per-student variant (issue 25): ``variant_file`` (given data written by the
        instructor's release) becomes the active variant, checked to be ``student``'s.
        Without it the data are the printed ones (variant 0), unless
        ``COURSE_LIB_VARIANT`` names a variant file.

    Returns
    -------
    numpy.random.Generator
        Seeded, for any randomness the notebook needs.
    """
    if variant_file is not None:
        from . import variants

        variants.from_file(variant_file, student)
    elif student is not None:
        raise ValueError(f"student {student!r}: give the variant_file of their given data")
    np.set_printoptions(precision=4, suppress=True, linewidth=100, floatmode="maxprec")
    random.seed(seed)
    import sympy.core.random

    sympy.core.random.seed(seed)
    import matplotlib

    try:
        from IPython import get_ipython

        ip = get_ipython()
    except ImportError:  # pragma: no cover - IPython is part of the environment
        ip = None
    if ip is not None:
        ip.run_line_magic("matplotlib", "inline")
        ip.run_line_magic("config", "InlineBackend.figure_formats = ['png']")
    else:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(
        {
            "figure.figsize": (6.4, 4.0),
            "figure.dpi": 90,
            "axes.grid": True,
            "grid.alpha": 0.35,
            "font.size": 10,
            "axes.titlesize": 11,
            "legend.fontsize": 9,
            "lines.linewidth": 1.6,
            "svg.hashsalt": "course_lib",
        }
    )
    return np.random.default_rng(seed)


# --- sliders that work without a kernel (the handouts) ----------------------------------
# A notebook's static figure after an explore cell is drawn by ``handout_slider``. In the
# notebook (and under nbval) it only shows the figure at the design point and records the
# slider. The handout build (``tools.handouts``) executes the notebook, then calls
# ``slider_frames()`` in the same kernel to render every recorded slider position, and
# embeds the frames with a small offline player next to the static figure.

_SLIDERS: list[dict] = []


# ``draw`` is the caller's code: it stays undeclared so that the course_lib calls it makes
# keep their own checks (a fully declared function switches off the checks of inner calls).
@checked(
    name=Text(),
    values=Array(ndim=1, min_size=2, increasing=True),
    value=Real(),
    label=Text(optional=True),
)
def handout_slider(
    draw: Callable[[float], Figure],
    name: str,
    values: ArrayLike,
    value: float,
    *,
    label: str | None = None,
    frame: Callable[[Figure, int], bytes] | None = None,
) -> None:
    """Show ``draw(value)`` and record a kernel-free slider over ``values`` for the handout.

    Parameters
    ----------
    draw : callable
        ``draw(v) -> matplotlib.figure.Figure``: a function of the slider's value alone
        (the explore cell's function, with every other argument fixed, e.g. by
        ``functools.partial``) that makes a new figure, or returns the same one redrawn
        for ``v`` (a :class:`~course_lib.plotting.LoopExplorer`'s, after ``update``):
        each figure is rendered before the next call, and its look must not depend on
        the values drawn before.
    name : str
        The parameter's name as the reader knows it (``"kp"``, ``"Kp"``, ``"lambda"``).
    values : array_like
        The 2 to 60 slider positions (20 to 40 is the target), increasing.
    value : float
        The design point, drawn now; the static figure of the notebook and of print. It
        is added to the slider's positions if ``values`` does not contain it.
    label : str, optional
        Text shown beside the slider (default ``name``).
    frame : callable, optional
        ``frame(fig, dpi) -> bytes``: the PNG of one slider frame, given the figure that
        ``draw`` returned (default :func:`frame_png`). For a figure that redraws only
        what changes (a :class:`~course_lib.plotting.LoopExplorer`'s ``png``, blitted on
        a background drawn once); it must give the pixels ``frame_png`` would, but for
        the stacking of its changing artists on top.

    Returns
    -------
    None
        The figure is shown (and recorded for the handout build).

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import matplotlib.pyplot as plt
    >>> def draw(k):
    ...     fig, ax = plt.subplots()
    ...     ax.plot([0, 1], [0, k])
    ...     return fig
    >>> handout_slider(draw, "k", [0.5, 1.0, 1.5], 1.0)  # doctest: +SKIP
    """
    if not callable(draw):
        raise TypeError(f"draw must be a callable v -> Figure, got {type(draw).__name__}")
    if frame is not None and not callable(frame):
        raise TypeError(f"frame must be a callable (fig, dpi) -> bytes, got {type(frame).__name__}")
    grid, v = np.asarray(values, dtype=float), value
    if grid.size > 60:
        raise ValueError(f"values must be 2 to 60 positions, got {grid.size}")
    import matplotlib.pyplot as plt

    fig = draw(v)
    if not hasattr(fig, "savefig"):
        raise TypeError(f"draw(v) must return a matplotlib Figure, got {type(fig).__name__}")
    # The output's metadata names the slider, so the handout build finds the static figure
    # to put the player after (the index is the position in slider_frames()).
    tag = {"handout_slider": {"index": len(_SLIDERS), "name": name}}
    try:
        from IPython.display import display

        display(fig, metadata=tag)
    finally:
        plt.close(fig)
    # The design point is one of the positions, so the player starts on the static figure.
    if not np.any(np.isclose(grid, v, rtol=1e-12, atol=0)):
        grid = np.sort(np.append(grid, v))
    _SLIDERS.append(
        {"draw": draw, "name": name, "values": grid, "value": v, "label": label, "frame": frame}
    )


def redrawn(make: Callable[[float, Figure | None], Figure]) -> Callable[[float], Figure]:
    """A slider's ``draw(v)`` that redraws one figure in place: ``make(v, fig)`` with the
    figure of the previous call (None at the first), for a figure function that builds
    its axes, labels and lines when ``fig`` is None and otherwise only updates them.

    A new figure per frame builds its axes and ticks again every time, which is most of
    a frame's cost; a figure redrawn in place builds them once. ``make`` must set
    everything that depends on ``v`` (data, titles, scales, limits by autoscaling), so
    that the figure looks as a new one would (see :func:`handout_slider`).

    Parameters
    ----------
    make : callable
        ``make(v, fig) -> Figure``: ``fig`` is None or the figure ``make`` returned before.

    Returns
    -------
    callable
        ``draw(v) -> Figure``, for :func:`handout_slider`.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> def make(k, fig):
    ...     if fig is None:
    ...         fig = Figure()
    ...         fig.subplots().plot([], [])
    ...     fig.axes[0].lines[0].set_data([0, 1], [0, k])
    ...     return fig
    >>> draw = redrawn(make)
    >>> draw(1.0) is draw(2.0)
    True
    """
    if not callable(make):
        raise TypeError(f"make must be a callable (v, fig) -> Figure, got {type(make).__name__}")
    held: list[Figure] = []

    def draw(v: float) -> Figure:
        fig = make(v, held[0] if held else None)
        held[:] = [fig]
        return fig

    return draw


def frame_png(fig: Figure, dpi: int) -> bytes:
    """``fig`` as PNG bytes at ``dpi``: the pixels of ``fig.savefig(buf, format="png",
    dpi=dpi)``, drawn once.

    ``savefig`` lays a figure out in a first, invisible draw whenever it has a layout
    engine, and ``tight_layout()`` leaves a no-op one (``PlaceHolderLayoutEngine``): that
    first draw (tick and text layout, half of a frame's cost) changes nothing. Such a
    figure (or one without an engine) is drawn once by Agg's ``print_png``; a figure
    with a working engine (``layout="constrained"``), or rcParams that make ``savefig``
    differ from the figure as drawn (``savefig.bbox``, ``savefig.facecolor``...), goes
    through ``savefig``.

    Examples
    --------
    >>> from matplotlib.figure import Figure
    >>> fig = Figure(figsize=(2, 1))
    >>> _ = fig.subplots().plot([0, 1], [0, 1])
    >>> fig.tight_layout()
    >>> frame_png(fig, 72)[:8] == b"\\x89PNG\\r\\n\\x1a\\n"
    True
    """
    import io

    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    buf = io.BytesIO()
    engine = fig.get_layout_engine()
    plain = engine is None or isinstance(engine, PlaceHolderLayoutEngine)
    rc = matplotlib.rcParams
    as_drawn = rc["savefig.facecolor"] == rc["savefig.edgecolor"] == "auto"
    if not plain or rc["savefig.bbox"] == "tight" or rc["savefig.transparent"] or not as_drawn:
        fig.savefig(buf, format="png", dpi=dpi)
        return buf.getvalue()
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    old = fig.dpi
    fig.dpi = dpi
    try:
        _share_renderer(canvas)
        canvas.print_png(buf)
    finally:
        fig.dpi = old
    return buf.getvalue()


# One Agg renderer per frame size, lent to the canvas of every new figure drawn by
# frame_png: matplotlib caches text metrics per renderer, so a slider's new figure per
# frame measures its tick labels and titles once, not once a frame. The renderer is
# cleared at the start of every draw, so what a canvas draws does not depend on it.
_RENDERERS: dict[tuple[int, int, float], object] = {}


def _share_renderer(canvas) -> None:  # noqa: ANN001 (a FigureCanvasAgg)
    """Give ``canvas`` the shared renderer of its size, unless it has its own already
    (a figure redrawn in place, such as a LoopExplorer's, keeps its renderer)."""
    from matplotlib.backends.backend_agg import RendererAgg

    w, h = canvas.get_width_height(physical=True)
    key = (w, h, canvas.figure.dpi)
    if getattr(canvas, "_lastKey", None) == key:
        return
    if key not in _RENDERERS:
        if len(_RENDERERS) >= 8:
            _RENDERERS.clear()
        _RENDERERS[key] = RendererAgg(w, h, canvas.figure.dpi)
    canvas.renderer, canvas._lastKey = _RENDERERS[key], key


@checked(dpi=Integer(minimum=20), relations=[Compare("dpi", "<=", 300)])
def slider_frames(dpi: int = 72) -> list[dict]:
    """Render every recorded slider: a list, in call order, of ``{"name", "label",
    "values", "value", "frames", "timing"}`` with each frame a base64 PNG (for
    ``tools.handouts``) and ``timing`` what rendering them cost, in seconds: ``wall``,
    ``cpu`` (this process's), ``draw`` (the calls of ``draw``: computing and building the
    figures), ``png`` (``savefig``: rendering and encoding), and ``kernel_cpu``, this
    process's CPU time when the slider's rendering started (for the first slider: what
    the notebook's cells cost).

    The figures are drawn at ``dpi`` (72: about 460 x 290 pixels for the default 6.4 x 4
    inch figure, 20 to 60 kB a frame) with matplotlib's Agg renderer.

    Parameters
    ----------
    dpi : int, optional
        Resolution of the frames, in [20, 300].

    Returns
    -------
    list of dict
        One per recorded slider.
    """
    import base64
    import time

    import matplotlib.pyplot as plt

    out = []
    for s in _SLIDERS:
        frames = []
        t0, c0 = time.perf_counter(), time.process_time()
        drawing = encoding = 0.0
        for v in s["values"]:
            t1 = time.perf_counter()
            fig = s["draw"](float(v))
            t2 = time.perf_counter()
            try:
                png = (s.get("frame") or frame_png)(fig, dpi)
            finally:
                plt.close(fig)
            drawing, encoding = drawing + t2 - t1, encoding + time.perf_counter() - t2
            frames.append(base64.b64encode(png).decode("ascii"))
        timing = {
            "wall": time.perf_counter() - t0,
            "cpu": time.process_time() - c0,
            "draw": drawing,
            "png": encoding,
            "kernel_cpu": c0,
        }
        out.append(
            {
                "name": s["name"],
                "label": s["label"] or s["name"],
                "values": [float(v) for v in s["values"]],
                "value": s["value"],
                "frames": frames,
                "timing": timing,
            }
        )
    return out


# --- animations in an offline handout ------------------------------------------------

_FA_GLYPHS = {
    "fa fa-minus": "&#8722;",
    "fa fa-fast-backward": "&#8676;",
    "fa fa-step-backward": "&#9664;&#10073;",
    "fa fa-play fa-flip-horizontal": "&#9664;",
    "fa fa-pause": "&#10073;&#10073;",
    "fa fa-play": "&#9654;",
    "fa fa-step-forward": "&#10073;&#9654;",
    "fa fa-fast-forward": "&#8677;",
    "fa fa-plus": "+",
}


def offline_jshtml(html: str, alt: str = "") -> str:
    """Make ``Animation.to_jshtml()`` output self-contained: no Font Awesome from a CDN.

    matplotlib's player links a Font Awesome style sheet for its button icons; offline the
    buttons would be blank. This drops the link and writes each icon as a Unicode glyph,
    so the exported handout plays with no network at all (the frames are embedded).

    matplotlib also names the player's elements and its JavaScript object with a random
    ``uuid4`` (``_anim_img<id>``, ``anim<id>``, ...), so every run would store a different
    output. The id is replaced, everywhere in the snippet, by a hash of the snippet
    itself (frames, options, player): re-running a notebook gives the same bytes, and
    different animations still get different ids. (The same animation shown twice in
    one page gets the same id twice; render it once.)

    Parameters
    ----------
    html : str
        The string returned by ``to_jshtml()``.
    alt : str, optional
        A text alternative for the player's frame image (its ``alt`` attribute, read by
        screen readers and by the handout's figure checks); none by default, as matplotlib.

    Returns
    -------
    str
    """
    if not isinstance(html, str) or "<script" not in html:
        raise ValueError("html must be the string returned by Animation.to_jshtml()")
    if not isinstance(alt, str):
        raise ValueError(f"alt must be a string (the frame image's text), got {alt!r}")
    out = re.sub(r"<link[^>]*font-awesome[^>]*>", "", html, flags=re.S)
    for cls, glyph in _FA_GLYPHS.items():
        out = out.replace(f'<i class="{cls}"></i>', glyph)
    for random_id in dict.fromkeys(re.findall(r'id="_anim_img([0-9a-f]{32})"', out)):
        stable_id = hashlib.sha256(out.replace(random_id, "").encode()).hexdigest()[:32]
        out = out.replace(random_id, stable_id)
    if alt:
        out = out.replace(
            '<img id="_anim_img', f'<img alt="{html_escape(alt, quote=True)}" id="_anim_img'
        )
    return out


def axes_or_new(ax: Axes | None) -> Axes:
    """``ax`` itself, or the Axes of a new figure: the ``ax=None`` of the results' ``plot``."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.figure().add_subplot()
