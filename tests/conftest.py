"""Session hooks of the whole test suite.

The test process loads pythonfmu FMUs, whose binary uses freed memory in its exit-time
teardown and can abort the process after the last test (exit status 134 in place of
pytest's; :mod:`orchestrator.process`). When pytest owns the process (the ``pytest``
command, ``python -m pytest``), the session therefore ends with
:func:`orchestrator.process.exit_process` and pytest's final exit status, after every
other plugin has finished; ``pytest.main()`` called from a program returns as usual.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

_SESSION: list = []


def _pytest_owns_the_process() -> bool:
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    if spec is not None and spec.name in ("pytest", "pytest.__main__"):
        return True
    return Path(sys.argv[0]).name in ("pytest", "py.test")


def pytest_sessionstart(session):
    _SESSION.append(session)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if _SESSION and _pytest_owns_the_process() and not hasattr(config, "workerinput"):
        from orchestrator.process import exit_process

        exit_process(int(_SESSION[-1].exitstatus))


#: The modules whose per-step functions have compiled versions (robotics/compiled.py).
COMPILED_USERS = ("irb2000", "irb6", "frames", "plant", "wrench")


@pytest.fixture(params=["compiled", "python"])
def both_kernels(request, monkeypatch):
    """Run a test with the compiled kernels (robotics/_kernels.c) and with the Python code
    they replace: the modules that use it as ``autouse`` check both against their
    independent expectations (the compiled run is skipped without the module, which
    tests/test_compiled.py reports as a broken install)."""
    import importlib

    modules = [importlib.import_module(f"robotics.{name}") for name in COMPILED_USERS]
    if request.param == "python":
        for module in modules:
            monkeypatch.setattr(module, "_C", None)
    elif any(module._C is None for module in modules):
        pytest.skip("robotics._kernels is not built")
    return request.param
