"""Jacobi steps in worker processes (``jobs > 1``, :mod:`orchestrator.parallel`).

The oracle is the sequential master: the same package run with ``jobs = 1`` gives the
same rows to the bit, and a failure gives the same message and keeps the same rows.
"""

from __future__ import annotations

import mmap
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import sspwriter as w
from test_run import IN, OUT, package

from orchestrator import build, parallel
from orchestrator.errors import Interrupted, SimulationError, SspError
from orchestrator.master import Master, clear_stop_request, request_stop
from orchestrator.record import MemoryObserver, read_csv
from orchestrator.run import run

pytestmark = [pytest.mark.skipif(os.name != "posix", reason="workers need POSIX"),
              # Three processes on two cores, on purpose: the warning is the run's to give.
              pytest.mark.filterwarnings("ignore:.* processes on .* cores:UserWarning")]

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def workers(monkeypatch):
    """Every worker process started during the test (to check that each one ended); no
    idle pool of an earlier test is reused."""
    parallel.close_idle_pools()
    started = []
    original = parallel._Worker.__init__

    def recording(self, index):
        original(self, index)
        started.append(self.process)
    monkeypatch.setattr(parallel._Worker, "__init__", recording)
    yield started
    parallel.close_idle_pools()
    for process in started:
        if process.poll() is None:
            process.kill()


def assert_all_ended(started, kept: bool | None = None):
    """Every worker ended, or waits idle for a next run and ends when asked to; ``kept``:
    the run's pool was kept for a next run (True) or closed (False)."""
    assert started, "no worker process was started"
    idle = [pool for pool in parallel._IDLE]
    if kept is not None:
        assert bool(idle) == kept, f"pool kept for a next run: {bool(idle)}"
    parallel.close_idle_pools()
    for process in started:
        assert process.poll() is not None, f"worker {process.pid} still runs"
    assert not parallel._POOLS
    assert build.live_instance_count() == 0


def chain(tmp_path, test_fmus):
    """src -> g1 (unit mm -> m) -> i1 -> i2, src -> g2 with a linear transformation: values
    cross processes in both directions whatever the placement."""
    mm_m = w.units(("mm", {"m": "1", "factor": "0.001"}), ("m", {"m": "1"}))
    comps = [("src", "Source", [("y", "output", "Real", "mm")], [("a", "Real", 3.0),
                                                                ("b", "Real", 1.0)]),
             ("g1", "Gain", [("u", "input", "Real", "m"), OUT], [("k", "Real", 2.0)]),
             ("i1", "Integrator", [IN, ("x", "output")], []),
             ("i2", "Integrator", [IN, ("x", "output")], []),
             ("g2", "Gain", [IN, OUT], [("k", "Real", -1.0)])]
    links = [("src.y", "g1.u"), ("g1.y", "i1.u"), ("i1.x", "i2.u"), ("src.y", "g2.u")]
    return package(tmp_path, test_fmus, comps, links, stop=2.0, unit_defs=mm_m)


def test_place_deals_the_unplaced_components_from_the_last_process():
    names = ["a", "b", "c", "d", "e"]
    assert parallel.place(names, 1) == dict.fromkeys(names, 0)
    assert parallel.place(names, 2) == {"a": 1, "b": 0, "c": 1, "d": 0, "e": 1}
    assert parallel.place(names, 3, {"c": 0}) == {"a": 2, "b": 1, "c": 0, "d": 0, "e": 2}


def test_place_names_every_bad_entry():
    with pytest.raises(ValueError) as err:
        parallel.place(["a", "b"], 2, {"x": 1, "a": 2})
    text = str(err.value)
    assert "--place x=1: no component 'x' (components: a, b)" in text
    assert "--place a=2: process 2 is not in 0..1 (--jobs 2)" in text
    with pytest.raises(ValueError, match="jobs must be >= 1"):
        parallel.place(["a"], 0)


@pytest.mark.parametrize("jobs, placement, h", [
    (2, None, 0.01), (3, None, 0.01), (2, {"i2": 0, "g1": 0}, 0.01),
    (3, {"src": 2, "i1": 2}, 0.01),
    (2, None, 0.0013)])  # 1539 steps: chunks of 7, rows recorded inside and at the ends
def test_results_equal_the_sequential_run_to_the_bit(tmp_path, test_fmus, workers, jobs,
                                                     placement, h):
    ssp = chain(tmp_path, test_fmus)
    expected = run(ssp, step_size=h)
    out = tmp_path / "parallel.csv"
    result = run(ssp, step_size=h, jobs=jobs, placement=placement, output=out)
    assert result.dtype.names == expected.dtype.names
    for name in expected.dtype.names:
        assert np.array_equal(result[name], expected[name]), name
    # And the closed form (Jacobi: each connection delays by one step): the gains read
    # src.y = 3 t + 1 (mm) of the step before.
    t = result["time"]
    np.testing.assert_allclose(result["g2.y"][1:], -(3.0 * t[:-1] + 1.0), rtol=1e-12)
    np.testing.assert_allclose(result["g1.y"][1:], 2e-3 * (3.0 * t[:-1] + 1.0), rtol=1e-12)
    csv = read_csv(out)
    for name in expected.dtype.names:
        np.testing.assert_array_equal(csv[name], expected[name])
    assert_all_ended(workers)


def test_a_next_run_reuses_the_idle_workers_and_replaces_a_dead_one(tmp_path, test_fmus,
                                                                      workers):
    ssp = chain(tmp_path, test_fmus)
    expected = run(ssp, step_size=0.01)
    first = run(ssp, step_size=0.01, jobs=3)
    assert len(workers) == 2 and all(p.poll() is None for p in workers)  # kept idle
    second = run(ssp, step_size=0.01, jobs=3)
    assert len(workers) == 2  # no process started for the second run
    run(ssp, step_size=0.01, jobs=2)  # another size: a pool of its own
    assert len(workers) == 3
    workers[0].kill()
    workers[0].wait()
    third = run(ssp, step_size=0.01, jobs=3)  # the pool with a dead worker is replaced
    assert len(workers) == 5
    for result in (first, second, third):
        for name in expected.dtype.names:
            assert np.array_equal(result[name], expected[name]), name
    assert_all_ended(workers, kept=True)


def test_an_idle_worker_exits_after_the_idle_timeout(tmp_path, test_fmus, workers,
                                                     monkeypatch):
    monkeypatch.setattr(parallel, "IDLE_TIMEOUT", 0.2)
    ssp = chain(tmp_path, test_fmus)
    run(ssp, step_size=0.01, jobs=2)
    workers[0].wait(timeout=10)  # it exits by itself
    result = run(ssp, step_size=0.01, jobs=2)  # its pool is found dead and replaced
    assert len(workers) == 2 and len(result) == 201
    assert_all_ended(workers, kept=True)


def test_idle_workers_serve_only_their_own_thread_and_process(tmp_path, test_fmus,
                                                               workers):
    # A worker dies with the thread that started it (PR_SET_PDEATHSIG), and a forked
    # child must not talk to its parent's workers: each starts its own.
    import multiprocessing

    ssp = chain(tmp_path, test_fmus)
    expected = run(ssp, step_size=0.01)
    done, release = [], threading.Event()

    def other_thread():
        done.append(run(ssp, step_size=0.01, jobs=2))
        release.wait(30)  # its idle worker lives as long as this thread
    thread = threading.Thread(target=other_thread)
    thread.start()
    while not done and thread.is_alive():
        time.sleep(0.01)
    assert len(workers) == 1 and len(done) == 1
    run(ssp, step_size=0.01, jobs=2)  # this thread: a pool of its own
    assert len(workers) == 2
    release.set()
    thread.join()
    with multiprocessing.get_context("fork").Pool(1) as children:
        rows = children.apply(_run_in_child, (str(ssp),))
    assert rows.tobytes() == np.asarray(expected.tolist()).tobytes()
    again = run(ssp, step_size=0.01, jobs=2)  # the parent's idle pool is still sound
    assert len(workers) == 2
    for name in expected.dtype.names:
        assert np.array_equal(again[name], expected[name]), name
    assert_all_ended(workers, kept=True)


def _run_in_child(ssp: str) -> np.ndarray:
    assert not parallel._IDLE and not parallel._POOLS  # the parent's are not ours
    result = run(ssp, step_size=0.01, jobs=2)
    parallel.close_idle_pools()
    return np.asarray(result.tolist())


def test_a_stale_retire_and_an_interrupted_claim_leave_no_worker_astray(workers,
                                                                        monkeypatch):
    pool = parallel.WorkerPool.take(1)
    first = pool.lease
    pool.retire(first)
    assert parallel._IDLE == [pool]
    again = parallel.WorkerPool.take(1)
    assert again is pool and pool.lease == first + 1
    pool.retire(first)  # the first run's late retire: the pool is the second run's now
    assert not parallel._IDLE and pool.workers[0].request("timing") == {}
    pool.retire(pool.lease)
    assert parallel._IDLE == [pool]
    original = parallel._Worker.request

    def interrupted(self, *message, **kwargs):
        if message[0] == "claim":
            raise KeyboardInterrupt
        return original(self, *message, **kwargs)
    monkeypatch.setattr(parallel._Worker, "request", interrupted)
    with pytest.raises(KeyboardInterrupt):
        parallel.WorkerPool.take(1)
    assert workers[0].poll() is not None and not parallel._POOLS  # closed, not leaked
    assert_all_ended(workers, kept=False)


@pytest.mark.parametrize("f_in,kept", [(1, False), (0, True)])
def test_fatal_gives_up_the_fmus_instances_in_its_own_process_only(tmp_path, test_fmus,
                                                                   workers, f_in, kept):
    # f returns fmi2Fatal; g is another instance of its FMU, in the worker. FMI 2.0, 2.1.3:
    # fmi2Fatal corrupts the FMU's instances in its process. With f in the worker, g is
    # given up unfreed there too and that worker is not kept; with f in this process, g
    # lives in another address space, is freed normally, and the worker is kept.
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", 1)]),
             ("g", "Fail", [IN, OUT], [("fail_time", "Real", 100.0), ("mode", "Integer", 0)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f.u"), ("src.y", "g.u")])
    with pytest.raises(SimulationError, match="component 'f': fmi2DoStep returned fmi2Fatal"):
        run(ssp, step_size=0.1, jobs=2, placement={"f": f_in, "src": 0, "g": 1})
    assert_all_ended(workers, kept=kept)


def test_failed_creations_report_the_first_in_component_order(tmp_path, test_fmus, workers):
    # A library that cannot be loaded, for a component in the worker and one after it in
    # this process: the one reported is the first in the SSD, as with one process.
    broken = w.copy_zip(test_fmus["Gain"], tmp_path / "Broken.fmu", lambda name, data:
                        b"not a shared library" if name.startswith("binaries/") else data)
    fmus = dict(test_fmus, Broken=broken)
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("b1", "Broken", [IN, OUT], []), ("b2", "Broken", [IN, OUT], [])]
    ssp = package(tmp_path, fmus, comps, [("src.y", "b1.u"), ("src.y", "b2.u")])
    with pytest.raises(SimulationError) as sequential:
        run(ssp, step_size=0.1)
    first = "component 'b1': cannot load the FMU library of "
    assert str(sequential.value).startswith(first)
    for placement in ({"b1": 1, "b2": 0, "src": 0}, {"b1": 0, "b2": 1, "src": 1}):
        with pytest.raises(SimulationError) as err:
            run(ssp, step_size=0.1, jobs=2, placement=placement)
        assert str(err.value).startswith(first), placement
        assert err.value.component == "b1"
    assert_all_ended(workers, kept=False)
    assert build.live_instance_count() == 0


def fail_package(tmp_path, test_fmus, mode):
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", mode)]),
             ("i", "Integrator", [IN, ("x", "output")], [])]
    return package(tmp_path, test_fmus, comps, [("src.y", "f.u"), ("f.y", "i.u")])


@pytest.mark.parametrize("mode, status, h", [(0, "fmi2Discard", 0.1), (1, "fmi2Fatal", 0.1),
                                             (0, "fmi2Discard", 0.001)])  # chunks of 5
def test_failure_in_a_worker_is_reported_like_in_the_master(tmp_path, test_fmus, workers,
                                                            mode, status, h):
    ssp = fail_package(tmp_path, test_fmus, mode)
    with pytest.raises(SimulationError) as sequential:
        run(ssp, step_size=h, output=tmp_path / "seq.csv")
    out = tmp_path / "par.csv"
    with pytest.raises(SimulationError) as err:
        run(ssp, step_size=h, output=out, jobs=2, placement={"f": 1, "src": 0, "i": 0})
    assert str(err.value) == str(sequential.value)
    assert str(err.value).startswith(f"component 'f': fmi2DoStep returned {status} in "
                                     "the step from t = 0.5 s\nFMU log:")
    assert ("deliberate failure at t = 0.5 s" if mode == 0 else "RuntimeError") in str(err.value)
    assert (err.value.component, err.value.time) == ("f", pytest.approx(0.5))
    rows = read_csv(out)
    np.testing.assert_array_equal(rows["time"], read_csv(tmp_path / "seq.csv")["time"])
    n = round(0.5 / h) + 1  # the rows up to the step that failed
    np.testing.assert_allclose(rows["src.y"], [h * k for k in range(n)], atol=1e-12)
    # After fmi2Discard the worker freed the instance and can serve a next run; after
    # fmi2Fatal its FMU may be corrupted, and the worker is not used again.
    assert_all_ended(workers, kept=mode == 0)


@pytest.mark.parametrize("mode", [0, 1])
def test_an_observer_that_raises_during_a_failing_worker_step(tmp_path, test_fmus, workers,
                                                              monkeypatch, mode):
    # The row of step k-1 is recorded while step k runs: when its observer raises and
    # step k fails in the worker, the run reports the observer's error (as with one
    # process, where step k never runs); the failed instance gets fmi2Terminate after its
    # fmi2Discard (mode 0: stepFailed allows it), none after fmi2Fatal (mode 1).
    ssp = fail_package(tmp_path, test_fmus, mode)
    h = 0.0007  # chunks of 7 steps; f fails in step 715 (t = 0.5005 s), inside a chunk
    original = MemoryObserver.observe

    def observe(self, row):
        if row[0] >= 0.5:  # row 715, recorded while step 715 runs
            raise SspError("writing the results failed (simulated)")
        original(self, row)
    monkeypatch.setattr(MemoryObserver, "observe", observe)
    terminated = []
    real_terminate = parallel.ProxySlave.terminate
    monkeypatch.setattr(parallel.ProxySlave, "terminate",
                        lambda self: terminated.append(self.name) or real_terminate(self))
    with pytest.raises(SspError, match="simulated"):
        run(ssp, step_size=h, jobs=2, placement={"f": 1, "src": 0, "i": 0})
    # f failed in the step the error cut; no other is in a worker.
    assert terminated == (["f"] if mode == 0 else [])
    assert_all_ended(workers)


def test_simulate_in_two_calls_continues_from_the_last_values(tmp_path, test_fmus, workers,
                                                              monkeypatch):
    # After an odd number of steps the last values are in the second value buffer: a
    # second simulate() must start from them, as with one process.
    ssp = chain(tmp_path, test_fmus)
    rows = {}
    original = Master.simulate

    def in_two(key):
        def simulate(self, t0, h, n, observers=(), progress=None, end_time=None):
            original(self, t0, h, 3)  # three steps, their rows dropped
            rows[key] = self.values["Real"].copy()
            return original(self, t0 + 3 * h, h, n - 3, observers, progress, end_time)
        return simulate
    monkeypatch.setattr(Master, "simulate", in_two("one"))
    expected = run(ssp, step_size=0.01)
    monkeypatch.setattr(Master, "simulate", in_two("two"))
    result = run(ssp, step_size=0.01, jobs=2)
    np.testing.assert_array_equal(rows["two"], rows["one"])
    for name in expected.dtype.names:
        np.testing.assert_array_equal(result[name], expected[name], err_msg=name)
    assert_all_ended(workers)


def test_a_worker_that_dies_ends_the_run_naming_its_components(tmp_path, test_fmus, workers):
    ssp = fail_package(tmp_path, test_fmus, mode=2)
    out = tmp_path / "out.csv"
    with pytest.raises(SimulationError) as err:
        run(ssp, step_size=0.1, output=out, jobs=2, placement={"f": 1, "src": 0, "i": 0})
    assert str(err.value) == ("worker process 1 (components 'f') was killed by SIGABRT in "
                              "the step from t = 0.5 s")
    assert err.value.component == "f"
    np.testing.assert_allclose(read_csv(out)["time"], [0.1 * k for k in range(6)], atol=1e-15)
    assert_all_ended(workers, kept=False)


def test_the_log_tail_keeps_the_last_whole_lines_of_the_ring():
    buffer = mmap.mmap(-1, 8 + 16 + 64)  # 8 bytes before it, its header, a 64-byte ring
    tail = parallel.LogTail(buffer, 8)
    assert tail.lines() == []
    tail.write("first")
    tail.write("two\nlines")  # one line in the tail
    assert tail.lines() == ["first", "two lines"]
    assert tail.lines(since=len("first\n")) == ["two lines"]
    lines = [f"line {k:02d} ü" for k in range(20)]  # 11 bytes each: the ring wraps
    for k, line in enumerate(lines):
        tail.write(line)
        kept = tail.lines()
        # Every line that fits whole is kept, and only whole lines.
        assert kept == ["first", "two lines", *lines[:k + 1]][-len(kept):]
        held = sum(len(x.encode()) + 1 for x in kept)
        assert held == tail.written if tail.written <= 64 else held > 64 - 11
    tail.write("x" * 100)  # cut at a quarter of the ring
    assert tail.lines()[-1] == "x" * 16
    tail.write("a" + "ü" * 20)  # cut on a character's boundary: 15 of the 16 bytes
    assert tail.lines()[-1] == "a" + "ü" * 7
    assert buffer[:8] == bytes(8)  # what lies before the tail is left alone
    tail.release()


def test_a_stop_request_ends_a_parallel_run_keeping_the_rows(tmp_path, test_fmus, workers):
    ssp = chain(tmp_path, test_fmus)

    def progress(done, total):
        if done >= total // 2:
            request_stop("SIGINT")
    try:
        with pytest.raises(Interrupted) as err:
            run(ssp, step_size=0.001, jobs=2, progress=progress)
    finally:
        clear_stop_request()
    assert err.value.result is not None
    assert 1000 < len(err.value.result) < 2001
    assert_all_ended(workers)


def test_bad_jobs_and_placements_are_refused_before_any_fmu(tmp_path, test_fmus, workers,
                                                            monkeypatch):
    created = []
    monkeypatch.setattr(build.FmuSlave, "create", lambda *a, **k: created.append(a))
    ssp = chain(tmp_path, test_fmus)
    with pytest.raises(ValueError, match="jobs = 2 needs the Jacobi algorithm"):
        run(ssp, jobs=2, algorithm="gauss-seidel")
    with pytest.raises(ValueError, match="jobs must be >= 1, got 0"):
        run(ssp, jobs=0)
    assert not workers
    # The workers start while the package loads: a placement naming no component stops
    # them again before any FMU is instantiated.
    with pytest.raises(parallel.PlacementError, match="--place nope=1: no component 'nope'"):
        run(ssp, step_size=0.1, jobs=2, placement={"nope": 1})
    assert not created
    assert_all_ended(workers)


_ORPHAN = """
import sys, time
from orchestrator import parallel
from orchestrator.run import run
def progress(done, total):
    if done > 50 and not getattr(progress, "said", False):
        progress.said = True
        print(*(w.process.pid for p in parallel._POOLS for w in p.workers), flush=True)
        time.sleep(60)
run(sys.argv[1], step_size=0.001, stop_time=1000.0, jobs=2, in_memory=False,
    output=sys.argv[2], progress=progress)
"""


def test_a_worker_whose_master_is_killed_exits(tmp_path, test_fmus):
    ssp = chain(tmp_path, test_fmus)
    master = subprocess.Popen([sys.executable, "-c", _ORPHAN, str(ssp), str(tmp_path / "o.csv")],
                              stdout=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        pid = int(master.stdout.readline())
    finally:
        master.kill()
        master.wait()
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and _running(pid):
        time.sleep(0.05)
    assert not _running(pid), f"worker {pid} outlived its master"


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False




def test_command_line_jobs_and_place(tmp_path, test_fmus, workers, capsys):
    from orchestrator.cli import main

    ssp = chain(tmp_path, test_fmus)
    one, two = tmp_path / "one.csv", tmp_path / "two.csv"
    assert main(["run", str(ssp), "--step-size", "0.01", "-o", str(one)]) == 0
    assert main(["run", str(ssp), "--step-size", "0.01", "-o", str(two), "--jobs", "2",
                 "--place", "g1=1", "--place", "i2=1"]) == 0
    assert "(jacobi, 2 processes, " in capsys.readouterr().out
    assert one.read_bytes() == two.read_bytes()
    assert_all_ended(workers)
    # A --place the package's components refuse is bad usage too (exit 2).
    assert main(["run", str(ssp), "--step-size", "0.1", "--jobs", "2", "--place", "g9=1"]) == 2
    assert "error: --place g9=1: no component 'g9' (components: src, g1, i1, i2, g2)" in \
        capsys.readouterr().err
    for argv, message in ((["--jobs", "2", "--algorithm", "gauss-seidel"],
                           "--jobs 2 needs --algorithm jacobi"),
                          (["--place", "g1=1"], "--place needs --jobs N with N > 1"),
                          (["--jobs", "2", "--place", "g1"], "expected COMPONENT=K"),
                          (["--jobs", "2", "--place", "g1=1", "--place", "g1=0"],
                           "g1 is placed twice"),
                          (["--jobs", "0"], "must be >= 1, got 0")):
        with pytest.raises(SystemExit) as exit_:
            main(["run", str(ssp), *argv])
        assert exit_.value.code == 2
        err = capsys.readouterr().err
        assert message in err
        assert "orchestrator run: error:" in err  # the usage of `run`, not the top level's


def _children(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    fields = stat.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry))
    return found


def test_ctrl_c_to_the_process_group_stops_a_parallel_run_cleanly(tmp_path, test_fmus):
    # Ctrl-C in a terminal signals the whole foreground group: the workers ignore it and
    # the orchestrator ends the run (exit 130, rows kept) and its workers.
    ssp = chain(tmp_path, test_fmus)
    out = tmp_path / "out.csv"
    command = [sys.executable, "-m", "orchestrator", "run", str(ssp), "--step-size", "0.001",
               "--stop-time", "10000", "--jobs", "2", "-o", str(out), "--no-progress"]
    process = subprocess.Popen(command, cwd=ROOT, start_new_session=True,
                               stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not (out.exists() and out.stat().st_size > 1e5):
            time.sleep(0.05)
        workers = _children(process.pid)
        assert workers, "no worker process"
        os.killpg(process.pid, signal.SIGINT)
        _, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, err
    assert "interrupted: run stopped (SIGINT)" in err
    assert len(read_csv(out)) > 100
    assert not [pid for pid in workers if _running(pid)]


def test_balance_places_the_most_costly_first_on_the_least_loaded_process():
    costs = {"a": 10.0, "b": 60.0, "c": 25.0, "d": 50.0, "e": 5.0}
    # Loads [15, 0]: b -> 1 [15, 60], d -> 0 [65, 60], c -> 1 [65, 85], a -> 0 [75, 85],
    # e -> 0 [80, 85].
    assert parallel.balance(costs, 2, own=15.0) == {"a": 0, "b": 1, "c": 1, "d": 0, "e": 0}
    assert parallel.balance(costs, 1) == dict.fromkeys(costs, 0)


@pytest.mark.parametrize("jobs", [1, 2])
def test_timing_accounts_for_the_stepping_time(tmp_path, test_fmus, workers, jobs, capsys):
    from orchestrator.cli import main

    ssp = chain(tmp_path, test_fmus)
    timing = {}
    expected = run(ssp, step_size=0.001)
    result = run(ssp, step_size=0.001, jobs=jobs, timing=timing)
    for name in expected.dtype.names:  # timers change no value
        assert np.array_equal(result[name], expected[name])
    seconds, process = timing["seconds"], timing["process"]
    assert timing["steps"] == 2000
    assert set(process) == {"src", "g1", "i1", "i2", "g2"}
    assert all(v > 0.0 for v in seconds.values()), seconds
    # Each process's calls and the orchestrator's transfers run inside the stepping loop.
    for k in set(process.values()):
        inside = sum(seconds[n] for n in process if process[n] == k)
        if k == 0:
            inside += seconds["(orchestrator)"]
        assert inside < seconds["(stepping)"]
    if jobs == 1:  # one process: the parts nearly add up to the loop (its own overhead)
        parts = sum(v for n, v in seconds.items() if n != "(stepping)")
        assert 0.5 * seconds["(stepping)"] < parts
    assert main(["run", str(ssp), "--step-size", "0.01", "-o", str(tmp_path / "t.csv"),
                 "--timing", "--jobs", str(jobs)]) == 0
    err = capsys.readouterr().err
    assert "timing: 200 steps, stepping" in err and "process 0:" in err
    assert "(orchestrator: rows, observers)" in err
    assert "balanced for --jobs 2: --place src=" in err


def test_an_interrupt_between_post_and_wait_does_not_hang(tmp_path, test_fmus, workers,
                                                          monkeypatch):
    # The step is posted while the worker is stopped; the exception cuts the loop before
    # the master waits. Leaving must first wait for that step, then for the leave.
    ssp = chain(tmp_path, test_fmus)
    real_post = parallel._Worker.post
    posted = []

    def post(self, command, t=0.0, h=0.0):
        if command == parallel.STEP and len(posted) == 10:
            os.kill(self.process.pid, signal.SIGSTOP)
            real_post(self, command, t, h)
            threading.Timer(0.3, os.kill, (self.process.pid, signal.SIGCONT)).start()
            raise KeyboardInterrupt
        posted.append(t)
        real_post(self, command, t, h)
    monkeypatch.setattr(parallel._Worker, "post", post)
    with pytest.raises(KeyboardInterrupt):
        run(ssp, step_size=0.01, jobs=2, placement={"g1": 1})
    assert_all_ended(workers)


def test_an_interrupt_while_entering_the_stepping_loop_does_not_hang(tmp_path, test_fmus,
                                                                    workers, monkeypatch):
    ssp = chain(tmp_path, test_fmus)

    def enter(self, plan, timing=False):
        self.collect()
        self.send("hot", plan, self.seq, timing)
        self.hot = True
        raise KeyboardInterrupt  # before the worker's answer is read
    monkeypatch.setattr(parallel._Worker, "enter", enter)
    with pytest.raises(KeyboardInterrupt):
        run(ssp, step_size=0.01, jobs=3)
    assert_all_ended(workers)


def test_failures_in_one_step_in_two_processes_report_the_sequential_first(tmp_path,
                                                                           test_fmus, workers):
    # f1 (Fatal, in the worker) comes before f2 (Discard, in the master) in the step.
    comps = [("src", "Source", [OUT], [("a", "Real", 1.0)]),
             ("f1", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", 1)]),
             ("f2", "Fail", [IN, OUT], [("fail_time", "Real", 0.5), ("mode", "Integer", 0)])]
    ssp = package(tmp_path, test_fmus, comps, [("src.y", "f1.u"), ("src.y", "f2.u")])
    with pytest.raises(SimulationError) as sequential:
        run(ssp, step_size=0.1)
    with pytest.raises(SimulationError) as parallel_run:
        run(ssp, step_size=0.1, jobs=2, placement={"f1": 1, "f2": 0, "src": 0})
    assert str(parallel_run.value) == str(sequential.value)
    assert str(sequential.value).startswith("component 'f1': fmi2DoStep returned fmi2Fatal")
    assert_all_ended(workers)


@pytest.mark.parametrize("jobs", [1, 2])
def test_timing_of_a_failed_run_counts_the_steps_done(tmp_path, test_fmus, workers, jobs):
    ssp = fail_package(tmp_path, test_fmus, mode=0)
    timing = {}
    with pytest.raises(SimulationError):
        run(ssp, step_size=0.1, jobs=jobs, placement={"f": jobs - 1}, timing=timing)
    assert timing["steps"] == 5  # the steps from 0 to 0.5 s; the one at 0.5 s failed


def test_a_request_the_worker_does_not_know_is_an_error_naming_it(workers):
    pool = parallel.WorkerPool(1)
    try:
        with pytest.raises(parallel.WorkerError, match="unknown request 'bogus'") as err:
            pool.workers[0].request("bogus")
        assert err.value.type_name == "ValueError"
        assert pool.workers[0].request("messages", "nobody") == []  # still in step
    finally:
        pool.close()
    assert_all_ended(workers)


def test_a_helper_is_deaf_to_the_masters_signals_from_its_first_instruction():
    # A Ctrl-C (or `timeout -s INT`) signals the terminal's whole process group: a worker
    # still importing numpy died of it, and the run ended as a worker failure. The
    # signals are blocked from the spawn until the child ignores them.
    from orchestrator.process import spawn_deaf

    slow_start = ("import time; time.sleep(0.3)\n"  # the imports a worker does first
                  "from orchestrator.process import ignore_master_signals\n"
                  "ignore_master_signals(); print('alive')")
    child = spawn_deaf([sys.executable, "-c", slow_start], stdout=subprocess.PIPE, text=True,
                       env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])})
    child.send_signal(signal.SIGINT)
    child.send_signal(signal.SIGTERM)
    out, _ = child.communicate(timeout=30)
    assert (child.returncode, out) == (0, "alive\n")
    # This thread's mask is as it was.
    assert not signal.pthread_sigmask(signal.SIG_BLOCK, []) & {signal.SIGINT, signal.SIGTERM}


def test_a_worker_signalled_as_it_starts_serves_the_run(workers):
    pool = parallel.WorkerPool(1)
    try:
        pool.workers[0].process.send_signal(signal.SIGINT)
        assert pool.workers[0].request("messages", "nobody") == []
    finally:
        pool.close()
    assert_all_ended(workers)


def _with_placement(tmp_path, test_fmus, placement_xml: str) -> Path:
    """The chain package unpacked, its top-level System annotated with ``placement_xml``
    (the orchestrator's annotation, in a namespace of its own)."""
    import zipfile

    folder = tmp_path / "placed"
    with zipfile.ZipFile(chain(tmp_path, test_fmus)) as archive:
        archive.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text(encoding="utf-8")
    annotation = ('<ssd:Annotations><ssc:Annotation type="org.cooperative-robots.orchestrator">'
                  f'<p:Placements xmlns:p="urn:x">{placement_xml}</p:Placements>'
                  '</ssc:Annotation></ssd:Annotations>')
    at = text.rindex("</ssd:System>")
    ssd.write_text(text[:at] + annotation + text[at:], encoding="utf-8")
    return folder


def test_the_ssd_placement_is_used_and_a_place_wins_over_it(tmp_path, test_fmus, workers):
    folder = _with_placement(tmp_path, test_fmus, (
        '<p:Placement jobs="2"><p:Component name="g1" process="1"/>'
        '<p:Component name="i2" process="1"/><p:Component name="src" process="0"/>'
        '<p:Component name="i1" process="0"/><p:Component name="g2" process="0"/>'
        '</p:Placement><p:Placement jobs="3"><p:Component name="src" process="2"/>'
        '</p:Placement>'))
    one = run(folder, step_size=0.01)
    timing: dict = {}
    two = run(folder, step_size=0.01, jobs=2, timing=timing)
    assert timing["process"] == {"src": 0, "g1": 1, "i1": 0, "i2": 1, "g2": 0}
    np.testing.assert_array_equal(one, two)
    timing = {}
    run(folder, step_size=0.01, jobs=2, placement={"g1": 0, "g2": 1}, timing=timing)
    assert timing["process"] == {"src": 0, "g1": 0, "i1": 0, "i2": 1, "g2": 1}
    timing = {}  # for 3 processes the SSD places src only; the others are dealt out
    run(folder, step_size=0.01, jobs=3, timing=timing)
    assert timing["process"] == {"src": 2} | parallel.place(["g1", "i1", "i2", "g2"], 3)
    assert_all_ended(workers)


@pytest.mark.parametrize("placement, problem", [
    ('<p:Placement jobs="two"/>', "<Placement>: jobs = 'two' is not a whole number"),
    ('<p:Placement jobs="1"/>', "<Placement>: jobs = 1: a placement is for 2 processes or "
                                "more"),
    ('<p:Placement jobs="2"/><p:Placement jobs="2"/>', "<Placement>: jobs = 2: placed twice"),
    ('<p:Placement jobs="2"><p:Component name="g1" process="2"/></p:Placement>',
     "<Component>: placement for 2 processes: process 2 is not in 0..1"),
    ('<p:Placement jobs="2"><p:Component name="g1" process="1"/>'
     '<p:Component name="g1" process="0"/></p:Placement>',
     "<Component>: placement for 2 processes: 'g1' is placed twice"),
    ('<p:Placement jobs="2"><p:Component name="gone" process="1"/></p:Placement>',
     "<Component>: placement for 2 processes: no component 'gone' (components: src, g1, "
     "i1, i2, g2)"),
])
def test_a_bad_ssd_placement_is_named_with_its_line(tmp_path, test_fmus, placement, problem):
    from orchestrator.errors import SystemStructureError

    folder = _with_placement(tmp_path, test_fmus, placement)
    with pytest.raises(SystemStructureError) as caught:
        run(folder, step_size=0.01)
    assert "SystemStructure.ssd:" in str(caught.value) and problem in str(caught.value)
    assert build.live_instance_count() == 0


def test_a_process_left_without_a_component_is_a_warning(tmp_path, test_fmus, workers):
    from orchestrator.errors import SspWarning

    ssp = chain(tmp_path, test_fmus)
    with pytest.warns(SspWarning, match=r"2 processes for 5 components: worker process 1 "
                                        r"steps none"):
        run(ssp, step_size=0.01, jobs=2, placement=dict.fromkeys(
            ["src", "g1", "i1", "i2", "g2"], 0))
    assert_all_ended(workers)


def test_a_placement_on_a_nested_system_is_a_warning_naming_it(tmp_path, test_fmus, c_fmu):
    import zipfile

    from test_overrides import package as nested_package

    from orchestrator.errors import SspWarning
    from orchestrator.loader import load

    folder = tmp_path / "nested"
    with zipfile.ZipFile(nested_package(tmp_path, test_fmus, c_fmu)) as archive:
        archive.extractall(folder)
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text(encoding="utf-8")
    at = text.index("</ssd:System>")  # the nested system "sub" closes first
    ssd.write_text(text[:at] + '<ssd:Annotations><ssc:Annotation type="org.cooperative-'
                   'robots.orchestrator"><p:Placement xmlns:p="urn:x" jobs="2">'
                   '<p:Component name="zz" process="5"/></p:Placement></ssc:Annotation>'
                   '</ssd:Annotations>' + text[at:], encoding="utf-8")
    with pytest.warns(SspWarning, match=r"SystemStructure\.ssd:\d+: the placement annotation "
                                        r"of the nested system 'sub' is ignored"):
        config = load(folder)
    assert config.placements == {}
    config.close()
