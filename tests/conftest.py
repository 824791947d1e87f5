"""Session hooks of the whole test suite.

The test process loads pythonfmu FMUs, whose binary uses freed memory in its exit-time
teardown and can abort the process after the last test (exit status 134 in place of
pytest's; :mod:`orchestrator.process`). The session therefore ends with
:func:`orchestrator.process.exit_process` and pytest's own exit status, after every
other plugin has finished.
"""

from __future__ import annotations

import pytest

_STATUS: list[int] = []


def pytest_sessionfinish(session, exitstatus):
    _STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if _STATUS and not hasattr(config, "workerinput"):  # not in an xdist worker
        from orchestrator.process import exit_process

        exit_process(_STATUS[-1])
