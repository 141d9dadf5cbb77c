"""A small JSON Schema validator for the subset of keywords our schema files use.

``schemas/reference.schema.json`` is the single description of the reference file; this checks a
document against it without a third-party dependency. Supported keywords: ``type`` (one or a list),
``required``, ``properties``, ``additionalProperties`` (bool or schema), ``items``, ``minItems``,
``enum``, ``const``, ``minimum``, ``exclusiveMinimum``, ``maximum``, ``pattern``, ``$ref`` to
``#/$defs/...``; annotations (``$schema``, ``$id``, ``title``, ``description``, ``$comment``,
``$defs``, ``default``) are ignored. A schema using any other keyword is rejected, so the schema
never promises a check that is not made.
"""

from __future__ import annotations

import math
import re
from typing import Any

_ANNOTATIONS = {"$schema", "$id", "title", "description", "$comment", "$defs", "default", "examples"}
_KEYWORDS = {"type", "required", "properties", "additionalProperties", "items", "minItems", "enum", "const",
             "minimum", "exclusiveMinimum", "maximum", "pattern", "$ref"}
_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "number": lambda v: isinstance(v, int | float) and not isinstance(v, bool),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
}


class ValidationError(ValueError):
    """A document does not match its schema; ``where`` is a JSON-pointer-like path (``/features/Cm_de``)."""

    def __init__(self, where: str, problem: str):
        self.where = where or "/"
        self.problem = problem
        super().__init__(f"{self.where}: {problem}")


def validate(doc: Any, schema: dict, root: dict | None = None, where: str = "") -> None:
    """Raise :class:`ValidationError` at the first place ``doc`` breaks ``schema``."""
    root = root if root is not None else schema
    unknown = set(schema) - _KEYWORDS - _ANNOTATIONS
    if unknown:
        raise ValueError(f"schema at {where or '/'} uses unsupported keywords {sorted(unknown)}")
    if "$ref" in schema:
        ref = schema["$ref"]
        if not ref.startswith("#/$defs/"):
            raise ValueError(f"unsupported $ref {ref!r}")
        validate(doc, root["$defs"][ref.removeprefix("#/$defs/")], root, where)
    if "type" in schema:
        types = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_TYPES[t](doc) for t in types):
            raise ValidationError(where, f"expected {' or '.join(types)}, got {_describe(doc)}")
    if "const" in schema and doc != schema["const"]:
        raise ValidationError(where, f"must be {schema['const']!r}, got {doc!r}")
    if "enum" in schema and doc not in schema["enum"]:
        raise ValidationError(where, f"must be one of {schema['enum']}, got {doc!r}")
    if _TYPES["number"](doc):
        if isinstance(doc, float) and not math.isfinite(doc):
            raise ValidationError(where, f"must be finite, got {doc}")
        if "minimum" in schema and doc < schema["minimum"]:
            raise ValidationError(where, f"must be >= {schema['minimum']}, got {doc}")
        if "exclusiveMinimum" in schema and doc <= schema["exclusiveMinimum"]:
            raise ValidationError(where, f"must be > {schema['exclusiveMinimum']}, got {doc}")
        if "maximum" in schema and doc > schema["maximum"]:
            raise ValidationError(where, f"must be <= {schema['maximum']}, got {doc}")
    if isinstance(doc, str) and "pattern" in schema and not re.search(schema["pattern"], doc):
        raise ValidationError(where, f"{doc!r} does not match {schema['pattern']!r}")
    if isinstance(doc, dict):
        for key in schema.get("required", []):
            if key not in doc:
                raise ValidationError(where, f"missing key {key!r}")
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties", True)
        for key, value in doc.items():
            sub = f"{where}/{key}"
            if key in props:
                validate(value, props[key], root, sub)
            elif extra is False:
                raise ValidationError(sub, f"unknown key {key!r} (known: {sorted(props)})")
            elif isinstance(extra, dict):
                validate(value, extra, root, sub)
    if isinstance(doc, list):
        if "minItems" in schema and len(doc) < schema["minItems"]:
            raise ValidationError(where, f"needs at least {schema['minItems']} items, has {len(doc)}")
        if "items" in schema:
            for i, item in enumerate(doc):
                validate(item, schema["items"], root, f"{where}/{i}")


def _describe(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if v is None:
        return "null"
    kinds = {dict: "object", list: "array", str: "string", int: "integer", float: "number"}
    return kinds.get(type(v), type(v).__name__)
