"""A pytest plugin loaded before any other by every test process of ``make test`` (the
Makefile's ``PYTEST_ADDOPTS="-p tests.quick_imports"``: the main process, each xdist
worker and the pytest runs a test starts, as test_mutation.py's): it blocks one costly
optional import, before nbval's plugin imports nbformat.

nbformat imports jsonschema, whose format checkers import ``rfc3987_syntax`` if it is
installed (jupyter_events pulls it in): building its grammar costs 2 to 8 s of CPU per
process, for the ``iri`` and ``iri-reference`` formats that no notebook schema uses. A
``None`` entry in ``sys.modules`` makes that optional import fail, which jsonschema
expects (``with suppress(ImportError)``) and skips; nbformat's validation is unchanged
(``tests/tooling/test_quick_imports.py``). ``tools/course/__init__.py`` does the same for
the grading runs (their spawned workers too) and ``tools.course.release.nbgrader`` for
the nbgrader commands. The notebook kernels never import it (checked: no jsonschema in a
kernel after importing course_lib, matplotlib and ipywidgets).
"""

from __future__ import annotations

import sys

sys.modules.setdefault("rfc3987_syntax", None)  # type: ignore[arg-type]
