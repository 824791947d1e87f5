"""Exception hierarchy of the orchestrator.

Every message names the file, element, component and variable it is about. The CLI
prints ``str(error)`` without a traceback for each of these and exits non-zero.
"""

from __future__ import annotations


class SspError(Exception):
    """Base class of every error the orchestrator reports to its user."""


class SspWarning(UserWarning):
    """Something the package asks for that the run ignores, as the SSP standard says (a
    parameter name of a binding that matches no variable). :func:`orchestrator.loader.load`
    issues one per item of ``SystemConfig.warnings``; the CLI prints them as
    ``warning: ...``."""


class PackageError(SspError):
    """The SSP package itself is unusable: not a zip or folder, unsafe entries, too large."""


class SystemStructureError(SspError):
    """The system structure is invalid. ``problems`` lists every problem found, in file order."""

    def __init__(self, problems: list[str], source: str = "",
                 what: str = "the system structure"):
        self.problems = list(problems)
        self.source = source
        head = f"{source}: " if source else ""
        n = len(self.problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        plural = "s" if n != 1 else ""
        super().__init__(f"{head}{n} problem{plural} in {what}:\n{lines}")


class SimulationError(SspError):
    """A run failed after the FMUs were instantiated (an FMU returned Discard/Error or raised).

    ``component`` and ``time`` say where; ``log`` holds the FMU's log messages.
    """

    def __init__(self, message: str, component: str | None = None, time: float | None = None,
                 log: list[str] | None = None):
        self.message = message
        self.component = component
        self.time = time
        self.log = list(log or [])
        text = message
        if self.log:
            text += "\nFMU log:\n" + "\n".join(f"  {m}" for m in _collapsed(self.log)[-20:])
        super().__init__(text)


def _collapsed(lines: list[str]) -> list[str]:
    """``lines`` with each run of one repeated line shown once, with its count."""
    out: list[str] = []
    count = 0
    for k, line in enumerate(lines):
        count += 1
        if k + 1 == len(lines) or lines[k + 1] != line:
            out.append(line if count == 1 else f"{line} [{count} times]")
            count = 0
    return out


class Interrupted(SimulationError):
    """The run was stopped on request (:func:`orchestrator.master.request_stop`, which the
    command line calls on SIGINT and SIGTERM); ``reason`` names the signal."""

    def __init__(self, message: str, reason: str = ""):
        super().__init__(message)
        self.reason = reason


class PlacementError(SspError, ValueError):
    """A placement names an unknown component or a process outside ``0..jobs-1``."""
