"""The units rule of the JSON reports (docs/formats.md, "Units"): every
numeric value states its unit. `unitless(report)` lists the values that do
not, `ambiguous(report)` those two map entries give different units.

A value's key is the name of the member that holds it; the values of an
array (of numbers, or of arrays of numbers) take the array's key, and an
object inside an array continues the array's path (indices are left out of
paths: `points.gains.kp` for points[3].gains.kp).

A value states its unit when
- its key, or the key of an object or array above it, ends in `_` and one
  of UNIT_SUFFIXES (`round_trip_ms: {"p50": ..}`: every number under a key
  with a unit suffix has that unit; `kp_N_per_mm`);
- its key is a count or identifier (COUNT_NAMES, COUNT_PREFIXES,
  COUNT_SUFFIXES: `n`, `samples`, `n_trials`, `contact_count`);
- an object above it holds a `units` object mapping the value's path
  relative to that object to a unit: the exact path or a pattern with `*`
  (any run of characters, `.` included), e.g. `{"arms.*.distance": "m"}`;
- its parent holds, beside the member K the value is in, `K_units`: a
  string (every number under K) or an object mapping paths relative to K
  (replay's `min_margin_units`), or, for an array K, a list of units,
  one per element (kalman.json's `diag_units`), or, K being a matrix (an
  array of rows), `{"rows": [..], "columns": [..]}`: a unit string per row
  and per column (K maps a vector in the column units to one in the row
  units, so entry (i, j) has unit rows[i] / columns[j]: a state-space
  model's A..E).
A `units` string (prose such as "SI" or "lengths mm, forces N") states no
unit of a field. `provenance` (its own schema) is not walked.
"""

import fnmatch

# Unit suffixes of key names: the name ends with "_" + one of these.
UNIT_SUFFIXES = (
    # length, angle, time, frequency, speed
    "m", "mm", "um", "rad", "deg", "s", "ms", "us", "ns", "Hz", "hz", "rad_per_s", "m_per_s",
    "mm2_per_s",
    # force, stiffness, damping, torque, mass, density, pressure, energy
    "N", "N_per_m", "N_per_mm", "N_s_per_m", "N_s_per_mm", "Nm", "kg", "kg_m3", "Pa", "pa", "kPa",
    "J",
    # data, images, level
    "bytes", "px", "fps", "dB", "db",
    # dimensionless: a fraction, a percentage, a ratio, a plain number
    "frac", "fraction", "pct", "percent", "ratio", "1",
)

# Keys that are counts or identifiers (no unit).
COUNT_NAMES = frozenset((
    "n", "count", "samples", "steps", "periods", "seed", "seeds", "trials", "index",
    "iterations", "evaluations", "threads", "version", "counts", "order", "trial",
))
COUNT_PREFIXES = ("n_", "num_")
COUNT_SUFFIXES = ("_count", "_counts", "_samples", "_steps", "_periods", "_states", "_order", "_index",
                  "_iterations")


def key_is_count(key):
    return key in COUNT_NAMES or key.startswith(COUNT_PREFIXES) or key.endswith(COUNT_SUFFIXES)


def key_names_unit(key):
    return any(key.endswith("_" + u) for u in UNIT_SUFFIXES)


def matrix_units(side, value):
    """Whether `side` (a K_units) is the rows/columns form for the matrix
    `value`: one non-empty unit string per row and per column of it."""
    if not (isinstance(side, dict) and set(side) == {"rows", "columns"}):
        return False
    rows, cols = side["rows"], side["columns"]
    if not all(isinstance(l, list) and all(isinstance(u, str) and u for u in l) for l in (rows, cols)):
        return False
    return (isinstance(value, list) and len(value) == len(rows)
            and all(isinstance(r, list) and len(r) == len(cols) for r in value))


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _walk(report):
    """(path, named, units) of each numeric value: whether a key names its
    unit, and the set of units the maps above it give it."""
    out = []

    def walk(node, key, where, maps, named, side_map):
        # maps: [(units map, path of this node relative to the map's object)];
        # side_map: a K_units object of the member this node is (or is in).
        if isinstance(node, dict):
            inner = [(u, f"{p}.{key}" if p else key) for u, p in maps] if key is not None else list(maps)
            named = named or (key is not None and key_names_unit(key))
            if side_map is not None:
                inner.append((side_map, ""))
            if isinstance(node.get("units"), dict):
                inner.append((node["units"], ""))
            for k, v in node.items():
                if k in ("units", "provenance") or (k.endswith("_units") and k[:-6] in node):
                    continue
                side = node.get(f"{k}_units")
                if (isinstance(side, list) and isinstance(v, list) and len(side) == len(v)
                        and all(isinstance(u, str) and u for u in side)):
                    for i, x in enumerate(v):  # one unit per element
                        walk(x, k, f"{where}/{k}/{i}", inner, True, None)
                    continue
                by_side = (isinstance(side, str) and bool(side)) or matrix_units(side, v)
                walk(v, k, f"{where}/{k}", inner, named or by_side,
                     side if isinstance(side, dict) and not by_side else None)
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, key, f"{where}/{i}", maps, named, side_map)
        elif _is_number(node):
            given = set()
            for units, prefix in maps:
                rel = f"{prefix}.{key}" if prefix else key
                for pattern, unit in units.items():
                    if isinstance(unit, str) and unit and fnmatch.fnmatchcase(rel, pattern):
                        given.add(unit)
            out.append((where or "/", named or (key is not None and key_has_unit(key)), given))

    walk(report, None, "", [], False, None)
    return out


def key_has_unit(key):
    return key_is_count(key) or key_names_unit(key)


def unitless(report):
    """Paths (JSON-pointer-like, indices included) of the numeric values
    whose unit is stated neither by a key nor by a units map."""
    return [p for p, named, given in _walk(report) if not named and not given]


def ambiguous(report):
    """Paths of the numeric values two map entries give different units."""
    return [(p, sorted(given)) for p, _, given in _walk(report) if len(given) > 1]
