"""Generate the loop skeleton that runs a per-particle body over ``n`` particles.

Both backends wrap the same body object; only the few generated lines differ
(``prange`` on the CPU, one thread per particle on CUDA). The skeleton takes
the body's own argument names, so a launcher is called exactly like the body
with ``i`` replaced by ``n``.
"""

from __future__ import annotations

import inspect


def body_arguments(body) -> list[str]:
    """Argument names of a compiled body after its leading ``i``."""
    fn = getattr(body, "py_func", body)
    names = list(inspect.signature(fn).parameters)
    if not names or names[0] != "i":
        raise TypeError(f"loop body {fn.__name__} must take the particle index i first")
    return names[1:]


def skeleton_source(name: str, args: list[str], header: list[str], call: str) -> str:
    """Source of ``def name(n, *args)`` whose per-particle line is ``call``."""
    sig = ", ".join(["n", *args])
    lines = [f"def {name}({sig}):", *("    " + h for h in header), "        " + call]
    return "\n".join(lines) + "\n"
