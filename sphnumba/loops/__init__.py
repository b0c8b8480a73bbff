"""Per-particle loop bodies (neighbour gathers), written once for both backends.

A body is ``body(i, ...)``: it reads what it needs and writes only slot ``i`` of
its outputs. ``sphnumba.cpu`` wraps it in a ``prange`` loop, ``sphnumba.cuda`` in
a one-thread-per-particle kernel.
"""
