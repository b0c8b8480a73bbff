"""Neighbour search: grid description, Morton order, traversal helpers."""

from .grid import STRATEGIES, Grid

__all__ = ["Grid", "STRATEGIES"]
