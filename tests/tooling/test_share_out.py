"""make test's share-out (tests/conftest.py): a worker gets its next xdist group only when
it is down to the last test of its current one, so a long test never holds a group that
the other worker could run."""

from __future__ import annotations

from collections import OrderedDict

import pytest

from tools.nbtools import ROOT


class Node:
    """What the scheduler asks of an xdist worker: the tests it was sent."""

    def __init__(self, name: str) -> None:
        self.name, self.shutting_down = name, False
        self.sent: list[int] = []
        self.gateway = type("Gateway", (), {"id": name})()

    def send_runtest_some(self, indexes: list[int]) -> None:
        self.sent += indexes

    def shutdown(self) -> None:
        self.shutting_down = True


@pytest.fixture
def share_out(request):
    plugin = next(
        p
        for p in request.config.pluginmanager.get_plugins()
        if getattr(p, "__file__", None) == str(ROOT / "tests" / "conftest.py")
    )
    return plugin.OneAhead.scheduling()


def test_a_worker_on_a_long_test_holds_no_second_group(share_out):
    pytest.importorskip("xdist")
    # group A: a long test and a short one; B, C, D: one test each
    collection = ["t.py::a_long@A", "t.py::a_short@A", "t.py::b@B", "t.py::c@C", "t.py::d@D"]
    sched = share_out.__new__(share_out)  # the state xdist's __init__ makes, without a config
    options = type("Options", (), {"loadscopereorder": False})()  # --no-loadscope-reorder
    sched.numnodes, sched.collection = 2, None
    sched.config = type("Config", (), {"option": options})()
    sched.workqueue, sched.assigned_work, sched.registered_collections = OrderedDict(), {}, {}
    sched.log = lambda *a: None
    one, two = Node("gw0"), Node("gw1")
    for node in (one, two):
        sched.assigned_work[node] = {}
        sched.registered_collections[node] = collection
    sched.schedule()
    # gw0 runs A's long test with A's short one queued behind it, and nothing else (xdist's
    # own loadgroup, at two pending tests, would have given it C as well); gw1, on B's one
    # test, needs a next test to start it and gets C
    assert one.sent == [0, 1] and two.sent == [2, 3]
    sched.mark_test_complete(one, 0)  # A's long test done: D goes to gw0 now, not before
    assert one.sent == [0, 1, 4]
    sched.mark_test_complete(two, 2)
    assert two.shutting_down and not one.shutting_down  # nothing left to hand out
