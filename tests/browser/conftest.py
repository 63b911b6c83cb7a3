"""Browser tests: Playwright driving Debian's chromium (never a browser download).

Skipped, with a message saying how to enable them, where /usr/bin/chromium is missing.
Screenshots go to build/screenshots/ for a person to look at (the top of each page; a
whole page or a PDF's pages where its checks failed; all of them: make
handouts-screenshots).

The two handout sites of ``test_handouts.py`` (the real notebooks, ``make handouts``'s
code; the fixture notebooks of ``tests/handout_fixtures``) are built once per content and
kept in ``build/test-handout-site/`` and ``build/test-handout-fixture-site/``
(``tests/build_cache.py``: the key covers the notebooks, what their execution depends on,
the renderer's modules, template and MathJax, chromium and node; the other worker waits on
a lock; ``NOTEBOOK_CACHE=0`` builds them afresh). The tests only read them.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import build_cache  # tests/ is on sys.path (pytest's rootdir insertion)
import handout_fixtures
import pytest

from tools import handouts
from tools.handouts import CHROMIUM_FLAGS

ROOT = Path(__file__).resolve().parents[2]
SHOTS = ROOT / "build" / "screenshots"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = CHROMIUM_FLAGS  # one list of offline flags: the handout build's


@pytest.fixture(scope="session")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.skip(
            "chromium not found: run `make browser` (installs Debian's chromium and "
            "chromium-driver with apt-get, as root) to enable the browser tests"
        )
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        yield b
        b.close()


@pytest.fixture(scope="session")
def shots() -> Path:
    SHOTS.mkdir(parents=True, exist_ok=True)
    return SHOTS


@pytest.fixture(scope="session")
def site() -> Iterator[Path]:
    """The handouts of the real notebooks (``tools.handouts.build``, as ``make handouts``),
    built once per content (each notebook's execution read from ``tools.executed``, which
    strict nbval and the stored-outputs check read too)."""
    key = build_cache.handout_key(ROOT, ["notebooks"])
    with build_cache.cached_build("test-handout-site", key, handouts.build) as out:
        yield out


def _fixture_build(folder: Path) -> None:
    src = handout_fixtures.write(folder / "src")
    handouts.build(folder / "site", src)


@pytest.fixture(scope="session")
def fixture_site() -> Iterator[tuple[Path, list[Path]]]:
    """The fixture notebooks' site (``tests/handout_fixtures``) and their paths, built once
    per content."""
    key = build_cache.handout_key(ROOT, ["tests/handout_fixtures.py"])
    with build_cache.cached_build("test-handout-fixture-site", key, _fixture_build) as folder:
        yield folder / "site", sorted((folder / "src").glob("*.ipynb"))
