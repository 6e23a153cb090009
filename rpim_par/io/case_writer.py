"""Case dicts to TOML: a minimal writer for the tables, arrays of tables and scalars
of a case file (io/case.py reads them back), and variants of a case dict with dotted-key
changes.  Used by the tests and by the postprocess scripts that generate refinement
families; Python's tomllib reads TOML but does not write it."""

import copy


def _value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return repr(int(v))
    if isinstance(v, float):  # also numpy floats (their repr is not TOML)
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def _key(k):
    return k if k.replace("_", "").isalnum() else _value(k)


def dumps(data, prefix=""):
    """A minimal TOML writer for case dicts (tables, arrays of tables, scalars, lists)."""
    lines, tables, arrays = [], [], []
    for k, v in data.items():
        if isinstance(v, dict) and prefix + k not in ("solver.petsc_options",):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_value(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = prefix + _key(k)
        out += f"\n[{name}]\n" + dumps(v, name + ".")
    for k, v in arrays:
        for item in v:
            out += f"\n[[{prefix + _key(k)}]]\n" + dumps(item, prefix + k + ".")
    return out


def variant(data, **changes):
    """Deep copy of a case dict with dotted-key changes, e.g. variant(d, **{"nodes.n": [5, 5]});
    a value of None deletes the key."""
    d = copy.deepcopy(data)
    for dotted, value in changes.items():
        keys = dotted.split(".")
        t = d
        for k in keys[:-1]:
            t = t.setdefault(k, {})
        if value is None:
            t.pop(keys[-1], None)
        else:
            t[keys[-1]] = value
    return d
