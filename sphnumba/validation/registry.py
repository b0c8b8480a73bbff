"""The case registry: every module in ``sphnumba.validation.cases`` that defines
``CASES`` (a tuple of ``Case``) contributes its cases, in module-name order."""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache

from . import cases as _cases_pkg
from .case import Case


@cache
def all_cases() -> dict[str, Case]:
    """Name -> Case for every registered case."""
    found: dict[str, Case] = {}
    for info in sorted(pkgutil.iter_modules(_cases_pkg.__path__), key=lambda i: i.name):
        mod = importlib.import_module(f"{_cases_pkg.__name__}.{info.name}")
        for case in getattr(mod, "CASES", ()):
            if case.name in found:
                raise ValueError(f"validation case {case.name!r} is defined twice "
                                 f"(again in {mod.__name__})")
            found[case.name] = case
    return found


def select(names: list[str] | None) -> list[Case]:
    """The named cases (all when ``names`` is empty or None), or a ValueError naming the
    unknown ones and the choices."""
    every = all_cases()
    if not names:
        return list(every.values())
    unknown = [n for n in names if n not in every]
    if unknown:
        raise ValueError(f"unknown validation case(s) {', '.join(unknown)}; available: "
                         f"{', '.join(every)}")
    return [every[n] for n in names]
