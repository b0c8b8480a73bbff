"""PySPH's ``dam_break_2d`` example set to the Martin & Moyce (1952) n^2 = 2 column of the
``dam-break-2d`` validation case. Run with PySPH's own interpreter, never imported by
sphnumba (PySPH need not be installed beside it)::

    /path/to/pysph-venv/bin/python pysph_dam_break_2d.py --dx 0.05 --tf 0.77 -d OUT

What it changes in the example, nothing else (scheme, kernel, viscosity, walls, time
stepping stay PySPH's):

* ``--dx``: the example builds its particles with the particle mass and smoothing length
  of its default dx = 0.03 (module constants), whatever ``--dx`` says; here both follow
  ``--dx`` (m = rho0 dx^2, h = hdx dx).
* the column: ``a / dx`` columns by ``2 a / dx`` rows on a lattice of spacing dx, a = 0.5
  m as in sphnumba's case (the example's 1 m x 2 m block, made with ``int(L / dx) + 1``
  points across its length, is one spacing wider and higher: n^2 = 2 only approximately),
  and the speed of sound c0 = 10 sqrt(2 g 2a) of that column (the example's formula).
* the tank: 6a long and 3a high as sphnumba's (the example's 4 m tank ends before the
  last tabulated front points Z = 3.89 and 4.11), its base starting at the left wall x = 0
  as in the example.
"""

import os
import sys

# this file's folder holds sphnumba modules; none of them may shadow PySPH's
if sys.path and os.path.abspath(sys.path[0]) == os.path.dirname(os.path.abspath(__file__)):
    sys.path.pop(0)

import numpy as np  # noqa: E402
from pysph.examples import dam_break_2d as example  # noqa: E402
from pysph.tools import geometry  # noqa: E402

A = 0.5  # column width [m]
TANK_LENGTH, TANK_HEIGHT = 6 * A, 3 * A


def _block(dx, length, height, center):
    """The column: lattice of spacing dx filling [0, a] x [0, 2a] (before the example's
    own shift by dx off the wall particles)."""
    n_x, n_y = round(A / dx), round(2 * A / dx)
    x, y = np.meshgrid(np.arange(n_x) * dx, np.arange(n_y) * dx, indexing="ij")
    return x.ravel(), y.ravel()


def _tank(dx, length, height, base_center, num_layers, **kw):
    return geometry.get_2d_tank(dx=dx, length=TANK_LENGTH, height=TANK_HEIGHT,
                                base_center=[0.5 * TANK_LENGTH, 0.0], num_layers=num_layers,
                                **kw)


class MartinMoyceDamBreak(example.DamBreak2D):
    """The example with its particle mass, smoothing length, column and tank set as the
    module docstring says."""

    def consume_user_options(self):
        super().consume_user_options()
        n = A / self.dx
        if abs(n - round(n)) > 1e-6:
            sys.exit(f"--dx must divide a = {A} m (a/dx = {n:g})")
        example.dx = self.dx
        example.h = self.hdx * self.dx
        example.m = self.dx**2 * example.ro
        example.get_2d_block = _block
        example.get_2d_tank = _tank


if __name__ == "__main__":
    # read by the example when it builds its scheme, before the options are parsed
    example.fluid_column_width, example.fluid_column_height = A, 2 * A
    example.vref = np.sqrt(2 * example.g * 2 * A)
    example.co = 10.0 * example.vref
    app = MartinMoyceDamBreak()
    app.run()
