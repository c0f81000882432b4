"""The one JSON encoder of the package: plain JSON types, one rule for inf and NaN.

Rule: a non-finite float is written as the JSON *string* ``"inf"``, ``"-inf"`` or
``"nan"`` (never as a bare ``Infinity``/``NaN``, which is not JSON, and never as
``null``, which would lose the sign and the difference between "unbounded" and
"undefined"); :func:`decode_float` reads them back.  Certificates, monitor reports,
design results, simulation summaries and campaign records all follow it.

Other conversions: NumPy scalars and arrays to Python numbers and lists, tuples and sets
to lists, complex numbers to ``[real, imag]``, mapping keys to ``str``, objects with a
``to_dict()`` through it, paths and anything else to ``str``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

__all__ = ["NONFINITE", "jsonable", "jsonable_float", "dumps", "decode_float", "fields_dict"]

#: The strings that stand for the non-finite floats.
NONFINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def jsonable_float(x: float | None) -> float | str | None:
    """A float for JSON: finite floats unchanged, non-finite as ``"inf"``/``"-inf"``/``"nan"``.

    Parameters
    ----------
    x : float or None
        The number (``None`` stays ``None``).
    """
    if x is None:
        return None
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def jsonable(x: Any) -> Any:
    """``x`` as plain JSON types under the package's rule (see the module docstring).

    Parameters
    ----------
    x : object
        Any value: numbers, strings, mappings, sequences, NumPy values, objects with ``to_dict``.
    """
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, bool):
        return x
    if isinstance(x, int):
        return int(x)
    if isinstance(x, float):
        return jsonable_float(x)
    if isinstance(x, complex):
        return [jsonable_float(x.real), jsonable_float(x.imag)]
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in x]
    if hasattr(x, "tolist") and hasattr(x, "dtype"):  # numpy scalar or array
        return jsonable(x.tolist())
    if hasattr(x, "to_dict"):
        return jsonable(x.to_dict())
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    return str(x)


def dumps(x: Any, *, indent: int | None = None, sort_keys: bool = False) -> str:
    """``json.dumps`` of :func:`jsonable` (strict: no bare NaN/Infinity can come out).

    Parameters
    ----------
    x : object
        What to encode.
    indent : int, optional
        As for :func:`json.dumps`.
    sort_keys : bool
        As for :func:`json.dumps`.
    """
    return json.dumps(jsonable(x), indent=indent, sort_keys=sort_keys, allow_nan=False)


def decode_float(x: Any) -> Any:
    """Undo the rule for one value: ``"inf"``/``"-inf"``/``"nan"`` to floats, else unchanged.

    Parameters
    ----------
    x : object
        A value read from JSON written under the rule.
    """
    if isinstance(x, str) and x in NONFINITE:
        return NONFINITE[x]
    return x


def fields_dict(record: Any, names: Iterable[str] | None = None) -> dict[str, Any]:
    """The fields of a dataclass record as a dict: the ``to_dict()`` of a flat record.

    Parameters
    ----------
    record : dataclass instance
        The record.
    names : iterable of str, optional
        The fields to take, in this order (default: every field, in declaration order).

    Notes
    -----
    Values are taken as they are, but tuples and lists become new lists and dicts new dicts
    (shallow copies: the dict does not share the record's containers).  Numbers are not
    converted: pass the dict through :func:`jsonable` where non-finite floats may occur.
    """
    import dataclasses

    keys = [f.name for f in dataclasses.fields(record)] if names is None else names
    return {k: _shallow(getattr(record, k)) for k in keys}


def _shallow(v: Any) -> Any:
    if isinstance(v, (tuple, list)):
        return list(v)
    if isinstance(v, dict):
        return dict(v)
    return v
