#!/usr/bin/env python3
"""Prints a JSON Schema skeleton for an rtwin report, inferred from one
report file: the keys it holds (required to depth 2), their JSON types
(numbers may be null: rtwin writes a non-finite value as null), arrays by
their first item, and "provenance" as a $ref to provenance.schema.json.
A start for docs/schemas/<kind>.schema.json, to be edited by hand (keys
that only some options write are left out of "required").

    scripts/schema_skeleton.py KIND REPORT.json "title" > docs/schemas/KIND.schema.json
"""
import json
import sys

MAX_DEPTH = 4


def infer(v, depth):
    if isinstance(v, bool):
        return {"type": "boolean"}
    if isinstance(v, int):
        return {"type": "integer"}
    if isinstance(v, float):
        return {"type": ["number", "null"]}
    if isinstance(v, str):
        return {"type": "string"}
    if v is None:
        return {}
    if isinstance(v, list):
        out = {"type": "array"}
        if v and depth < MAX_DEPTH:
            kinds = {type(x).__name__ for x in v} - {"NoneType"}
            if len(kinds - {"int", "float"}) <= 1 and not (kinds == {"int", "float"}):
                out["items"] = infer(next(x for x in v if x is not None) if kinds else None, depth + 1)
            elif kinds <= {"int", "float"}:
                out["items"] = {"type": ["number", "null"]}
        return out
    out = {"type": "object"}
    if depth < MAX_DEPTH:
        out["properties"] = {k: infer(x, depth + 1) for k, x in v.items()}
        if depth < 2:
            out["required"] = sorted(v)
    return out


def main(kind, path, title):
    with open(path) as f:
        report = json.load(f)
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema",
              "$id": f"https://rtwin.invalid/schemas/{kind}.schema.json",
              "title": title}
    schema.update(infer(report, 0))
    if "provenance" in report:
        schema["properties"]["provenance"] = {"$ref": "provenance.schema.json"}
    print(json.dumps(schema, indent=1))


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
