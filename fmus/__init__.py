"""FMUs of the cooperative-robot study.

Inside an FMU, ``resources/`` holds the slave module (``coop_*.py``) beside copies of the
packages ``robotics`` and ``fmus``. In a host process every FMU of the project shares these
packages through ``sys.modules``: the first FMU that imports one supplies it, and its folder
may be deleted while the process goes on (fmpy's ``simulate_fmu`` deletes its extraction
after each run). A slave module therefore calls :func:`own_bundle` before its other
imports, and reads its data from the folder it returns.

Every slave file must also survive being run again: pythonfmu 0.7 runs an FMU's slave
file anew on each ``fmi2Instantiate``, in the module object of the process's first
instantiation of that FMU, whose ``__file__`` keeps naming the folder of that first
extraction, which may have been deleted since. What a slave file computes at module level
from its bundle (a default read from the trajectory table) therefore goes through
:func:`once`: computed by the first run, while its folder exists, and reused after.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

__all__ = ["own_bundle", "default_table", "once"]

T = TypeVar("T")
_ONCE: dict[str, object] = {}


def once(key: str, compute: Callable[[], T]) -> T:
    """``compute()`` the first time ``key`` is asked for in this process, the same value
    after: every instance shares it, so it is never changed in place (a tuple, or arrays
    that are copied where used)."""
    if key not in _ONCE:
        _ONCE[key] = compute()
    return _ONCE[key]  # type: ignore[return-value]


def own_bundle(module_file: str) -> Path:
    """The bundle root of a module of an FMU, its packages made reachable.

    Appends the root's ``robotics`` and ``fmus`` folders to the search paths of those
    packages when another FMU already supplied them, so that a module not imported yet is
    found in this FMU even if the other FMU's folder is gone.

    Parameters
    ----------
    module_file : str
        ``__file__`` of the calling module: ``resources/coop_*.py`` or
        ``resources/fmus/<folder>/<module>.py`` in an FMU; the same paths under the
        repository root in a checkout.

    Returns
    -------
    Path
        The folder holding ``robotics/`` and ``fmus/`` (``resources/`` in an FMU).
    """
    here = Path(module_file).resolve().parent
    # resources/ itself, or the root above fmus/<folder>/; a slave file run again from a
    # deleted folder (see the module docstring) gets that folder back, nothing above it.
    root = here if (here / "robotics").is_dir() or here.parent.name != "fmus" \
        else here.parents[1]
    for name in ("robotics", "fmus"):
        package = sys.modules.get(name)
        own = root / name
        if package is not None and str(own) not in package.__path__ and own.is_dir():
            package.__path__.append(str(own))
    return root


def default_table(root: Path) -> Path:
    """The default trajectory table bundled under ``root`` (see :func:`own_bundle`)."""
    return root / "robotics" / "data" / "default_trajectory.csv"
