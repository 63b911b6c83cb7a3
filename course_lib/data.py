"""Reading the source data in ``data/`` (TOML files with units and provenance).

The data travel with the package: the wheel maps the repository's top-level
``data/`` folder to the package-data folder ``course_lib/_data`` (see
``[tool.setuptools.package-dir]`` in ``pyproject.toml``), without the plain answer
key. :func:`data_dir` finds that folder through :mod:`importlib.resources`, and in a
checkout (editable install) falls back to ``data/`` beside the package.

Examples
--------
>>> sorted(load_data("container_ship"))[:3]
['autopilot', 'coefficients', 'printed_model']
"""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from ._validate import Text, checked

__all__ = ["data_dir", "load_data"]

_ROOT = Path(__file__).resolve().parent.parent


def data_dir() -> Path:
    """The folder of the source data: ``COURSE_LIB_DATA``, the package data or ``data/``.

    Returns
    -------
    pathlib.Path
    """
    env = os.environ.get("COURSE_LIB_DATA")
    if env:
        return Path(env)
    packaged = resources.files("course_lib") / "_data"
    if packaged.is_dir():
        return Path(str(packaged))
    return _ROOT / "data"


def _data_names() -> list[str]:
    """The stems of the data files (without the answer key and the points table)."""
    return sorted(p.stem for p in data_dir().glob("*.toml") if p.stem not in ("answers", "points"))


@checked(name=Text(example="'container_ship'"))
def load_data(name: str) -> dict[str, Any]:
    """Load ``data/<name>.toml`` and return its tables.

    Each numeric entry in these files is an inline table
    ``{ value = ..., unit = "...", source = "..." }``; use :func:`values` to strip
    them to plain numbers. When a per-student variant is active
    (:mod:`course_lib.variants`), its values replace the varied entries' values.

    Parameters
    ----------
    name : str
        File stem in ``data/``, e.g. ``"container_ship"``.

    Returns
    -------
    dict
    """
    if "/" in name or "\\" in name:
        raise ValueError(f"name must be a data file name like 'container_ship', got {name!r}")
    path = data_dir() / f"{name}.toml"
    if not path.exists():
        raise ValueError(f"name {name!r}: no data/{name}.toml; available: {_data_names()}")
    with open(path, "rb") as fh:
        tables = tomllib.load(fh)
    from . import variants  # here: variants reads data_dir

    return variants.apply(name, tables)


def values(table: dict[str, Any]) -> dict[str, Any]:
    """Strip ``{value, unit, source}`` entries of a data table to their values."""
    out = {}
    for k, v in table.items():
        if isinstance(v, dict) and "value" in v:
            out[k] = v["value"]
        elif not isinstance(v, dict):
            out[k] = v
    return out
