"""Checks for the fields of a scene file: each names the field's dotted path, its value and
what is allowed, raising SceneFileError; and the size bounds (Limits) applied before
anything is built."""

from __future__ import annotations

import difflib
import json
import math
import os
from dataclasses import dataclass
from typing import Any

from .scene import SceneError

#: the value of a field that is absent
MISSING: Any = type("Missing", (), {"__repr__": lambda self: "<missing>"})()


@dataclass(frozen=True)
class Limits:
    """Size bounds checked before anything is built.

    max_particles: fluid + wall particles implied by dx and the geometry; max_cells: cells
    of the neighbour grid over the domain box; max_file_bytes: size of the file;
    max_items: entries of any array (blocks, tanks, ...); max_string: characters of a string.
    """

    max_particles: int = 100_000_000
    max_cells: int = 2**28
    max_file_bytes: int = 1_000_000
    max_items: int = 1000
    max_string: int = 1000


DEFAULT_LIMITS = Limits()


class SceneFileError(SceneError):
    """A scene file is invalid: the message names the file, field, value and what is allowed.

    Attributes: ``field`` (dotted path or None for the whole file), ``value`` (``MISSING``
    when absent), ``problem`` (what is allowed), ``file`` (path or None).
    """

    def __init__(self, field: str | None, value: Any, problem: str, file: str | None = None):
        self.field, self.value, self.problem, self.file = field, value, problem, file
        where = f"{file}: " if file else ""
        if field is None:
            msg = f"{where}{problem}"
        elif value is MISSING:
            msg = f"{where}{field} is missing: {problem}"
        else:
            msg = f"{where}{field} = {show(value)}: {problem}"
        super().__init__(msg)

    def in_file(self, file: str | os.PathLike) -> SceneFileError:
        """The same error, its message naming ``file``."""
        return type(self)(self.field, self.value, self.problem, str(file))


class SceneFeatureUnsupported(SceneFileError):
    """The file is valid but asks for something this version's Scene cannot hold."""


def show(v: Any, depth: int = 0) -> str:
    """Short, safe text of a value from a file (bounded length, any size of number)."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        if v.bit_length() > 200:
            return f"<an integer of {int(v.bit_length() * math.log10(2)) + 1} digits>"
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v[:60], ensure_ascii=False) + ("..." if len(v) > 60 else "")
    if isinstance(v, (list, tuple)):
        if depth >= 2:
            return f"[<{len(v)} items>]"
        items = ", ".join(show(x, depth + 1) for x in v[:4])
        return "[" + items + (f", ... ({len(v)} items)" if len(v) > 4 else "") + "]"
    if isinstance(v, dict):
        keys = ", ".join(show(k, 2) for k in list(v)[:6])
        return "{table with keys " + keys + (", ..." if len(v) > 6 else "") + "}"
    return f"<{type(v).__name__} {str(v)[:60]}>"


# -- field checks (each returns the normalised value or raises SceneFileError) ----------
def is_number(v) -> bool:
    """Whether ``v`` is an int or float (booleans are not numbers here)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _rule(lo, hi, lo_open, hi_open) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return ""


def real(path: str, v, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
    """``v`` as a finite float within the bounds, else SceneFileError naming ``path``."""
    rule = _rule(lo, hi, lo_open, hi_open)
    want = f"must be a finite number {rule}".rstrip() + (f" [{unit}]" if unit else "")
    if not is_number(v):
        raise SceneFileError(path, v, want)
    try:
        x = float(v)
    except OverflowError:
        raise SceneFileError(path, v, f"is too large for a float; {want}") from None
    if not math.isfinite(x):
        raise SceneFileError(path, v, want)
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise SceneFileError(path, v, want)
    if hi is not None and (x > hi or (hi_open and x == hi)):
        raise SceneFileError(path, v, want)
    return x


def integer(path: str, v, lo: int | None = None, hi: int | None = None) -> int:
    """``v`` as an int within [lo, hi], else SceneFileError naming ``path``."""
    want = f"must be an integer {_rule(lo, hi, False, False)}".rstrip()
    if not isinstance(v, int) or isinstance(v, bool):
        raise SceneFileError(path, v, want)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise SceneFileError(path, v, want)
    return v


def boolean(path: str, v) -> bool:
    """``v`` if it is a boolean, else SceneFileError naming ``path``."""
    if not isinstance(v, bool):
        raise SceneFileError(path, v, "must be true or false")
    return v


def string(path: str, v, limits: Limits = DEFAULT_LIMITS, empty: bool = False) -> str:
    """``v`` if it is a string of bounded length, else SceneFileError naming ``path``."""
    if not isinstance(v, str):
        raise SceneFileError(path, v, "must be a string")
    if len(v) > limits.max_string:
        raise SceneFileError(path, v, f"is {len(v)} characters long; at most "
                                      f"{limits.max_string} allowed")
    if not empty and not v.strip():
        raise SceneFileError(path, v, "must not be empty")
    return v


def choice(path: str, v, options) -> str:
    """``v`` if it is one of ``options``, else SceneFileError naming ``path``."""
    options = list(options)
    if isinstance(v, str) and v in options:
        return v
    hint = ""
    if isinstance(v, str):
        close = difflib.get_close_matches(v[:100], options, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise SceneFileError(path, v, f"must be one of {', '.join(map(repr, options))}{hint}")


def vector(path: str, v, n: int, why: str = "", nonzero: bool = False,
           bound: float | None = None) -> tuple[float, ...]:
    """``v`` as a tuple of ``n`` finite floats (each |x| <= bound), else SceneFileError."""
    want = f"must be a list of {n} finite numbers{why}"
    if not isinstance(v, (list, tuple)):
        raise SceneFileError(path, v, want)
    if len(v) != n:
        raise SceneFileError(path, v, f"has {len(v)} components; {want}")
    out = tuple(real(f"{path}[{i}]", x, -bound if bound else None, bound)
                for i, x in enumerate(v))
    if nonzero and not any(out):
        raise SceneFileError(path, v, "must not be the zero vector (it gives a direction)")
    return out


class Table:
    """A table of the file with its dotted path; unknown keys are rejected on entry."""

    def __init__(self, data, path: str, keys, what: str = "a table"):
        if not isinstance(data, dict):
            raise SceneFileError(path or "the file", data, f"must be {what}")
        keys = list(keys)
        for k in data:
            if k not in keys:
                at = f"{path}.{k}" if path else str(k)
                close = difflib.get_close_matches(str(k)[:100], keys, n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                where = path or "the top level"
                raise SceneFileError(at[:200], data[k], f"unknown key ({hint}{where} takes: "
                                                        f"{', '.join(keys)})")
        self.d, self.path = data, path

    def at(self, key: str) -> str:
        """Dotted path of ``key`` in this table."""
        return f"{self.path}.{key}" if self.path else key

    def get(self, key: str, default=None, required: str = ""):
        """The value (JSON null counts as absent); ``required`` says what is needed."""
        v = self.d.get(key)
        if v is None:
            if required:
                raise SceneFileError(self.at(key), MISSING, required)
            return default
        return v

    def tables(self, key: str, keys, limits: Limits) -> list[Table]:
        """The array of tables under ``key`` (empty if absent), each taking ``keys``."""
        v = self.d.get(key)
        if v is None:
            return []
        toml_form = f"[[{self.at(key)}]]"
        if not isinstance(v, list):
            raise SceneFileError(self.at(key), v, f"must be an array of tables ({toml_form} "
                                                  "in TOML, a list of objects in JSON)")
        if len(v) > limits.max_items:
            raise SceneFileError(self.at(key), v, f"has {len(v)} entries; at most "
                                                  f"{limits.max_items} allowed")
        return [Table(x, f"{self.at(key)}[{i}]", keys, f"a table ({toml_form})")
                for i, x in enumerate(v)]

    def table(self, key: str, keys) -> Table | None:
        """The table under ``key`` taking ``keys``, or None if absent."""
        v = self.d.get(key)
        return None if v is None else Table(v, self.at(key), keys, f"a table ([{self.at(key)}])")
