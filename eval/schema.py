"""The ``results.json`` contract (schema 1) and a small validator for it.

Other tools read ``results.json``; the keys below are a contract (more keys may be added, none
removed).  :data:`RESULTS_SCHEMA` is written in the JSON-Schema vocabulary (the subset
:func:`validate` understands: ``type``, ``required``, ``properties``, ``additionalProperties``,
``items``, ``enum``, ``const``, ``minimum``), so it can also be checked with the ``jsonschema``
package where that is installed.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["RESULTS_SCHEMA", "DISPERSION_SCHEMA", "SchemaError", "validate"]

_NUM = {"type": "number"}
_NUM_OR_NULL = {"type": ["number", "null"]}

_PAPER_ENTRY = {
    "type": "object",
    "required": ["velocity_loss_mps", "maneuver_time_s"],
    "properties": {"velocity_loss_mps": _NUM_OR_NULL, "maneuver_time_s": _NUM_OR_NULL},
}

POLICY_RESULT_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": [
        "velocity_loss_mps",
        "maneuver_time_s",
        "success",
        "reason",
        "max_abs_eta",
        "residuals",
        "optimality_gap_mps",
        "compute_s_per_step",
        "error",
    ],
    "properties": {
        "status": {"enum": ["ok", "missing", "error"]},
        "velocity_loss_mps": _NUM_OR_NULL,
        "maneuver_time_s": _NUM_OR_NULL,
        "success": {"type": ["boolean", "null"]},
        # The env's reasons today: exit, cruise, apex, overshoot, crash, skip-out, timeout (open
        # set: readers should treat unknown ones as failures unless success is true).
        "reason": {"type": ["string", "null"]},
        "max_abs_eta": _NUM_OR_NULL,
        # Numbers, and the cruise's handoff_boundary ("altitude" | "fpa" | "none").
        "residuals": {
            "type": "object",
            "additionalProperties": {"type": ["number", "string", "null"]},
        },
        "optimality_gap_mps": _NUM_OR_NULL,
        "compute_s_per_step": _NUM_OR_NULL,
        "error": {"type": ["string", "null"]},
    },
}

RESULTS_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["schema", "package_version", "constants", "cases"],
    "properties": {
        "schema": {"const": 1},
        "package_version": {"type": "string"},
        "constants": {
            "type": "object",
            "required": [
                "rho_s",
                "scale_height_m",
                "mu",
                "R_e",
                "m_over_S",
                "CD0",
                "LD_max",
                "eta_max",
                "control_dt_s",
            ],
            "additionalProperties": {"type": ["number", "string", "null"]},
        },
        "cases": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["task", "entry", "paper", "results"],
                "properties": {
                    "task": {"enum": ["pullup", "cruise"]},
                    "entry": {
                        "type": "object",
                        "required": ["altitude_m", "velocity_mps", "fpa_rad"],
                        "properties": {"altitude_m": _NUM, "velocity_mps": _NUM, "fpa_rad": _NUM},
                    },
                    "exit_altitude_m": _NUM,
                    "paper": {"type": ["object", "null"], "additionalProperties": _PAPER_ENTRY},
                    "results": {"type": "object", "additionalProperties": POLICY_RESULT_SCHEMA},
                },
            },
        },
    },
}

_STATS = {
    "type": "object",
    "required": ["mean", "p95", "max"],
    "properties": {"mean": _NUM_OR_NULL, "p95": _NUM_OR_NULL, "max": _NUM_OR_NULL},
}

DISPERSION_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["schema", "kind", "task", "n", "seed", "nominal_entry", "sigmas", "policies"],
    "properties": {
        "schema": {"const": 1},
        "kind": {"const": "dispersion"},
        "task": {"enum": ["pullup", "cruise"]},
        "n": {"type": "integer", "minimum": 1},
        "seed": {"type": "integer", "minimum": 0},
        "policies": {
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "required": ["velocity_loss_mps", "success_rate", "residuals", "error"],
                "properties": {
                    "velocity_loss_mps": {"type": ["object", "null"], "properties": {}},
                    "success_rate": _NUM_OR_NULL,
                    "residuals": {"type": "object", "additionalProperties": _STATS},
                    "error": {"type": ["string", "null"]},
                },
            },
        },
    },
}


class SchemaError(ValueError):
    """A document does not match a schema; the message gives the JSON path."""


_TYPES = {
    "object": lambda x: isinstance(x, dict),
    "array": lambda x: isinstance(x, list),
    "string": lambda x: isinstance(x, str),
    "boolean": lambda x: isinstance(x, bool),
    "integer": lambda x: isinstance(x, int) and not isinstance(x, bool),
    "number": lambda x: isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x),
    "null": lambda x: x is None,
}


def validate(doc: Any, schema: dict[str, Any], path: str = "$") -> None:
    """Raise :class:`SchemaError` at the first place where ``doc`` violates ``schema``.

    Numbers must be finite (JSON has no NaN/Infinity; the writers map them to null).
    """
    if "const" in schema and doc != schema["const"]:
        raise SchemaError(f"{path}: expected {schema['const']!r}, got {doc!r}")
    if "enum" in schema and doc not in schema["enum"]:
        raise SchemaError(f"{path}: {doc!r} not one of {schema['enum']!r}")
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_TYPES[t](doc) for t in types):
            raise SchemaError(f"{path}: expected type {'|'.join(types)}, got {doc!r:.80}")
    if "minimum" in schema and isinstance(doc, int | float) and doc < schema["minimum"]:
        raise SchemaError(f"{path}: {doc!r} < minimum {schema['minimum']!r}")
    if isinstance(doc, dict):
        for key in schema.get("required", []):
            if key not in doc:
                raise SchemaError(f"{path}: missing required key {key!r}")
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        for key, value in doc.items():
            if key in props:
                validate(value, props[key], f"{path}.{key}")
            elif isinstance(extra, dict):
                validate(value, extra, f"{path}.{key}")
    if isinstance(doc, list) and "items" in schema:
        for i, item in enumerate(doc):
            validate(item, schema["items"], f"{path}[{i}]")
