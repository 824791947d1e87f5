"""The compiled per-step kernels (``robotics/_kernels.c``), when they can be used.

``robotics._kernels`` holds C versions of the plain-float functions the FMUs call every
step: the IRB 2000's forward kinematics, IK and joint rates and the controllers' chain
after the law (:mod:`robotics.irb2000`, :mod:`robotics.forcectl`), the IRB 6's forward
kinematics (:mod:`robotics.irb6`), quaternions and rotation rows
(:mod:`robotics.frames`), the beam's contact displacement (:mod:`robotics.wrench`) and the
joint plants' step (:mod:`robotics.plant`). Each makes
its Python function's floating-point operations in the same order, so it returns the same
bits; the Python function stays the reference, and runs whenever the C one hands the call
back (it returns None for anything the Python code treats otherwise: a value that is not
a finite float, a sequence of another length, a case that raises).

Each of irb2000, irb6, frames, plant and wrench keeps the compiled module in its global
``_C`` (None: the Python code runs; forcectl uses irb2000's), so that a test can switch
one path off. ``ROBOTICS_PURE_PYTHON`` is read when those modules are imported: set later
in a process that has imported them, it changes nothing there.
"""

from __future__ import annotations

import os
from types import ModuleType

__all__ = ["VERSION", "module"]

#: The version of ``robotics/_kernels.c`` this package was written for.
VERSION = 3


def module() -> ModuleType | None:
    """``robotics._kernels``, or None when it is not built (an install without a C
    compiler), was built from another version of the source, or the environment sets
    ``ROBOTICS_PURE_PYTHON=1``."""
    if os.environ.get("ROBOTICS_PURE_PYTHON", "") not in ("", "0"):
        return None
    try:
        from robotics import _kernels
    except ImportError:
        return None
    return _kernels if getattr(_kernels, "VERSION", None) == VERSION else None
