"""The session schema, owned by the runtime: every setting of a session with its type, default
(the device's), unit, range and help, as a JSON Schema derived from rcube-runtime's
configuration types (`SessionConfig::schema`).

Python does not restate it: `rcube.Session` maps its keyword arguments onto the schema's key
paths (`rcube.session.KEYWORDS`), the CLI builds its help and `--set KEY=VALUE` from it, and
the runtime checks every value (`check`), refusing one with `SettingError` naming its key
path, the value and the rule (`safety.max_force = 1e9: at most what the motors' peak torque
gives at the handle, 55.4 N`).

`load(device)` is the one place the schema is read from: point it at a copy (a setting added)
and the Session, the CLI's help and the refusals follow it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from typing import Any

from . import _native

#: A refused session setting: `.key` (its path in the schema), `.value` (as given), `.rule`;
#: `.setting` is the key too. A ValueError.
SettingError = _native.SettingError


def refusal(key: str, value: Any, rule: str) -> SettingError:
    """A `SettingError` made here, for the few refusals of a setting's Python form (a fault spec
    that gives a parameter twice): the same sentence and attributes as the runtime's."""
    shown = value if isinstance(value, str) else json.dumps(plain(value))
    e = SettingError(f"{key} = {shown}: {rule}")
    e.key = e.setting = key
    e.value, e.rule = shown, rule
    return e


def load(device) -> dict:
    """The session schema for `device` (an `rcube.Device`)."""
    return _native.session_schema(device._n)


_RUNTIME_LOAD = load


def plain(x: Any) -> Any:
    """A value as the runtime's JSON takes it: numpy scalars and arrays as numbers and lists,
    tuples as lists, non-finite floats as the words "NaN", "inf", "-inf"."""
    if isinstance(x, Mapping):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if hasattr(x, "tolist") and not isinstance(x, (str, bytes)):
        return plain(x.tolist())
    if isinstance(x, float) and not math.isfinite(x):
        return "NaN" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if hasattr(x, "__fspath__"):
        return x.__fspath__()
    return x


def check(device, changes: Mapping) -> None:
    """Refuse `changes` (the settings a session changes, nested as the schema is) with
    `SettingError` unless every one keeps every rule: the schema's (from `load`) and, with the
    runtime's own schema, those that depend on the device or on several settings."""
    schema = load(device)
    custom = None if load is _RUNTIME_LOAD else json.dumps(schema)
    _native.check_settings(device._n, json.dumps(plain(changes), allow_nan=False), custom)


def _variants(s: Mapping) -> list:
    return list(s.get("oneOf", ())) + list(s.get("anyOf", ()))


def lookup(schema: Mapping, path: str) -> dict | None:
    """The subschema at a key path (`safety.max_force`, `backend.twin.hand`), through the
    variants of a one-of; None where the schema has no such key."""
    s: Mapping | None = schema
    for part in filter(None, path.split(".")):
        found = None
        for cand in [s, *_variants(s or {})]:
            props = (cand or {}).get("properties", {})
            if part in props:
                found = props[part]
                break
        if found is None:
            return None
        s = found
    return dict(s) if s is not None else None


def leaves(schema: Mapping, prefix: str = "") -> Iterator[tuple[str, dict]]:
    """Every setting the schema has below `prefix` as (key path, subschema): numbers, words,
    switches and lists of them (tables are walked into, a one-of's variants too)."""
    start = lookup(schema, prefix) if prefix else dict(schema)
    if start is None:
        return

    def walk(s: Mapping, path: str):
        tables = [v for v in [s, *_variants(s)] if v.get("properties")]
        if not tables:
            yield path, dict(s)
            return
        for t in tables:
            for k, sub in t["properties"].items():
                if "const" in sub:        # a tag (`method`) is not a setting
                    continue
                yield from walk(sub, f"{path}.{k}" if path else k)

    yield from walk(start, prefix)


def describe(s: Mapping) -> str:
    """A setting's help as the CLI shows it: its help, range, unit and default."""
    parts = [s.get("description", "").strip().rstrip(".")] if s.get("description") else []
    unit = f" {s['unit']}" if s.get("unit") else ""
    lo = ("more than", s["exclusiveMinimum"]) if "exclusiveMinimum" in s else ("at least", s.get("minimum"))
    hi = ("less than", s["exclusiveMaximum"]) if "exclusiveMaximum" in s else ("at most", s.get("maximum"))
    rng = " and ".join(f"{w} {_num(v)}" for w, v in (lo, hi) if v is not None)
    if rng:
        parts.append(rng + unit)
    elif unit:
        parts.append(unit.strip())
    if "default" in s:
        parts.append(f"default {_show(s['default'])}")
    return "; ".join(p for p in parts if p)


def _num(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _show(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_show(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    if v is None:
        return "none"
    return json.dumps(v) if isinstance(v, (dict, bool)) else str(v)


#: How deep a `--set` value may nest lists and tables: no setting goes deeper than a few.
MAX_DEPTH = 16


def parse_value(text: str) -> Any:
    """A `--set KEY=VALUE` value: JSON where it parses (numbers, true/false, null, [lists],
    {tables}, "NaN"/"inf" words), else the text itself; refused (ValueError) if it nests lists
    and tables more than `MAX_DEPTH` deep."""
    try:
        value = json.loads(text)
    except RecursionError:
        value = None
        depth = MAX_DEPTH + 1
    except ValueError:
        return text
    else:
        depth, level = 0, [value]
        while level and depth <= MAX_DEPTH:
            level = [x for v in level for x in (v.values() if isinstance(v, dict) else v if isinstance(v, list) else ())]
            depth += 1 if level else 0
    if depth > MAX_DEPTH:
        raise ValueError(f"--set value {text[:20]!r}...: nests lists and tables more than {MAX_DEPTH} deep")
    return value


def nest(path: str, value: Any, into: dict | None = None) -> dict:
    """`{"a": {"b": value}}` for the path `a.b`, merged into `into`."""
    out = {} if into is None else into
    parts = path.split(".")
    d = out
    for p in parts[:-1]:
        d = d.setdefault(p, {})
        if not isinstance(d, dict):
            raise ValueError(f"{path}: {p} is set to a value, not a table")
    d[parts[-1]] = value
    return out
