"""endless: cable-driven parallel robot analysis on numpy arrays.

The C++ host library of this project (the one behind the `endless` CLI), bound with
nanobind: robots, orientation sets, per-pose force distribution, vectorised evaluation with
the GIL released, workspaces, interference and robot images. SI units: m, rad, N, N m.
Guide: docs/python.md.
"""

import functools as _functools

import numpy as _np

from . import _endless
from ._endless import *  # noqa: F401,F403
from ._endless import METHODS, Error, InputError  # noqa: F401

__version__ = "0.1.0"


def _array_argument(fn, name):
    """fn with its argument `name` (the second) passed through numpy.asarray, so that lists
    are taken too (the bindings take arrays only; a float64 array passes unchanged), and a
    shape other than (N, 3) is an InputError."""
    def as_positions(value):
        a = _np.asarray(value, dtype=_np.float64)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(f"{name}: expected an (N, 3) array [m], found shape {a.shape}")
        return a

    @_functools.wraps(fn)
    def call(robot, *args, **kwargs):
        if name in kwargs:
            kwargs[name] = as_positions(kwargs[name])
        elif args:
            args = (as_positions(args[0]),) + args[1:]
        return fn(robot, *args, **kwargs)
    return call


for _fn, _arg in (("evaluate_many", "positions"), ("margin_many", "positions"),
                  ("lengths_many", "positions"), ("in_workspace", "positions"),
                  ("cable_clearance", "points")):
    globals()[_fn] = _array_argument(getattr(_endless, _fn), _arg)
