"""Jinja's compiled templates kept in a process's memory, for every nbconvert exporter.

nbconvert gives each exporter a Jinja environment of its own, and each environment
compiled its templates again: a grader makes one exporter per submission (the feedback
page: 0.1 to 0.2 s of CPU a page of 05, py-spy), the handout build one per page (2.9 s
of the build's 13 s of CPU for 16 pages, cProfile). An exporter's
``_create_environment`` sets ``environment.bytecode_cache = shared(...)``.

Jinja stores the checksum of each template's source with its compiled code and compiles
again a template whose source changed, so an edited template is never served stale.

>>> import jinja2
>>> cache = CompiledTemplates()
>>> env = jinja2.Environment(loader=jinja2.DictLoader({"t": "{{ x }}"}), bytecode_cache=cache)
>>> env.get_template("t").render(x=1), len(cache.code)
('1', 1)
>>> shared() is shared(False) and shared(True) is not shared(False)
True
"""

from __future__ import annotations

import jinja2

__all__ = ["CompiledTemplates", "shared"]


class CompiledTemplates(jinja2.BytecodeCache):
    """Compiled templates in memory, by Jinja's bucket key (template name and file)."""

    def __init__(self) -> None:
        self.code: dict[str, bytes] = {}

    def load_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        code = self.code.get(bucket.key)
        if code is not None:
            bucket.bytecode_from_string(code)

    def dump_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        self.code[bucket.key] = bucket.bytecode_to_string()


#: one cache per kind of environment: nbconvert's ``enable_async`` compiles other code
_SHARED: dict[bool, CompiledTemplates] = {}


def shared(enable_async: bool = False) -> CompiledTemplates:
    """The process's cache for environments with this ``enable_async``."""
    return _SHARED.setdefault(bool(enable_async), CompiledTemplates())
