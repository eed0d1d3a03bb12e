#!/usr/bin/env python3
"""Prints a JSON Schema skeleton for an rtwin report, inferred from report
files of the kind: the keys they all hold (required to depth 2), their JSON types
(numbers may be null: rtwin writes a non-finite value as null), arrays by
their first item, "provenance" as a $ref to provenance.schema.json and a
"units" map as one to units.schema.json.
A start for docs/schemas/<kind>.schema.json, to be edited by hand (keys
that only some options write are left out of "required").

    scripts/schema_skeleton.py KIND "title" REPORT.json... > docs/schemas/KIND.schema.json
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
        # A units map (docs/formats.md, "Units"): the shared schema.
        out["properties"] = {k: {"$ref": "units.schema.json"} if k == "units" and isinstance(x, dict)
                             else infer(x, depth + 1) for k, x in v.items()}
        if depth < 2:
            out["required"] = sorted(v)
    return out


def types(s):
    t = s.get("type")
    return set(t) if isinstance(t, list) else ({t} if t else set())


def merge(a, b):
    """A schema both inferred schemas' instances satisfy."""
    if not a or not b:
        return {}
    ta, tb = types(a), types(b)
    if ta == tb == {"object"}:
        out = {"type": "object"}
        if "properties" in a or "properties" in b:
            pa, pb = a.get("properties", {}), b.get("properties", {})
            out["properties"] = {k: merge(pa[k], pb[k]) if k in pa and k in pb else pa.get(k, pb.get(k))
                                 for k in {**pa, **pb}}
        if "required" in a and "required" in b:
            out["required"] = sorted(set(a["required"]) & set(b["required"]))
        return out
    if ta == tb == {"array"}:
        out = {"type": "array"}
        if "items" in a and "items" in b:
            out["items"] = merge(a["items"], b["items"])
        return out
    if ta == tb:
        return a
    u = ta | tb
    if u <= {"integer", "number", "null"}:
        return {"type": ["number", "null"]}
    return {"type": sorted(u)}


def main(kind, title, *paths):
    reports = []
    for path in paths:
        with open(path) as f:
            reports.append(json.load(f))
    body = infer(reports[0], 0)
    for r in reports[1:]:
        body = merge(body, infer(r, 0))
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema",
              "$id": f"https://rtwin.invalid/schemas/{kind}.schema.json",
              "title": title}
    schema.update(body)
    if all("provenance" in r for r in reports):
        schema["properties"]["provenance"] = {"$ref": "provenance.schema.json"}
    print(json.dumps(schema, indent=1))


if __name__ == "__main__":
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
