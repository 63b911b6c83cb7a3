"""The lock check (tools.lockcheck): markers are evaluated for the Python checked, not the
one running (pip would evaluate them for the running one), and make lock's marker step
puts both sides of a version-specific pin into the lock. No network: pip is not called."""

from __future__ import annotations

import pytest

from tools import lockcheck

LOCK = """# header
-r runtime.txt
alpha==1.0
soupsieve==4.1.5; python_full_version >= "3.11.5"
soupsieve==2.10; python_full_version < "3.11.5"
beta==2.0 ; python_version >= "3.13"  # only on 3.13
"""


def test_markers_are_evaluated_for_the_version_checked(tmp_path):
    (tmp_path / "runtime.txt").write_text("gamma==3.0\n")
    (tmp_path / "dev.txt").write_text(LOCK)
    pins = {v: lockcheck.pins_for(tmp_path / "dev.txt", v) for v in ("3.11", "3.11.7", "3.13")}
    assert pins["3.11"] == ["gamma==3.0", "alpha==1.0", "soupsieve==2.10"]
    assert pins["3.11.7"] == ["gamma==3.0", "alpha==1.0", "soupsieve==4.1.5"]
    assert pins["3.13"] == ["gamma==3.0", "alpha==1.0", "soupsieve==4.1.5", "beta==2.0"]


def test_make_lock_puts_both_sides_of_a_marker_in(tmp_path):
    lock, src = tmp_path / "lock.txt", tmp_path / "lock.in"
    lock.write_text("# header\nalpha==1.0\nsoupsieve==4.1.5\n")
    src.write_text('alpha\nsoupsieve==2.10; python_full_version < "3.11.5"  # why\n')
    lockcheck.add_markers(lock, [src])
    assert lock.read_text().splitlines()[2:] == [
        'soupsieve==4.1.5; python_full_version >= "3.11.5"',
        'soupsieve==2.10; python_full_version < "3.11.5"',
    ]
    lock.write_text("alpha==1.0\n")  # the lock lost the package: said, not ignored
    with pytest.raises(SystemExit, match="soupsieve"):
        lockcheck.add_markers(lock, [src])


def test_the_committed_locks_give_each_version_one_pin_per_package():
    for lock in lockcheck.LOCKS:
        for v in lockcheck.VERSIONS:
            names = [p.split("==")[0].lower() for p in lockcheck.pins_for(lockcheck.ROOT / lock, v)]
            assert len(names) == len(set(names)), (lock, v)
