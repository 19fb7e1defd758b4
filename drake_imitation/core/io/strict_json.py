"""JSON as the standard has it: no `NaN`, no `Infinity`.

Python's `json` writes non-finite floats as `NaN` and `Infinity`, which
are not JSON: other readers (jq, JavaScript, pandas in strict mode) refuse
the file. Here they become `null`, and `non_finite` says which values were
replaced, so a reader can tell "not measured" from "not finite".
"""

import json
import math

import numpy as np


def jsonable(value):
    """`value` with numpy types made plain and non-finite floats None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def non_finite(value, path=""):
    """The dotted paths of every non-finite float in `value`."""
    if isinstance(value, dict):
        return [
            p
            for k, v in value.items()
            for p in non_finite(v, f"{path}.{k}" if path else str(k))
        ]
    if isinstance(value, list | tuple | np.ndarray):
        return [
            p
            for i, v in enumerate(value)
            for p in non_finite(v, f"{path}[{i}]")
        ]
    if isinstance(value, float | np.floating) and not math.isfinite(value):
        return [path]
    return []


def with_non_finite_noted(metrics):
    """`jsonable(metrics)`, plus `non_finite`: the names of the values that
    were not finite numbers and are written as null (absent when none)."""
    replaced = non_finite(metrics)
    out = jsonable(metrics)
    if replaced:
        out["non_finite"] = replaced
    return out


def dumps(value, **kwargs):
    """`json.dumps` of `jsonable(value)`, refusing anything non-finite."""
    return json.dumps(jsonable(value), allow_nan=False, **kwargs)
