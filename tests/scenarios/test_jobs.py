"""The cooperative system stepped in two processes (``jobs = 2``) equals one process."""

from __future__ import annotations

import os

import numpy as np
import pytest

from orchestrator import build, parallel
from orchestrator.record import read_csv
from orchestrator.run import run
from scenarios.experiments import all_experiments, experiment, placement

pytestmark = pytest.mark.skipif(os.name != "posix", reason="workers need POSIX")


@pytest.mark.parametrize("name", ["admittance_fref0_pulse", "direct_force_fref_varying",
                                  "position_fref0_pulse"])
def test_two_processes_give_the_rows_of_one(ssp_package, name):
    # Feedback through every component: any value crossing the processes late or early
    # would show within the 0.3 s.
    exp = experiment(name)
    expected = run(ssp_package, ssd=exp.ssd, stop_time=0.3)
    result = run(ssp_package, ssd=exp.ssd, stop_time=0.3, jobs=2,
                 placement=placement(2, exp.scheme))
    assert result.dtype.names == expected.dtype.names
    for column in expected.dtype.names:
        assert np.array_equal(result[column], expected[column]), column
    # A second run takes the pool the first one left idle: the same rows again.
    kept = {w.process.pid for pool in parallel._IDLE for w in pool.workers}
    assert kept
    again = run(ssp_package, ssd=exp.ssd, stop_time=0.3, jobs=2,
                placement=placement(2, exp.scheme))
    assert {w.process.pid for pool in parallel._IDLE for w in pool.workers} == kept
    for column in expected.dtype.names:
        assert np.array_equal(again[column], expected[column]), column
    parallel.close_idle_pools()
    assert not parallel._POOLS
    assert build.live_instance_count() == 0


def test_every_experiment_has_a_complete_placement_for_two_processes(ssp_package):
    from orchestrator.loader import load

    for exp in all_experiments():
        config = load(ssp_package, exp.ssd)
        try:
            assert set(placement(2, exp.scheme)) == set(config.components), exp.name
        finally:
            config.close()
    assert placement(1) is None and placement(3) is None


def test_scenarios_run_with_two_jobs_writes_what_one_job_writes(ssp_package, tmp_path):
    from scenarios.__main__ import main

    for jobs in (1, 2):
        assert main(["run", "position_fref0", "--ssp", str(ssp_package), "--out",
                     str(tmp_path / str(jobs)), "--jobs", str(jobs), "--no-animation"]) == 0
    assert (tmp_path / "1" / "position_fref0.csv").read_bytes() == \
        (tmp_path / "2" / "position_fref0.csv").read_bytes()
    assert read_csv(tmp_path / "2" / "position_fref0.csv")["time"][-1] == pytest.approx(8.0)
