"""The MARIN dam break with a box on the floor (Kleefsman et al. 2005; SPHERIC test 2).

K. M. T. Kleefsman, G. Fekken, A. E. P. Veldman, B. Iwanowski, B. Buchner, "A
Volume-of-Fluid based simulation method for wave impact problems", J. Comput. Phys. 206
(2005) 363-393; set up for SPH as SPHERIC validation test 2 (R. Issa, D. Violeau,
"Test-case 2: 3D dambreaking", release 1.1, 2006). Coordinates: x along the tank from
the wall the water runs towards, y across it, z up, origin at that wall's bottom corner.

- tank 3.22 x 1.0 x 1.0 m, open at the top: water splashing over its walls leaves
  the domain and is removed (``Scene(outflow=True)``);
- water 1.228 m long, 1.0 m wide and 0.55 m deep against the far wall (x from 1.992 m),
  at rest, released at t = 0 (the door is not modelled);
- a box 0.161 (x) x 0.403 (y) x 0.161 (z) m on the floor, x from 0.6635 to 0.8245 m,
  centred across the tank; the water hits its face at x = 0.8245 m.

The tank's sides are rounded to whole numbers of spacings (by at most dx/2, so that the
wall lattice closes at the corners, see ``sphnumba.validation.cases.wall_pressure``),
the water to whole numbers of spacings against the far wall (so its depth is 0.55 m
exactly when 0.55 / dx is whole); the box and every probe keep their distance from the
wall at x = 0 and from the tank's centre line.
"""

from __future__ import annotations

import math

from .scene import Fluid, Scene

TANK = (3.22, 1.0, 1.0)  # inner size [m]
WATER_LENGTH = 1.228  # m, against the far wall (x from 1.992 m)
WATER_DEPTH = 0.55  # m
BOX_X = (0.6635, 0.8245)  # m: the box's faces along the tank
BOX_WIDTH = 0.403  # m across the tank, centred
BOX_HEIGHT = 0.161  # m
#: water-height probes H1-H4 [m along x], on the centre line; H4 stands in the reservoir
HEIGHT_PROBES = {"H1": 0.496, "H2": 0.992, "H3": 1.488, "H4": 2.638}
#: pressure sensors P1-P4 on the box's upstream face (x = 0.8245 m), heights [m] above
#: the floor, on the centre line
PRESSURE_PROBES = {"P1": 0.021, "P2": 0.061, "P3": 0.101, "P4": 0.141}


def whole(length: float, dx: float) -> float:
    """``length`` [m] rounded to a whole number (at least one) of spacings ``dx``."""
    return max(1, round(length / dx)) * dx


def tank_size(dx: float) -> tuple[float, float, float]:
    """Inner size of the tank [m] at spacing ``dx`` (see the module docstring)."""
    return tuple(whole(a, dx) for a in TANK)


def centre_line(dx: float) -> float:
    """y [m] of the tank's centre line at spacing ``dx``."""
    return 0.5 * tank_size(dx)[1]


def marin_dam_break(dx: float | None = None, **kw) -> Scene:
    """The MARIN dam break with a box (see the module docstring) at spacing ``dx`` [m]
    (default 0.55 m / 20). Defaults as the other dam breaks: alpha = 0.02 (also against
    the walls); c0 = 10 x Ritter's front speed 2 sqrt(g H) (with H = 0.55 m); outflow on."""
    dx = dx or WATER_DEPTH / 20
    kw.setdefault("fluid", Fluid(alpha=0.02))
    kw.setdefault("max_speed", 2.0 * math.sqrt(9.81 * WATER_DEPTH))
    kw.setdefault("outflow", True)
    s = Scene(dim=3, dx=dx, name="dam-break-obstacle-3d", **kw)
    length, width, height = tank_size(dx)
    s.add_tank(lo=(0.0, 0.0, 0.0), hi=(length, width, height), open=("top",))
    s.add_block(lo=(length - whole(WATER_LENGTH, dx), 0.0, 0.0),
                hi=(length, width, whole(WATER_DEPTH, dx)), hydrostatic=True)
    y = centre_line(dx)
    s.add_obstacle(lo=(BOX_X[0], y - 0.5 * BOX_WIDTH, 0.0),
                   hi=(BOX_X[1], y + 0.5 * BOX_WIDTH, BOX_HEIGHT))
    return s
