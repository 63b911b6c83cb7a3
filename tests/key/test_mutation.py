"""The test net catches wrong answers: the worked solutions are real regression tests.

1. Static, over the whole key: every numeric entry of data/answers.toml is verified by
   some notebook (the stored ``verified [P] name ... (matches the key, rtol R, atol A)``
   lines, which strict nbval re-checks against a fresh run), with a tolerance under
   which a +-10 % change of the entry cannot pass.
2. End to end, for a sample: a copy of the key (or of a data file) with one number
   changed by 10 % makes nbval of the owning notebook fail.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import nbformat
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
KEY = ROOT / "data" / "answers.toml"
VERIFIED = re.compile(
    r"verified \[(?P<p>[^\]]+)\] (?P<n>\S+) = .*?\(matches the key, rtol (?P<r>[^,)]+)"
    r"(?:, atol (?P<a>[^)]+))?\)",
    re.S,
)


def verified_entries() -> dict[tuple[str, str], tuple[float, float, str]]:
    found = {}
    for nb_path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        nb = json.loads(nb_path.read_text())
        for cell in nb["cells"]:
            for out in cell.get("outputs", []):
                text = "".join(out.get("text", "")) if out.get("output_type") == "stream" else ""
                for m in VERIFIED.finditer(text):
                    found[(m["p"], m["n"])] = (float(m["r"]), float(m["a"] or 0), nb_path.name)
    return found


def numeric_leaves(value):
    if isinstance(value, dict) and "value" in value:  # an entry with its own rule
        value = value["value"]
    if isinstance(value, dict) and set(value) == {"re", "im"}:
        return np.concatenate([np.ravel(value["re"]), np.ravel(value["im"])]).astype(float)
    if isinstance(value, bool | str):
        return None
    return np.ravel(np.asarray(value, dtype=float))


def test_every_key_entry_is_verified_and_a_10_percent_change_is_caught():
    key = tomllib.loads(KEY.read_text())
    verified = verified_entries()
    missing, loose, tried, caught = [], [], 0, 0
    for problem, table in key.items():
        for name, value in table.items():
            if (problem, name) not in verified:
                missing.append(f"[{problem}] {name}")
                continue
            rtol, atol, _nb = verified[(problem, name)]
            leaves = numeric_leaves(value)
            if leaves is None:  # bool / str: compared exactly, any change is caught
                tried += 1
                caught += 1
                continue
            # a +-10 % change of the largest-magnitude element; zero entries can only be
            # mutated absolutely, which the exact atol covers
            v = leaves[np.argmax(np.abs(leaves))]
            if v == 0 and atol == 0:
                mutants = [1.0, -1.0]  # an exact zero (a count): any change is caught
            elif abs(v) <= 10 * atol:
                # a quantity that is zero up to an absolute tolerance (a final error, a
                # residual): mutate it absolutely, by three tolerances
                mutants = [v + 3 * atol, v - 3 * atol]
            else:
                mutants = [v * 1.1, v * 0.9]
            for mutated in mutants:
                tried += 1
                if abs(v - mutated) > atol + rtol * abs(mutated):
                    caught += 1
                else:
                    loose.append(f"[{problem}] {name} (rtol {rtol}, atol {atol})")
    print(f"mutants tried {tried}, caught {caught}")
    assert not missing, f"key entries no notebook verifies: {missing}"
    assert not loose, f"tolerances too loose to catch a 10 % change: {sorted(set(loose))}"


def run_nbval(notebook: str | Path, env_extra: dict[str, str]) -> subprocess.CompletedProcess:
    """nbval (its own kernel) on ``notebook`` (a name in notebooks/, or a path), stopping
    at the first failing cell."""
    env = {**os.environ, **env_extra}
    env.pop("PYTEST_XDIST_WORKER", None)
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:xdist",
           "-c", str(ROOT / "pyproject.toml"), "--rootdir", str(ROOT),  # for a path too
           "--nbval", "--nbval-current-env", "-x",
           "--nbval-sanitize-with", str(ROOT / "tests" / "nbval_sanitize.cfg"),
           str(ROOT / "notebooks" / notebook)]  # fmt: skip
    return subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)


# Every mutant below fails 05 at one of its first three code cells (cell 0 prints the
# ship's coefficients, cell 2 verifies [P22] K and p1) and stops there (-x): the control
# runs those cells, the cells each mutant ran, unmutated.
CONTROL_CELLS = 3


def summary(r: subprocess.CompletedProcess) -> str:
    """nbval's last line: ``1 failed, 2 passed in 5.53s`` (the seconds dropped)."""
    return r.stdout.strip().splitlines()[-1].rsplit(" in ", 1)[0]


def mutate_number(text: str, table: str, name: str, factor: float) -> str:
    """Multiply the first number of ``name = ...`` in ``[table]`` by ``factor``."""
    start = text.index(f"[{table}]\n")
    m = re.compile(rf"^{re.escape(name)}\s*=\s*(-?[0-9.eE+-]+)", re.M).search(text, start)
    assert m, (table, name)
    new = repr(float(m.group(1)) * factor)
    return text[: m.start(1)] + new + text[m.end(1) :]


@pytest.mark.parametrize("name, factor", [("K", 1.1), ("p1", 0.9)])
def test_perturbed_P22_key_fails_nbval(tmp_path, name, factor):
    bad = tmp_path / "answers.toml"
    bad.write_text(mutate_number(KEY.read_text(), "P22", name, factor))
    r = run_nbval("05_ship_steering.ipynb", {"COURSE_LIB_ANSWERS": str(bad)})
    assert r.returncode != 0, r.stdout[-2000:]
    assert "AnswerMismatch" in r.stdout and f"[P22] {name}" in r.stdout
    # the verify cell of [P22] failed (code cell 2), the two cells before it passed
    assert summary(r) == "1 failed, 2 passed", r.stdout[-2000:]


def test_perturbed_source_data_fails_nbval(tmp_path):
    data = tmp_path / "data"
    shutil.copytree(ROOT / "data", data)
    f = data / "container_ship.toml"
    f.write_text(
        f.read_text().replace("Nv     = { value = -0.00385,", "Nv     = { value = -0.004235,")
    )
    assert "-0.004235" in f.read_text()
    r = run_nbval("05_ship_steering.ipynb", {"COURSE_LIB_DATA": str(data),
                                             "COURSE_LIB_ANSWERS": str(KEY)})  # fmt: skip
    assert r.returncode != 0, r.stdout[-2000:]
    # cell 0 prints the coefficients: its stored output (the printed Nv) differs from
    # this run's (the perturbed one)
    assert summary(r) == "1 failed", r.stdout[-2000:]
    assert "Cell 0: Cell outputs differ" in r.stdout, r.stdout[-2000:]
    assert "Nv = -0.004235" in r.stdout and "Nv = -0.00385" in r.stdout, r.stdout[-2000:]


def test_unperturbed_control_run_passes_the_same_way(tmp_path):
    """The control experiment: the same subprocess command with the real key and data
    passes every cell that the mutants above ran (through the first cell a mutant
    fails at, code cell 2), so their failures are caused by the mutation and nothing
    else. The cells after it are the mutants' neither: the whole of 05 passing nbval is
    strict nbval's (make test's ``--nbval-executed`` run of 05) and the stored-outputs
    check's, on the run's one execution of 05 (this control ran all of 05 in a kernel of
    its own before: 14 s of CPU)."""
    nb = nbformat.read(ROOT / "notebooks" / "05_ship_steering.ipynb", as_version=4)
    code = [i for i, c in enumerate(nb.cells) if c.cell_type == "code"]
    nb.cells = nb.cells[: code[CONTROL_CELLS - 1] + 1]
    assert 'course_lib.verify("P22", "K", K_rate)' in nb.cells[-1].source
    assert 'course_lib.verify("P22", "p1", p1)' in nb.cells[-1].source
    head = tmp_path / "05_ship_steering.ipynb"
    nbformat.write(nb, head)
    r = run_nbval(head, {"COURSE_LIB_ANSWERS": str(KEY)})
    assert r.returncode == 0, r.stdout[-3000:]
    assert summary(r) == f"{CONTROL_CELLS} passed", r.stdout[-2000:]
