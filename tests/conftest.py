import matplotlib
import pytest

matplotlib.use("Agg")

# Fixture notebooks (tests/fixtures/) are inputs of the grading tests, not notebooks of the
# workbook: strict nbval must not collect them when `make test` passes --nbval.
collect_ignore_glob = ["fixtures/*"]

# How `make test` shares out its tests (pytest -n 2 --dist loadgroup --no-loadscope-reorder):
# a test marked xdist_group runs on the worker of its group (a grading course, a pasted
# student edition: tests/tooling); every other test is grouped with its file, as under
# --dist loadscope (a notebook's nbval cells share one kernel, a module's fixtures are
# built once). The groups are handed out longest first, so that the two workers finish
# together: the costliest, in seconds of one worker on a loaded two-core machine. Each
# notebook executes once per run (tools/executed.py): whichever of its nbval cells, the
# stored-outputs check and the handout build comes first pays for the execution (the
# others wait on its lock, then read it), so the handout build goes first and executes
# two notebooks at a time while the other worker grades.
LONGEST_FIRST = [
    # the handout build (8 notebooks, PDFs; none when build/test-handout-site/ has it) and
    # 33 pages: ~250
    "tests/browser/test_handouts.py",
    # the grading tests on the fixture course share its one release (tests/tooling/conftest.py:
    # the first to need it builds it, the other worker waits); estimates from 2026-12-20
    "grading-crash",  # two kill points, three grading runs each: ~230
    "tests/tooling/test_grading_trusted.py",  # 23 submissions in one run: ~200
    "grading-cases",  # 15 submissions in one run: ~180
    "grading-05_ship_steering",  # two submissions of 05 in one run: ~110
    "grading-fixture",  # 14 submissions in one run, a regrade, a re-release: ~100
    "tests/key/test_mutation.py",  # ~60
    "notebooks/08_formation_nyquist.ipynb",  # ~40
    "tests/browser/test_jupyterlab.py",  # ~35
    "tests/tooling/test_grading_package.py",  # ~30
    "pasted-08_formation_nyquist",  # ~25
    "tests/browser/test_formgrader.py",  # ~25
]


def group_of(item: pytest.Item) -> str:
    marks = [
        m.args[0] if m.args else m.kwargs.get("name") for m in item.iter_markers("xdist_group")
    ]
    return "_".join(sorted(str(m) for m in marks)) if marks else item.nodeid.split("::")[0]


@pytest.hookimpl(trylast=True)  # after pytest's own ordering by fixture
def pytest_collection_modifyitems(config, items):
    rank = {g: i for i, g in enumerate(LONGEST_FIRST)}
    for item in items:
        if not any(item.iter_markers("xdist_group")):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
    items.sort(key=lambda item: rank.get(group_of(item), len(rank)))
