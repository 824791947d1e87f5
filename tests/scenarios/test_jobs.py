"""The cooperative system stepped in two processes (``jobs = 2``) equals one process."""

from __future__ import annotations

import os

import numpy as np
import pytest

from orchestrator import build, parallel
from orchestrator.run import run
from scenarios.experiments import placement


@pytest.mark.skipif(os.name != "posix", reason="workers need POSIX")
@pytest.mark.parametrize("ssd", ["admittance_fref0_pulse.ssd", "direct_force_fref_varying.ssd"])
def test_two_processes_give_the_rows_of_one(ssp_package, ssd):
    # Feedback through every component: any value crossing the processes late or early
    # would show within the 0.3 s.
    expected = run(ssp_package, ssd=ssd, stop_time=0.3)
    result = run(ssp_package, ssd=ssd, stop_time=0.3, jobs=2,
                 placement=placement(2))
    assert result.dtype.names == expected.dtype.names
    for name in expected.dtype.names:
        assert np.array_equal(result[name], expected[name]), name
    assert not parallel._POOLS
    assert build.live_instance_count() == 0
