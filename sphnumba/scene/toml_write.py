"""A small TOML writer for plain data: tables of strings, booleans, integers, finite floats
and arrays of them, nested tables and arrays of tables (all a scene file holds).

Floats are written with ``repr``, which Python guarantees to read back as the same float,
so a file written here parses (``tomllib``) to exactly the data it was made from.
"""

from __future__ import annotations

import math
import re

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
            "\r": "\\r"}


def toml_string(s: str) -> str:
    """``s`` as a TOML basic string (control characters escaped)."""
    out = []
    for ch in s:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_key(k: str) -> str:
    """``k`` bare when TOML allows it, else quoted."""
    return k if _BARE_KEY.fullmatch(k) else toml_string(k)


def toml_value(v) -> str:
    """One TOML value (inline form for arrays and tables)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write the non-finite number {v!r} to a scene file")
        return repr(v)
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write a {type(v).__name__} to TOML: {v!r:.80}")


def _is_table_array(v) -> bool:
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def _emit(lines: list[str], d: dict, prefix: str, comments: dict[str, str], cpath: str) -> None:
    for k, v in d.items():
        if isinstance(v, dict) or _is_table_array(v):
            continue
        line = f"{toml_key(k)} = {toml_value(v)}"
        note = comments.get(f"{cpath}{k}")
        lines.append(f"{line}  # {note}" if note else line)
    for k, v in d.items():
        name = f"{prefix}{toml_key(k)}"
        if isinstance(v, dict):
            lines += ["", f"[{name}]"]
            _emit(lines, v, f"{name}.", comments, f"{cpath}{k}.")
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{name}]]"]
                _emit(lines, item, f"{name}.", comments, f"{cpath}{k}.")


def dumps_toml(data: dict, header: str = "", comments: dict[str, str] | None = None) -> str:
    """TOML text of ``data``. ``header`` lines become leading ``#`` comments; ``comments``
    maps a dotted key (array indices left out, e.g. ``"blocks.lo"``) to a trailing comment."""
    lines = [f"# {h}".rstrip() for h in header.splitlines()] if header else []
    if lines:
        lines.append("")
    _emit(lines, data, "", comments or {}, "")
    return "\n".join(lines) + "\n"
