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
# built once). The groups are handed out longest first (LPT: the two workers then finish
# together) and one at a time (OneAhead, below). Each notebook executes once per run
# (tools/executed.py): whichever of the handout build, its nbval cells, the stored-outputs
# check and the grading tests comes first pays for the execution (the others wait on its
# lock, then read it). The handout build goes first on one worker (it executes two
# notebooks at a time and prints their PDFs: both cores for 3 to 4 minutes) while
# the other runs the long runs that need no instructor execution (pasted editions, variant
# runs, JupyterLab, grading on the fixture); strict nbval and the stored-outputs check of
# each notebook come after the build, when they only read its executions.
# Seconds: each group's wall time in a cold run, the mean of two fresh clones' runs on the
# idle two-core machine (2026-12-21 18:47 and 19:45 UTC, 755 s and 766 s in all; `python
# -m benchmarks.timeline --groups` prints a run's groups in this form). Every group over
# about 5 s is ranked: one left to collection order can start late and make the tail
# (grading-hostile-round4, 62 s, unranked, was the last group of both runs).
LONGEST_FIRST = [
    # the handout build (8 notebooks, PDFs; none when build/test-handout-site/ has it) and
    # its 39 page and PDF checks: 332 (the build's setup 174 at 19:45)
    "tests/browser/test_handouts.py",
    # runs of their own, independent of the instructor executions the build makes
    "grading-shared",  # test_grading_trusted.py and test_grading_cases.py, one run: 122
    "tests/tooling/test_nbtools.py",  # real kernels stalled on purpose: 92
    "tests/key/test_08_variants.py",  # the 08 variant run: 72
    "grading-hostile-round3",  # 70
    "grading-hostile-round4",  # 62
    "grading-fixture",  # 14 submissions in one run, a regrade, a re-release: 49
    "tests/browser/test_jupyterlab.py",  # 40
    "tests/key/test_mutation.py",  # 34
    "grading-hostile-more",  # 16 hostile submissions in one run: 34
    "pasted-08_formation_nyquist",  # 34
    "grading-crash",  # two kill points, three grading runs each: 28
    "tests/key/test_08_formation_nyquist.py",  # finer simulations of 08: 28
    "tests/browser/test_formgrader.py",  # 28
    "grading-05_ship_steering",  # two submissions of 05 in one run (executes 05): 28
    "tests/tooling/test_grading_variants.py",  # 27
    "tests/key/test_07_variants.py",  # 26
    "tests/key/test_01_variants.py",  # 21
    "grading-hostile-escape",  # 20
    "tests/key/test_03_variants.py",  # 20
    "tests/key/test_05_variants.py",  # 19
    "tests/tooling/test_grading_outputs.py",  # 18
    "tests/key/test_04_cables.py",  # 16
    "tests/unit/test_properties.py",  # 15
    "tests/browser/test_lab_settings.py",  # 14
    "pasted-03_submarine_pitch",  # 13
    "tests/key/test_04_variants.py",  # 12
    "tests/tooling/test_handouts.py",  # 11
    "tests/unit/test_margins_properties.py",  # 11
    "pasted-07_lqr_lqg_ltr",  # 11
    "pasted-01_dynamics_fundamentals",  # 10
    "grading-kernel-start",  # 10
    "pasted-05_ship_steering",  # 10
    "tests/key/test_02_variants.py",  # 10
    "tests/key/test_06_variants.py",  # 10
    "tests/tooling/test_grading_package.py",  # 9
    "pasted-02_hydrodynamic_coefficients",  # 8
    "tests/tooling/test_grading_references.py",  # 8
    "pasted-04_cables",  # 6
    "pasted-06_nyquist_stability",
    "pasted-00_fixture",
    "tests/tooling/test_grading_csv.py",  # 5
    # the rest (unit tests, doctests, cheap tooling) in collection order; strict nbval and
    # the stored-outputs check of each notebook last of all (LAST)
]
# after everything else: each notebook's nbval cells and stored-outputs check, which read
# the execution the handout build made (a lock wait, not a second execution, while the
# build still runs), the longest notebooks first
LAST = [f"notebooks/{n}.ipynb" for n in ("08_formation_nyquist", "05_ship_steering",
        "03_submarine_pitch", "01_dynamics_fundamentals", "04_cables",
        "02_hydrodynamic_coefficients", "07_lqr_lqg_ltr", "06_nyquist_stability")]  # fmt: skip


def group_of(item: pytest.Item) -> str:
    marks = [
        m.args[0] if m.args else m.kwargs.get("name") for m in item.iter_markers("xdist_group")
    ]
    return "_".join(sorted(str(m) for m in marks)) if marks else item.nodeid.split("::")[0]


@pytest.hookimpl(trylast=True)  # after pytest's own ordering by fixture
def pytest_collection_modifyitems(config, items):
    rank = {g: i for i, g in enumerate(LONGEST_FIRST)}
    rank.update({g: len(rank) + 1 + i for i, g in enumerate(LAST)})
    for item in items:
        if not any(item.iter_markers("xdist_group")):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
    items.sort(key=lambda item: rank.get(group_of(item), len(LONGEST_FIRST)))


@pytest.hookimpl(optionalhook=True)  # an xdist hook: -p no:xdist runs have none
def pytest_xdist_make_scheduler(config, log):
    """``--dist loadgroup`` handing out one group at a time (:class:`OneAhead`)."""
    if config.getoption("dist", None) != "loadgroup":
        return None
    return OneAhead.make(config, log)


class OneAhead:
    """xdist's loadgroup scheduling, except that a worker gets its next group only when it
    is down to the last test of its current one, not to the last two: with two pending it
    took the next group while its long test still ran (a group of one or two tests: the
    handout build's first test, a pasted edition, a crash test), and the other worker,
    idle, could not have it. A worker needs one test queued after the running one (xdist
    runs a test once it knows the next), so one is the least that keeps it going."""

    @staticmethod
    def scheduling():
        """The scheduler class (xdist is imported only when it schedules)."""
        from xdist.scheduler import LoadGroupScheduling

        class Scheduling(LoadGroupScheduling):
            def _reschedule(self, node) -> None:
                if node.shutting_down or node not in self.registered_collections:
                    return
                if not self.workqueue:
                    node.shutdown()
                    return
                if self._pending_of(self.assigned_work[node]) > 1:
                    return
                self._assign_work_unit(node)

        return Scheduling

    @staticmethod
    def make(config, log):
        return OneAhead.scheduling()(config, log)
