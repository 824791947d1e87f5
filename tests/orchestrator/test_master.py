"""The master against mock slaves: analytic results of Jacobi and Gauss-Seidel,
initialization, algebraic loops, failures and teardown."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mock_slave import MockSlave, system

from orchestrator.errors import SimulationError, SspWarning, SystemStructureError
from orchestrator.master import Master, select_variables
from orchestrator.record import read_csv
from orchestrator.run import resolve_experiment, simulate_system


def source(name: str, value: float) -> MockSlave:
    return MockSlave(name, outputs={"y": value})


def integrator(name: str, x0: float = 0.0) -> MockSlave:
    def step(v, t, h):
        v["x"] += h * v["u"]
    return MockSlave(name, inputs={"u": 0.0}, outputs={"x": x0}, step=step)


def gain(name: str, k: float) -> MockSlave:
    def compute(v):
        v["y"] = k * v["u"]
    return MockSlave(name, inputs={"u": 0.0}, outputs={"y": 0.0}, compute=compute,
                     feedthrough={"y": ("u",)})


def chain(n: int):
    slaves = {"src": source("src", 1.0)}
    links = []
    previous = "src.y"
    for i in range(1, n + 1):
        slaves[f"i{i}"] = integrator(f"i{i}")
        links.append((previous, f"i{i}.u"))
        previous = f"i{i}.x"
    return slaves, links


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_integrator_chain_matches_discrete_closed_form(algorithm):
    # x_n(k+1) = x_n(k) + h*u_n with u_1 = 1, u_n = x_(n-1) read at t_k (Jacobi) or at
    # t_k+1 (Gauss-Seidel, sources first). Hence x_n(k) = h^n * C(k, n) under Jacobi
    # (one step of delay per link) and h^n * C(k+n-1, n) under Gauss-Seidel.
    h, n_steps = 0.1, 10
    slaves, links = chain(3)
    result = simulate_system(system(slaves, links), slaves, stop_time=1.0, step_size=h,
                             algorithm=algorithm)
    k = np.arange(n_steps + 1)
    for n in (1, 2, 3):
        if algorithm == "jacobi":
            expected = [h**n * math.comb(int(j), n) for j in k]
        else:
            expected = [h**n * math.comb(int(j) + n - 1, n) for j in k]
        np.testing.assert_allclose(result[f"i{n}.x"], expected, rtol=1e-12, atol=1e-15)
    # continuous solution t^3/6 = 1/6 lies between the two discrete ones
    assert 0.12 == pytest.approx(1e-3 * math.comb(10, 3))


def test_gauss_seidel_order_follows_connections_not_declaration():
    slaves, links = chain(2)
    reversed_slaves = dict(reversed(list(slaves.items())))
    result = simulate_system(system(reversed_slaves, links), reversed_slaves, stop_time=0.3,
                             step_size=0.1, algorithm="gauss-seidel")
    np.testing.assert_allclose(result["i2.x"], [0.0, 0.01, 0.03, 0.06], atol=1e-15)


def test_time_comes_from_an_integer_counter():
    slaves, links = chain(1)
    result = simulate_system(system(slaves, links), slaves, stop_time=1.0, step_size=0.1)
    assert result["time"].tolist() == [k * 0.1 for k in range(11)]
    assert result["time"][-1] == 1.0
    assert slaves["i1"].step_times == [k * 0.1 for k in range(10)]


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_each_step_starts_where_the_last_one_ended_on_a_grid_from_a_negative_start(
        algorithm):
    """From t0 < 0, t_2 - t_1 is rounded here and no double h makes t_1 + h = t_2 (every
    sum is a tie that rounds away from it): a strict FMU refused the step from t_2 after
    one that ended at t_1 + h. Each step now starts where the last one ended, as the
    FMU computes it (t + h), and every row time is within an ulp of t0 + k h."""
    t0, h = -0.007613704208614323, 0.25044804837233436
    t1, t2 = t0 + h, t0 + 2 * h
    assert t1 + (t2 - t1) != t2  # the case is the rounded one
    calls = []
    slave = MockSlave("c", outputs={"y": 0.0}, step=lambda v, t, dt: calls.append((t, dt)))
    result = simulate_system(system({"c": slave}, []), {"c": slave}, start_time=t0,
                             stop_time=1.0, step_size=h, algorithm=algorithm)
    times = result["time"].tolist()
    assert [t for t, _ in calls] == times[:-1]
    assert [t + dt for t, dt in calls] == times[1:]
    assert [abs(t - (t0 + k * h)) <= math.ulp(t) for k, t in enumerate(times[:-1])] \
        == [True] * (len(times) - 1)
    assert times[-1] == 1.0 and times[2] != t2


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_rounded_last_step_does_not_end_after_the_stop_time(algorithm):
    """Cut short to the stop time, this grid's last step has no double h with t + h =
    stop, and t + (stop - t) is an ulp after it: FMI 2.0 has an FMU refuse to compute
    past its stop time, so the step is an ulp shorter and ends just before."""
    t0, h, stop = -0.05119028594279199, 0.287009298246638, 0.4933862616501075
    t1 = t0 + h
    assert t1 + (stop - t1) > stop  # the case is the rounded one
    calls = []
    slave = MockSlave("c", outputs={"y": 0.0}, step=lambda v, t, dt: calls.append((t, dt)))
    result = simulate_system(system({"c": slave}, []), {"c": slave}, start_time=t0,
                             stop_time=stop, step_size=h, algorithm=algorithm)
    times = result["time"].tolist()
    assert [t + dt for t, dt in calls] == times[1:]
    assert times[-1] <= stop and stop - times[-1] <= math.ulp(stop)


def test_an_end_time_outside_the_last_step_is_refused():
    slaves, links = chain(1)
    config = system(slaves, links)
    master = Master(config, slaves)
    master.initialize(0.0, 1.0)
    try:
        for end in (0.85, 1.05):  # the last of 10 steps of 0.1 s is (0.9, 1.0]
            with pytest.raises(ValueError, match="end_time .* must lie in the last of the 10 "
                                                 "steps of 0.1 s from 0.0 s"):
                master.simulate(0.0, 0.1, 10, end_time=end)
        assert master.simulate(0.0, 0.1, 10, end_time=0.95) == 10
        assert slaves["i1"].v["x"] == pytest.approx(0.95, rel=1e-15)
    finally:
        master.close()


def test_initialization_through_a_feedthrough_chain_declared_backwards():
    # g2.y = 5 * g1.y = 5 * 3 * src.y = 30 at t0 already: no input starts at 0.0.
    slaves = {"g2": gain("g2", 5.0), "g1": gain("g1", 3.0), "src": source("src", 2.0)}
    config = system(slaves, [("src.y", "g1.u"), ("g1.y", "g2.u")])
    for algorithm in ("jacobi", "gauss-seidel"):
        fresh = {"g2": gain("g2", 5.0), "g1": gain("g1", 3.0), "src": source("src", 2.0)}
        result = simulate_system(config, fresh, stop_time=0.2, step_size=0.1,
                                 algorithm=algorithm)
        assert result["g2.y"].tolist() == [30.0, 30.0, 30.0]
        assert result["g1.y"][0] == 6.0


def test_unconnected_input_keeps_its_start_value():
    slave = MockSlave("g", inputs={"u": 4.0}, outputs={"y": 0.0},
                      compute=lambda v: v.__setitem__("y", 2 * v["u"]), feedthrough={"y": ("u",)})
    config = system({"g": slave}, [])
    master = Master(config, {"g": slave})
    assert [str(ref) for ref in master.unconnected_inputs()] == ["g.u"]
    result = simulate_system(config, {"g": slave}, stop_time=0.1, step_size=0.1)
    assert result["g.y"].tolist() == [8.0, 8.0]


def test_linear_transformation_applied():
    # end = factor * start + offset: 2 mm -> 0.002 m, then + 1
    slaves = {"src": source("src", 2.0), "g": gain("g", 1.0)}
    config = system(slaves, [("src.y", "g.u", 1e-3, 1.0)])
    for algorithm in ("jacobi", "gauss-seidel"):
        fresh = {"src": source("src", 2.0), "g": gain("g", 1.0)}
        result = simulate_system(config, fresh, stop_time=0.2, step_size=0.1,
                                 algorithm=algorithm)
        assert result["g.y"].tolist() == pytest.approx([1.002, 1.002, 1.002], rel=1e-15)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_linear_transformation_on_one_of_several_inputs(algorithm):
    # A component with three inputs, one of them scaled: the gathered inputs and the
    # transformation run as a sequence (np.take returns its array, which is no status).
    def compute(v):
        v["y"] = 100.0 * v["a"] + 10.0 * v["b"] + v["c"]
    slaves = {"s1": source("s1", 2.0), "s2": source("s2", 0.0), "s3": source("s3", 3.0),
              "sum": MockSlave("sum", inputs={"a": 0.0, "b": 0.0, "c": 0.0},
                               outputs={"y": 0.0}, compute=compute,
                               feedthrough={"y": ("a", "b", "c")})}
    config = system(slaves, [("s1.y", "sum.a", 0.5, 0.0), ("s2.y", "sum.b", 1.0, 4.0),
                             ("s3.y", "sum.c")])
    result = simulate_system(config, slaves, stop_time=0.2, step_size=0.1,
                             algorithm=algorithm)
    assert result["sum.y"].tolist() == [100.0 + 40.0 + 3.0] * 3


def test_algebraic_loop_is_reported_by_name():
    slaves = {"g1": gain("g1", 0.5), "g2": gain("g2", 0.5)}
    config = system(slaves, [("g1.y", "g2.u"), ("g2.y", "g1.u")])
    with pytest.raises(SystemStructureError,
                       match=r"algebraic loop .*: g1\.u -> g1\.y -> g2\.u -> g2\.y -> g1\.u"):
        simulate_system(config, slaves, stop_time=1.0, step_size=0.1)
    assert slaves["g1"].freed == 1 and slaves["g2"].freed == 1


def test_algebraic_loop_solved_by_iteration():
    # a.y = 1 + 0.5*b.y, b.y = 0.5*a.y  ->  a.y = 1/(1 - 0.25) = 4/3, b.y = 2/3
    def compute_a(v):
        v["y"] = v["s"] + 0.5 * v["d"]
    slaves = {"src": source("src", 1.0),
              "a": MockSlave("a", inputs={"s": 0.0, "d": 0.0}, outputs={"y": 0.0},
                             compute=compute_a, feedthrough={"y": ("s", "d")}),
              "b": gain("b", 0.5)}
    config = system(slaves, [("src.y", "a.s"), ("a.y", "b.u"), ("b.y", "a.d")])
    result = simulate_system(config, slaves, stop_time=0.2, step_size=0.1,
                             algorithm="gauss-seidel", loop="iterate", tolerance=1e-13)
    np.testing.assert_allclose(result["a.y"], 4 / 3, rtol=1e-11)
    np.testing.assert_allclose(result["b.y"], 2 / 3, rtol=1e-11)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_loop_with_one_delay_runs(algorithm):
    # a.y = 1 + 0.5*d.y (feedthrough), d.y(t_k+1) = d.u set at the step (no feedthrough).
    # Gauss-Seidel (a before d): d(k+1) = 1 + 0.5*d(k), d(0) = 0  ->  d(k) = 2*(1 - 0.5^k).
    # Jacobi: a(k+1) = 1 + 0.5*d(k), d(k+1) = a(k), a(0) = 1, d(0) = 0.
    def compute_a(v):
        v["y"] = v["s"] + 0.5 * v["d"]

    def step_d(v, t, h):
        v["y"] = v["u"]
    slaves = {"d": MockSlave("d", inputs={"u": 0.0}, outputs={"y": 0.0}, step=step_d),
              "src": source("src", 1.0),
              "a": MockSlave("a", inputs={"s": 0.0, "d": 0.0}, outputs={"y": 0.0},
                             compute=compute_a, feedthrough={"y": ("s", "d")})}
    config = system(slaves, [("src.y", "a.s"), ("a.y", "d.u"), ("d.y", "a.d")])
    result = simulate_system(config, slaves, stop_time=0.5, step_size=0.1, algorithm=algorithm)
    if algorithm == "gauss-seidel":
        expected = [2 * (1 - 0.5**k) for k in range(6)]
    else:
        a, d, expected = 1.0, 0.0, [0.0]
        for _ in range(5):
            a, d = 1 + 0.5 * d, a
            expected.append(d)
    np.testing.assert_allclose(result["d.y"], expected, rtol=1e-14)


class SteadyDelay(MockSlave):
    """``y(t_k+1) = u(t_k)``, initialized in steady state: in initialization mode ``y = u``
    (an FMU's InitialUnknowns may say so while its Outputs declare no feedthrough)."""

    def __init__(self, name: str):
        self.initializing = False
        super().__init__(name, inputs={"u": 0.0}, outputs={"y": 0.0},
                         step=lambda v, t, h: v.__setitem__("y", v["u"]),
                         compute=self._follow)

    def _follow(self, v):
        if self.initializing:
            v["y"] = v["u"]

    def enter_initialization_mode(self):
        self.initializing = True
        return super().enter_initialization_mode()

    def exit_initialization_mode(self):
        self.initializing = False
        return super().exit_initialization_mode()


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_loop_of_initialization_mode_only_is_iterated_to_its_fixed_point(algorithm):
    # a.y = 1 + 0.5*a.u, a.u = d.y; d.y = d.u = a.y in initialization mode: a = d = 2
    # from t0 on (the steps keep it: d.y(t_k+1) = a.y(t_k) = 2). Both inputs are read in
    # place from the value buffer: the passes must go on until no output changes.
    def compute_a(v):
        v["y"] = 1.0 + 0.5 * v["u"]
    slaves = {"d": SteadyDelay("d"),
              "a": MockSlave("a", inputs={"u": 0.0}, outputs={"y": 0.0},
                             compute=compute_a, feedthrough={"y": ("u",)})}
    config = system(slaves, [("a.y", "d.u"), ("d.y", "a.u")])
    result = simulate_system(config, slaves, stop_time=0.3, step_size=0.1,
                             algorithm=algorithm)
    np.testing.assert_allclose(result["a.y"], 2.0, rtol=1e-9)
    np.testing.assert_allclose(result["d.y"], 2.0, rtol=1e-9)


def test_an_initialization_loop_that_diverges_names_an_output_of_it():
    # a.y = 1 + 2*a.u, a.u = d.y = d.u = a.y in initialization mode: no fixed point.
    slaves = {"d": SteadyDelay("d"),
              "a": MockSlave("a", inputs={"u": 0.0}, outputs={"y": 0.0},
                             compute=lambda v: v.__setitem__("y", 1.0 + 2.0 * v["u"]),
                             feedthrough={"y": ("u",)})}
    config = system(slaves, [("a.y", "d.u"), ("d.y", "a.u")])
    with pytest.raises(SimulationError, match=r"initialization of 'mock' reached no fixed "
                                              r"point in 100 passes \(largest output change "
                                              r"[0-9.e+-]+, of (a|d)\.y\)"):
        simulate_system(config, slaves, stop_time=0.1, step_size=0.1)
    assert all(s.freed == 1 for s in slaves.values())


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_failure_names_component_time_log_keeps_rows_and_frees_all(tmp_path, algorithm):
    slaves, links = chain(1)
    slaves["bad"] = MockSlave("bad", inputs={"u": 0.0}, outputs={"y": 0.0}, fail_at=0.5,
                              compute=lambda v: v.__setitem__("y", v["u"]),
                              feedthrough={"y": ("u",)})
    links.append(("i1.x", "bad.u"))
    out = tmp_path / "r.csv"
    with pytest.raises(SimulationError, match=r"component 'bad': fmi2DoStep returned "
                       r"fmi2Error in the step from t = 0\.5 s\nFMU log:\n  \[fmi2Error\] bad: "
                       r"refusing") as err:
        simulate_system(system(slaves, links), slaves, stop_time=1.0, step_size=0.1,
                        algorithm=algorithm, output=out)
    assert err.value.component == "bad" and err.value.time == pytest.approx(0.5)
    rows = read_csv(out)
    assert rows["time"].tolist() == pytest.approx([0.1 * k for k in range(6)])
    np.testing.assert_allclose(rows["i1.x"], [0.1 * k for k in range(6)], atol=1e-15)
    assert err.value.result["time"][-1] == pytest.approx(0.5)
    assert all(s.freed == 1 for s in slaves.values())
    assert slaves["bad"].terminated == 0  # fmi2Terminate is not allowed after fmi2Error
    assert slaves["i1"].terminated == 1


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_step_that_returned_discard_is_terminated_then_freed(algorithm):
    """FMI 2.0 (4.2.4): after an fmi2DoStep that returned fmi2Discard the slave is in
    stepFailed, where fmi2Terminate is allowed (after fmi2Error it is not)."""
    slaves, links = chain(1)
    slaves["bad"] = MockSlave("bad", inputs={"u": 0.0}, outputs={"y": 0.0}, fail_at=0.5,
                              fail_status=2)
    links.append(("i1.x", "bad.u"))
    with pytest.raises(SimulationError, match=r"component 'bad': fmi2DoStep returned "
                                              r"fmi2Discard in the step from t = 0\.5 s"):
        simulate_system(system(slaves, links), slaves, stop_time=1.0, step_size=0.1,
                        algorithm=algorithm)
    assert [(s.terminated, s.freed) for s in slaves.values()] == [(1, 1)] * 3


def test_an_output_that_turns_nan_is_warned_of_once_with_what_it_feeds():
    """FMI 2.0 allows NaN, so the run goes on, but a NaN fed on through a connection
    spoils what follows: one warning per output, naming the inputs it feeds."""
    def step(v, t, h):
        v["y"] = math.nan if t + h >= 0.3 else t + h
    slaves = {"src": MockSlave("src", outputs={"y": 0.0}, step=step),
              "g": gain("g", 2.0)}
    config = system(slaves, [("src.y", "g.u")])
    with pytest.warns(SspWarning) as caught:
        result = simulate_system(config, slaves, stop_time=1.0, step_size=0.1)
    said = [str(c.message) for c in caught]
    assert said == ["output src.y is NaN at t = 0.3 s (or before, within the last 1 steps), "
                    "fed on to g.u", "output g.y is NaN at t = 0.4 s (or before, within the "
                    "last 1 steps)"], said
    assert np.isnan(result["g.y"][-1])


def test_a_pending_step_is_said_unsupported_and_the_instance_is_freed():
    """fmi2Pending (5) is an asynchronous step, no failure of the FMU: it was taken for
    fmi2Fatal (4) and the instance was abandoned, never freed."""
    slaves, links = chain(1)
    slaves["async"] = MockSlave("async", inputs={"u": 0.0}, outputs={"y": 0.0},
                                fail_at=0.2, fail_status=5)
    links.append(("i1.x", "async.u"))
    with pytest.raises(SimulationError, match=r"component 'async': fmi2DoStep returned "
                                              r"fmi2Pending \(the FMU runs its steps "
                                              r"asynchronously, which this orchestrator does "
                                              r"not support\) in the step from t = 0\.2 s"):
        simulate_system(system(slaves, links), slaves, stop_time=1.0, step_size=0.1)
    assert all(s.freed == 1 for s in slaves.values())


def test_raising_slave_is_reported_and_everything_freed():
    slaves, links = chain(2)
    slaves["i2"].raise_at = 0.3
    with pytest.raises(SimulationError, match=r"component 'i2': .*raised RuntimeError: "
                       r"i2 exploded at 0\.3.* in the step from t = 0\.3 s"):
        simulate_system(system(slaves, links), slaves, stop_time=1.0, step_size=0.1)
    assert all(s.freed == 1 for s in slaves.values())


def test_parameters_are_set_before_initialization():
    slave = MockSlave("g", parameters={"k": 1.0}, inputs={"u": 3.0}, outputs={"y": 0.0},
                      compute=lambda v: v.__setitem__("y", v["k"] * v["u"]),
                      feedthrough={"y": ("u",)})
    config = system({"g": slave}, [], parameters={"g": {"k": 7.0}})
    result = simulate_system(config, {"g": slave}, stop_time=0.1, step_size=0.1)
    assert result["g.y"].tolist() == [21.0, 21.0]
    assert slave.calls[:4] == ["setup", "set_values", "enter", "exit"]


def test_bound_inputs_are_set_in_initialization_mode():
    """FMI 2.0 (4.2.4): in the instantiated state only variables with initial exact or
    approx may be set, which an input is not: its bound start value goes in after
    fmi2EnterInitializationMode, a parameter's before."""
    slave = MockSlave("g", parameters={"k": 1.0}, inputs={"u": 3.0}, outputs={"y": 0.0},
                      compute=lambda v: v.__setitem__("y", v["k"] * v["u"]),
                      feedthrough={"y": ("u",)})
    config = system({"g": slave}, [], parameters={"g": {"k": 7.0, "u": 5.0}})
    result = simulate_system(config, {"g": slave}, stop_time=0.1, step_size=0.1)
    assert result["g.y"].tolist() == [35.0, 35.0]
    assert slave.calls[:5] == ["setup", "set_values", "enter", "set_values", "exit"]


def test_record_patterns_brackets_are_literal():
    slave = MockSlave("r", outputs={"q[1]": 1.0, "q[2]": 2.0, "qd[1]": 3.0, "p": 4.0})
    models = {"r": slave.model}
    assert select_variables(models, ["r.q[*]"]) == [("r", "q[1]"), ("r", "q[2]")]
    assert select_variables(models, ["*.p", "r.qd?1?"]) == [("r", "qd[1]"), ("r", "p")]
    assert len(select_variables(models, None)) == 4
    with pytest.raises(SystemStructureError, match=r"record pattern 'x\.\*' matches no variable"):
        select_variables(models, ["x.*"])
    # A vector's base name: the pattern of its elements is suggested.
    with pytest.raises(SystemStructureError, match=r"record pattern 'r\.q' matches no "
                                                   r"variable \(a vector: 'r\.q\[\*\]'\?\)"):
        select_variables(models, ["r.q"])


def test_record_patterns_take_the_index_ranges_info_lists():
    outputs = {f"X_mod[{k}]": 0.0 for k in range(1, 13)} | {"X[2]": 0.0, "y": 0.0}
    models = {"c": MockSlave("c", outputs=outputs).model}
    assert select_variables(models, ["c.X_mod[1..3]"]) == [("c", f"X_mod[{k}]")
                                                           for k in (1, 2, 3)]
    assert select_variables(models, ["c.X_mod[10..12]", "c.X*[2..2]"]) == [
        ("c", "X_mod[2]"), ("c", "X_mod[10]"), ("c", "X_mod[11]"), ("c", "X_mod[12]"),
        ("c", "X[2]")]
    assert select_variables(models, ["c.X_mod[1..1000000000]"]) == [
        ("c", f"X_mod[{k}]") for k in range(1, 13)]  # a wide range costs nothing
    huge = "c.X_mod[1.." + "9" * 5000 + "]"  # not a range: literal, and no int() of it
    for empty in ("c.X_mod[13..20]", "c.X_mod[3..1]", "c.y[1..2]", huge):
        with pytest.raises(SystemStructureError, match="matches no variable"):
            select_variables(models, [empty])


def test_experiment_rule_and_errors():
    slaves, links = chain(1)
    config = system(slaves, links)
    assert resolve_experiment(config, stop_time=1.0, step_size=0.1) == (0.0, 1.0, 0.1, 10)
    assert resolve_experiment(config, stop_time=1.05, step_size=0.1)[3] == 10
    config.experiment.stop_time = 2.0
    config.experiment.step_size = 0.5
    assert resolve_experiment(config) == (0.0, 2.0, 0.5, 4)
    assert resolve_experiment(config, step_size=0.25)[3] == 8
    config.experiment.stop_time = None
    with pytest.raises(Exception, match=r"no stop time.*--stop-time"):
        resolve_experiment(config)
    config.experiment.step_size = None
    with pytest.raises(Exception, match=r"no step size.*--step-size"):
        resolve_experiment(config, stop_time=1.0)
    with pytest.raises(Exception, match=r"step size must be a positive number of s, got -1"):
        resolve_experiment(config, stop_time=1.0, step_size=-1.0)
    # 1e-8 s at 1e9 s, where doubles are 1.2e-7 s apart: the points would not increase.
    with pytest.raises(Exception, match=r"step size 1e-08 s is not above the time "
                                        r"resolution of doubles at 1e\+09 s, where they are "
                                        r"1\.19e-07 s apart"):
        resolve_experiment(config, start_time=1e9, stop_time=1e9 + 1e-6, step_size=1e-8)
    assert resolve_experiment(config, start_time=1e9, stop_time=1e9 + 1e-5,
                              step_size=1e-6)[3] == 10
    # At 1e15 s doubles are 0.125 s apart: 0.25 s steps are distinct points.
    assert resolve_experiment(config, start_time=1e15, stop_time=1e15 + 1.0,
                              step_size=0.25)[3] == 4


def test_type_mismatch_and_unknown_variable_are_structure_errors():
    slaves = {"src": MockSlave("src", integers={"n": 1}), "g": gain("g", 1.0)}
    config = system(slaves, [("src.n", "g.u"), ("src.nope", "g.u")])
    with pytest.raises(SystemStructureError, match=r"(?s)type mismatch Integer -> Real.*"
                       r"has no variable 'nope'"):
        Master(config, slaves)


def test_unknown_algorithm_is_rejected():
    slaves, links = chain(1)
    with pytest.raises(ValueError, match=r"algorithm must be one of .*'newton'"):
        Master(system(slaves, links), slaves, algorithm="newton")


def test_component_without_slave_is_named():
    slaves, links = chain(1)
    config = system(slaves, links)
    del slaves["i1"]
    with pytest.raises(SystemStructureError, match=r"no slave for component 'i1'"):
        Master(config, slaves)


def test_terminate_raising_does_not_stop_the_teardown():
    slaves, links = chain(2)

    def boom():
        raise OSError("disk gone")
    slaves["i1"].terminate = boom
    master = Master(system(slaves, links), slaves)
    master.initialize(0.0, 1.0)
    problems = master.close()
    assert problems == ["component 'i1': fmi2Terminate raised OSError('disk gone')"]
    assert [s.freed for s in slaves.values()] == [1, 1, 1]
    assert slaves["i2"].terminated == 1


def test_failure_during_initialization_frees_everything():
    slaves, links = chain(2)
    slaves["i2"].enter_initialization_mode = lambda: 3
    with pytest.raises(SimulationError, match=r"component 'i2': "
                       r"fmi2EnterInitializationMode returned fmi2Error at t = 0 s"):
        simulate_system(system(slaves, links), slaves, stop_time=1.0, step_size=0.1)
    assert [s.freed for s in slaves.values()] == [1, 1, 1]
    assert slaves["i2"].terminated == 0
    assert [s.terminated for s in slaves.values()] == [0, 0, 0]  # none left initialization


def test_a_repeated_log_line_is_shown_once_with_its_count():
    from orchestrator.errors import SimulationError

    log = ["[fmi2Warning] f: w"] * 19 + ["[fmi2Error] f: e"]
    text = str(SimulationError("component 'f': failed", log=log))
    assert text == ("component 'f': failed\nFMU log:\n  [fmi2Warning] f: w [19 times]\n"
                    "  [fmi2Error] f: e")
    assert SimulationError("x", log=log).log == log  # the log itself is kept whole


def test_a_chain_of_transfers_stops_at_the_first_failure_and_names_it():
    # FMI 2.0: after fmi2Error or fmi2Fatal only a few calls are allowed; the name is the
    # FMI function that failed, as a worker reports it.
    from orchestrator.master import _chain, _failed_name

    called = []

    def call(k, status):
        def f():
            called.append(k)
            return status
        return f
    chain = _chain([call(0, 1), call(1, 3), call(2, 0)], ["fmi2SetReal", "fmi2SetInteger",
                                                          "fmi2SetBoolean"])
    assert chain() == 3 and called == [0, 1]
    assert _failed_name(chain, "fmi2SetReal/Integer/Boolean") == "fmi2SetInteger"
    ok = _chain([call(0, 1), call(1, 0)], ["fmi2GetReal", "fmi2GetInteger"])
    assert ok() == 1 and _failed_name(ok, "fmi2GetReal/Integer") == "fmi2GetReal/Integer"
