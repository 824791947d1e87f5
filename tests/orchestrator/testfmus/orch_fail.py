"""Fail: ``y = u`` until ``t >= fail_time``, then the step fails.

``mode`` 0: ``do_step`` logs an error and returns False (pythonfmu 0.7 reports this
as ``fmi2Discard``); ``mode`` 1: ``do_step`` raises ``RuntimeError`` (reported as
``fmi2Fatal``); ``mode`` 2: the process aborts (SIGABRT, as a crash in an FMU's native
code would end it: only for worker processes). The step starting at ``t`` fails when
``t >= fail_time``. ``mode`` 3: no step fails; each from ``fail_time`` on logs an
fmi2Warning instead. ``mode`` 4: no step fails; ``fmi2Terminate`` raises (fmi2Fatal).
``mode`` 5: no step fails; each from ``fail_time`` on sleeps 50 ms (a slow FMU).
"""

import os
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class Fail(Fmi2Slave):
    """Feedthrough ``y = u`` that fails at the step starting at or after ``fail_time``."""

    description = "y = u, fails at t >= fail_time"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.fail_time = 0.5
        self.mode = 0
        self.u = 0.0
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Integer("mode", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.u))

    def terminate(self):
        if self.mode == 4:
            raise RuntimeError("Fail: deliberate failure of fmi2Terminate")

    def do_step(self, current_time, step_size):
        if self.mode == 4:
            return True
        if current_time >= self.fail_time - 1e-12:
            if self.mode == 5:
                time.sleep(0.05)
                return True
            if self.mode == 3:
                self.log(f"Fail: warning at t = {current_time:g} s", Fmi2Status.warning)
                return True
            message = f"Fail: deliberate failure at t = {current_time:g} s"
            if self.mode == 1:
                raise RuntimeError(message)
            if self.mode == 2:
                os.abort()
            self.log(message, Fmi2Status.error)
            return False
        return True
