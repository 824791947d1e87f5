"""Helpers of the FMU tests: the model list, an fmpy runner and a Python slave driver."""

from __future__ import annotations

import itertools
from ctypes import byref
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

from fmus.build import class_name, discover

#: Message list of each runner, by the componentEnvironment of its callbacks.
_MESSAGES: dict[int, list[tuple[int, str]]] = {}
_KEYS = itertools.count(1)


def _logger(env, _name, status, _category, message):
    _MESSAGES.setdefault(env or 0, []).append((status, message.decode("utf-8")))

#: Model name -> slave script, for every FMU of the project.
SCRIPTS = {class_name(s) or s.stem: s for s in discover()}
#: The FMUs this test folder owns (the controllers have their own tests).
OWN_MODELS = ["Signals", "IRB6", "IRB2000", "BeamContact", "Trajectory"]


class FmuRunner:
    """One fmpy co-simulation instance with named access and a captured log.

    Parameters
    ----------
    path : Path
        The FMU.
    unzip_dir : Path
        Where it was extracted (shared by all instances of the FMU).
    instance_name : str
        FMI instance name.
    """

    def __init__(self, path: Path, unzip_dir: Path, instance_name: str = "instance"):
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        # fmpy's logger proxy keeps one Python logger per process (the last one given):
        # every runner's callbacks name their message list by componentEnvironment.
        self._key = next(_KEYS)
        _MESSAGES[self._key] = self.messages
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.componentEnvironment = self._key
        self._callbacks.logger = fmi2CallbackLoggerTYPE(_logger)
        from fmpy import calloc, free

        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._callbacks))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.time = 0.0

    def vr(self, name: str) -> int:
        """Value reference of variable ``name`` (KeyError names it)."""
        return self.vars[name].valueReference

    def set(self, values: dict) -> None:
        """Set Real, Integer or String variables by name."""
        for name, value in values.items():
            if self.vars[name].type == "String":
                self.fmu.setString([self.vr(name)], [str(value)])
            elif self.vars[name].type == "Integer":
                self.fmu.setInteger([self.vr(name)], [int(value)])
            else:
                self.fmu.setReal([self.vr(name)], [float(value)])

    def get(self, *names: str) -> list[float]:
        """Real values of ``names``."""
        return self.fmu.getReal([self.vr(n) for n in names])

    def vector(self, base: str, n: int) -> list[float]:
        """Real values of ``base[1]`` .. ``base[n]``."""
        return self.get(*[f"{base}[{i + 1}]" for i in range(n)])

    def init(self, start_values: dict | None = None, start_time: float = 0.0) -> FmuRunner:
        """setupExperiment, enter initialization, set ``start_values``, exit initialization."""
        self.time = start_time
        self.fmu.setupExperiment(startTime=start_time)
        self.fmu.enterInitializationMode()
        self.set(start_values or {})
        self.fmu.exitInitializationMode()
        return self

    def step(self, h: float, n: int = 1) -> None:
        """``n`` steps of size ``h``, time from an integer counter."""
        t0 = self.time
        for k in range(n):
            self.fmu.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)
        self.time = t0 + n * h

    def outputs(self) -> list[str]:
        """Names of the output variables, in modelDescription order."""
        return [v.name for v in self.md.modelVariables if v.causality == "output"]

    def inputs(self) -> list[str]:
        """Names of the input variables, in modelDescription order."""
        return [v.name for v in self.md.modelVariables if v.causality == "input"]

    def free(self) -> None:
        """Terminate and free the instance, unless it reported fmi2Fatal.

        After fmi2Fatal FMI 2.0 allows no further call, and pythonfmu 0.7 has already
        released its Python objects: freeing again corrupts the interpreter (a crash at a
        later garbage collection). Such an instance is deliberately leaked.
        """
        if any(status == 4 for status, _ in self.messages):
            return
        try:
            self.fmu.terminate()
        except FMICallException:
            pass
        self.fmu.freeInstance()


class PySlave:
    """A slave class instantiated directly in Python, with named access (no FMI layer)."""

    def __init__(self, cls, params: dict | None = None, start_time: float = 0.0,
                 init: bool = True):
        self.slave = cls(instance_name="python")
        self.vr = {v.name: vr for vr, v in self.slave.vars.items()}
        self.slave.setup_experiment(start_time)
        self.slave.enter_initialization_mode()
        self.set(params or {})
        if init:
            self.slave.exit_initialization_mode()

    def set(self, values: dict) -> None:
        """Set variables by name (str values go to String variables)."""
        from pythonfmu import Integer

        for name, value in values.items():
            vr = self.vr[name]
            if isinstance(value, str):
                self.slave.set_string([vr], [value])
            elif isinstance(self.slave.vars[vr], Integer):
                self.slave.set_integer([vr], [int(value)])
            else:
                self.slave.set_real([vr], [float(value)])

    def set_vector(self, base: str, values) -> None:
        """Set ``base[1]`` .. ``base[n]``."""
        self.set({f"{base}[{i + 1}]": v for i, v in enumerate(values)})

    def get(self, *names: str) -> list[float]:
        """Real values by name."""
        return self.slave.get_real([self.vr[n] for n in names])

    def vector(self, base: str, n: int):
        """``base[1]`` .. ``base[n]`` as a numpy array."""
        import numpy as np

        return np.array(self.get(*[f"{base}[{i + 1}]" for i in range(n)]))

    def messages(self) -> list[str]:
        """Log messages queued so far (and clear the queue)."""
        msgs = [m.msg for m in self.slave.log_queue]
        self.slave.log_queue.clear()
        return msgs
