"""The hydrostatic validation case with another kernel: what the tank's checks read when
the scene's kernel and smoothing length change (the 2D case runs Wendland C2 at
h = 2 dx, the 3D case the library's cubic spline at h = 1.3 dx; see
``sphnumba.validation.cases.hydrostatic.SCENE_KW``).

Sets the case's scene keywords for ``--dim`` to ``--kernel`` and ``--h-factor`` in this
process, then runs ``benchmarks/case_options.py`` with the remaining arguments (one JSON
line of the case's metrics per resolution). With h = 2 dx the case's bottom fit, between
2h above the floor and 3h below the surface, needs H/dx above 10 (at 12 it spans one row
and reads tens of per cent off; at 10 it is empty and the run stops with numpy's error).
Example, the 3D tank at H/dx = 80 on a card:

    python validation/hydrostatic_kernel.py --dim 3 --kernel wendland_c2 --h-factor 2 \\
        -- --case hydrostatic-3d --solver iisph --resolutions 80 --backend cuda
"""

from __future__ import annotations

import argparse
import pathlib
import sys

from sphnumba.validation.cases import hydrostatic


def main(argv: list[str] | None = None) -> None:
    """Parse the kernel arguments, patch the case's scene keywords, run case_options."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dim", type=int, choices=(2, 3), required=True)
    ap.add_argument("--kernel", required=True, help="cubic_spline or wendland_c2")
    ap.add_argument("--h-factor", type=float, required=True, help="h / dx")
    ap.add_argument("rest", nargs=argparse.REMAINDER,
                    help="after --: the arguments of benchmarks/case_options.py")
    a = ap.parse_args(argv)
    rest = a.rest[1:] if a.rest[:1] == ["--"] else a.rest
    hydrostatic.SCENE_KW[a.dim] = dict(kernel=a.kernel, h_factor=a.h_factor)
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
    import case_options

    sys.argv = ["case_options.py", *rest]
    case_options.main()


if __name__ == "__main__":
    main()
