"""The claims of a notebook's narrative, checked on a variant's data and key.

Each instructor-side module (``tools.variants.cables`` ...) states its notebook's claims as
``CLAIMS``: a name ("the cable unloads near the crest") and a predicate of the data tables
and the variant's key. A variant is valid only if every claim holds.

Examples
--------
>>> claims = {"positive": lambda t, k: k["x"] > 0, "known": lambda t, k: k["y"] > 0}
>>> failed_claims(claims, {}, {"x": 1.0})
['known']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

#: A claim: the data tables and the key -> whether the narrative's statement holds.
Claim = Callable[[dict[str, Any], dict[str, Any]], bool]


def failed_claims(
    claims: Mapping[str, Claim], tables: dict[str, Any], k: dict[str, Any]
) -> list[str]:
    """The names of the ``claims`` that the data ``tables`` and their key ``k`` break.

    A claim that cannot even be evaluated on the variant (a key entry it needs is missing,
    a design the variant admits none of: KeyError, ValueError, LinAlgError) does not hold.
    """
    return [name for name, holds in claims.items() if not _holds(holds, tables, k)]


def _holds(claim: Claim, tables: dict[str, Any], k: dict[str, Any]) -> bool:
    try:
        return bool(claim(tables, k))
    except (KeyError, ValueError, np.linalg.LinAlgError):
        return False
