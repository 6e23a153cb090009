"""Type-checked reading of TOML tables: every problem is a CaseError with one
sentence naming the file and the key."""

import math
import os
import tomllib

from ..errors import CaseError

REQUIRED = object()


def read_toml(fname):
    """The TOML document of the case file fname (a dict)."""
    if not os.path.isfile(fname):
        raise CaseError(f"{fname}: case file not found")
    try:
        with open(fname, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise CaseError(f"{fname}: not valid TOML ({e})") from None
    except OSError as e:
        raise CaseError(f"{fname}: cannot be read ({e.strerror})") from None


class Reader:
    """Type-checked access to one TOML table; remembers which keys were read."""

    def __init__(self, fname, where, table):
        self.fname, self.where = fname, where
        if not isinstance(table, dict):
            self.fail(f"{where} must be a table")
        self.table = table
        self.seen = set()

    def fail(self, msg):
        raise CaseError(f"{self.fname}: {msg}")

    def key(self, k):
        return f"[{self.where}] {k}" if self.where else k

    def get(self, k, kind, default=REQUIRED, choices=None):
        self.seen.add(k)
        if k not in self.table:
            if default is REQUIRED:
                self.fail(f"missing required key {self.key(k)}")
            return default
        v = self.table[k]
        v = convert(v, kind, lambda m: self.fail(f"{self.key(k)} {m}"))
        if choices is not None and v not in choices:
            self.fail(f"{self.key(k)} must be one of {', '.join(map(repr, choices))} (got {v!r})")
        return v

    def done(self):
        unknown = sorted(set(self.table) - self.seen)
        if unknown:
            allowed = ", ".join(sorted(self.seen))
            self.fail(f"unknown key {self.key(unknown[0])} (allowed keys: {allowed})")


def convert(v, kind, fail):
    if kind is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            fail(f"must be a number (got {v!r})")
        if not math.isfinite(v):
            fail(f"must be finite (got {v!r})")
        return float(v)
    if kind is int:
        if isinstance(v, bool) or not isinstance(v, int):
            fail(f"must be an integer (got {v!r})")
        return v
    if kind is bool:
        if not isinstance(v, bool):
            fail(f"must be true or false (got {v!r})")
        return v
    if kind is str:
        if not isinstance(v, str):
            fail(f"must be a string (got {v!r})")
        return v
    if isinstance(kind, tuple):  # ("list", item_kind, length or None)
        _, item, length = kind
        if not isinstance(v, list):
            fail(f"must be a list (got {v!r})")
        if length is not None and len(v) != length:
            fail(f"must have {length} entries (got {len(v)})")
        return tuple(convert(x, item, fail) for x in v)
    if kind is dict:
        if not isinstance(v, dict):
            fail(f"must be a table (got {v!r})")
        return v
    raise AssertionError(kind)


def pair(kind):
    return ("list", kind, 2)
