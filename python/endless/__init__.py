"""endless: cable-driven parallel robot analysis on numpy arrays.

The C++ host library of this project (the one behind the `endless` CLI), bound with
nanobind: robots, orientation sets, per-pose force distribution, vectorised evaluation with
the GIL released, workspaces, interference and robot images. SI units: m, rad, N, N m.
Guide: docs/python.md.
"""

from ._endless import *  # noqa: F401,F403
from ._endless import METHODS, Error, InputError  # noqa: F401

__version__ = "0.1.0"
