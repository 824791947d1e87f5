"""Validation and flattening (orchestrator.validate via loader.load): every problem, with
its file:line, element, component and variable, collected into one error."""

import math
import re
import shutil

import pytest
import sspwriter as w

from orchestrator.errors import SspWarning, SystemStructureError
from orchestrator.loader import format_info, info, load

R = "resources/"


def gain(name, **kw):
    return w.component(name, R + "Gain.fmu", w.connector("u", "input", **kw),
                       w.connector("y", "output", **kw))


def integrator(name):
    return w.component(name, R + "Integrator.fmu", w.connector("u", "input"),
                       w.connector("x", "output"))


def problems_of(make_package, text, fmus=("Gain", "Integrator"), extra=None):
    path = make_package({"SystemStructure.ssd": text, **(extra or {})}, fmus=fmus)
    with pytest.raises(SystemStructureError) as info_:
        load(path)
    return info_.value.problems


def at(text, needle, element, occurrence=1):
    return f"SystemStructure.ssd:{w.line_of(text, needle, occurrence)} <{element}>"


def test_valid_chain_loads(make_package):
    text = w.ssd(w.system("root", [gain("g"), integrator("i")],
                          [w.connection("g.y", "i.u")]), stop=1.0)
    config = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain", "Integrator"]))
    try:
        assert list(config.components) == ["g", "i"]
        assert config.components["g"].fmu.name == "Gain.fmu"
        assert config.components["g"].fmu.is_file()
        [c] = config.connections
        assert (str(c.start), str(c.end), c.factor, c.offset) == ("g.y", "i.u", 1.0, 0.0)
        assert c.location.line == w.line_of(text, 'startElement="g"')
        assert (config.experiment.start_time, config.experiment.stop_time,
                config.experiment.step_size) == (0.0, 1.0, None)
        root = config.components["g"].fmu.parent.parent
    finally:
        config.close()
    assert not root.exists()


def test_unknown_component_connector_and_variable(make_package):
    text = w.ssd(w.system("root", [
        w.component("g", R + "Gain.fmu", w.connector("u", "input"), w.connector("y", "output"),
                    w.connector("z", "output")),
        integrator("i")], [
        w.connection("nope.y", "i.u"),
        w.connection("g.w", "i.u"),
        w.connection("g.y", "sys_out"),
    ]))
    assert problems_of(make_package, text) == [
        at(text, 'name="z"', 'Connector') + ": g.z: unknown FMU variable (no variable 'z' "
        "in 'resources/Gain.fmu')",
        at(text, 'nope', 'Connection') + ": start nope.y: unknown component 'nope' in system "
        "'root'",
        at(text, 'startConnector="w"', 'Connection') + ": start g.w: unknown connector 'w' "
        "of 'g'",
        at(text, 'sys_out', 'Connection') + ": end connector 'sys_out': unknown connector of "
        "system 'root'",
    ]


def test_an_undeclared_connector_of_an_fmu_variable_says_to_declare_it(make_package):
    """libcosim's demo SSD connects FMU variables it declares no connectors for: still a
    problem (SSP connects declared connectors), with what to add."""
    text = w.ssd(w.system("root", [
        w.component("g", R + "Gain.fmu", w.connector("u", "input")), integrator("i")],
        [w.connection("g.y", "i.u")]))
    assert problems_of(make_package, text) == [
        at(text, '<ssd:Connection ', 'Connection') + ": start g.y: unknown connector 'y' of "
        "'g' (its FMU has a variable 'y', output: SSP connects only the connectors a "
        "component declares; add <ssd:Connector name='y' kind='output'>)"]


@pytest.mark.parametrize("source,hint", [
    ("resources/sub.ssd", "(an SSD file: an SSD component needs "
                          "type='application/x-ssp-definition')"),
    ("resources/sub.ssp", "(an SSP package: nested packages are not supported; give its SSD "
                          "file with type='application/x-ssp-definition')")])
def test_a_component_without_type_whose_source_is_no_fmu_says_what_it_is(make_package,
                                                                          source, hint):
    text = w.ssd(w.system("root", [w.component("sub", source)]))
    problems = problems_of(make_package, text, extra={source: b"<not a zip/>"})
    assert len(problems) == 1 and problems[0].endswith(hint), problems


def test_type_and_kind_mismatch_of_connectors(make_package):
    text = w.ssd(w.system("root", [
        w.component("t", R + "Typed.fmu", w.connector("i_in", "input", "Real"),
                    w.connector("r_out", "input"), w.connector("i_out", "output", "Integer"),
                    w.connector("r_in", "input"))],
        [w.connection("t.i_out", "t.r_in")]))
    assert problems_of(make_package, text, fmus=["Typed"]) == [
        at(text, 'name="i_in"', 'Connector') + ": t.i_in: connector type Real does not "
        "match the FMU variable type Integer",
        at(text, 'name="r_out"', 'Connector') + ": t.r_out: connector kind 'input' does "
        "not match the FMU variable causality 'output'",
        at(text, '<ssd:Connection ', 'Connection') + ": t.r_in: type mismatch: Real input "
        "connected from Integer t.i_out",
    ]


def test_a_string_connection_is_refused_naming_where_it_is(make_package):
    text = w.ssd(w.system("root", [
        w.component("a", R + "Typed.fmu", w.connector("s_out", "output", "String")),
        w.component("b", R + "Typed.fmu", w.connector("s_in", "input", "String"))],
        [w.connection("a.s_out", "b.s_in")]))
    from orchestrator.build import read_model_info
    from orchestrator.master import Master
    from orchestrator.run import _Described

    config = load(make_package({"SystemStructure.ssd": text}, fmus=["Typed"]))
    models = {name: read_model_info(c.fmu) for name, c in config.components.items()}
    try:
        with pytest.raises(SystemStructureError) as err:
            Master(config, _Described(models))
    finally:
        config.close()
    assert err.value.problems == [
        at(text, '<ssd:Connection ', 'Connection') + ": connection a.s_out -> b.s_in: "
        "String connections are not supported"]


def test_source_not_output_and_target_not_input(make_package):
    text = w.ssd(w.system("root", [gain("a"), gain("b")], [
        w.connection("a.u", "b.u"),
        w.connection("a.y", "b.y"),
    ]))
    assert problems_of(make_package, text, fmus=["Gain"]) == [
        at(text, 'startConnector="u"', 'Connection') + ": a.u: connection source is a "
        "'input' variable (it must be an output or a parameter)",
        at(text, 'endConnector="y"', 'Connection') + ": b.y: connection target is a "
        "'output' variable (it must be an input); connected from a.y",
    ]


def test_parameter_may_feed_an_input(make_package):
    text = w.ssd(w.system("root", [
        w.component("a", R + "Gain.fmu", w.connector("k", "parameter")), gain("b")],
        [w.connection("a.k", "b.u")]))
    config = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    assert [(str(c.start), str(c.end)) for c in config.connections] == [("a.k", "b.u")]


def test_a_connection_to_a_parameter_is_named_as_not_supported(make_package):
    text = w.ssd(w.system("root", [
        w.component("a", R + "Gain.fmu", w.connector("k", "parameter")),
        w.component("b", R + "Gain.fmu", w.connector("k", "parameter"))],
        [w.connection("a.k", "b.k")]))
    assert problems_of(make_package, text) == [
        at(text, '<ssd:Connection ', 'Connection') + ": b.k: connection from a.k to a "
        "parameter: connections to parameters are not supported (give its value in a "
        "ParameterBinding)"]


def test_input_with_two_sources(make_package):
    text = w.ssd(w.system("root", [gain("fref"), gain("disturbance"), integrator("controller")], [
        w.connection("fref.y", "controller.u"),
        w.connection("disturbance.y", "controller.u"),
    ]))
    assert problems_of(make_package, text) == [
        at(text, 'startElement="disturbance"', 'Connection') + ": controller.u: connected "
        "from fref.y and from disturbance.y (an input takes one source)",
    ]


def test_fmu_missing_without_cosimulation_and_wrong_type(patch_md, make_package, test_fmus,
                                                         tmp_path):
    no_cs = tmp_path / "NoCS.fmu"
    shutil.copy(test_fmus["Gain"], no_cs)
    patch_md(no_cs, remove_cosimulation=True)
    text = w.ssd(w.system("root", [
        w.component("missing", R + "Missing.fmu"),
        w.component("me", R + "NoCS.fmu"),
        w.component("sub", R + "x.ssp", type_="application/x-ssp-package"),
        w.component("mex", R + "Gain.fmu", implementation="ModelExchange"),
    ]))
    assert problems_of(make_package, text, fmus=["Gain"], extra={R + "NoCS.fmu": no_cs}) == [
        at(text, 'missing', 'Component') + ": component missing: FMU file "
        "'resources/Missing.fmu' not found in the package",
        at(text, 'NoCS', 'Component') + ": component me: FMU 'resources/NoCS.fmu' does not "
        "support co-simulation (no <CoSimulation> in its modelDescription.xml)",
        at(text, 'x.ssp', 'Component') + ": component sub: unsupported component type "
        "'application/x-ssp-package' (only application/x-fmu-sharedlibrary FMUs and "
        "application/x-ssp-definition SSD files of the package can be run)",
        at(text, 'ModelExchange', 'Component') + ": component mex: implementation "
        "'ModelExchange' is not supported (this orchestrator runs co-simulation FMUs)",
    ]


def test_not_an_fmu(make_package):
    text = w.ssd(w.system("root", [w.component("g", R + "broken.fmu")]))
    [problem] = problems_of(make_package, text, extra={R + "broken.fmu": b"garbage"})
    assert problem.startswith(at(text, 'broken', 'Component') + ": component g: cannot read "
                              "the modelDescription.xml of 'resources/broken.fmu': ")


UNITS = w.units(("m", {"m": 1}), ("mm", {"m": 1, "factor": 0.001}), ("s", {"s": 1}))


def test_unit_conversion_mm_to_m_composed_with_linear_transformation(make_package):
    text = w.ssd(w.system("root", [gain("a", unit="mm"), gain("b", unit="m")], [
        w.connection("a.y", "b.u", w.linear(factor=2.0, offset=0.5)),
    ]), unit_defs=UNITS)
    config = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    [c] = config.connections
    # b.u = 2 * (1e-3 * a.y) + 0.5
    assert (c.factor, c.offset) == pytest.approx((2e-3, 0.5))


def test_suppress_unit_conversion(make_package):
    text = w.ssd(w.system("root", [gain("a", unit="mm"), gain("b", unit="m")], [
        w.connection("a.y", "b.u", w.linear(factor=3.0), suppress=True),
    ]), unit_defs=UNITS)
    [c] = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"])).connections
    assert (c.factor, c.offset) == (3.0, 0.0)


def test_fmu_units_apply_when_connectors_declare_none(patch_md, make_package, test_fmus, tmp_path):
    mm = tmp_path / "GainMM.fmu"
    shutil.copy(test_fmus["Gain"], mm)
    patch_md(mm, units={"y": "mm", "u": "mm"})
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainMM.fmu", w.connector("y", "output")),
        gain("b", unit="m")], [w.connection("a.y", "b.u")]), unit_defs=UNITS)
    path = make_package({"SystemStructure.ssd": text, R + "GainMM.fmu": mm}, fmus=["Gain"])
    [c] = load(path).connections
    assert c.factor == pytest.approx(1e-3)


def test_a_connector_unit_other_than_its_fmu_variables_is_converted_at_the_fmu(
        patch_md, make_package, test_fmus, tmp_path):
    # a.y is in m in its FMU but its connector says mm; b.u is in m in its FMU but its
    # connector says km. The value leaves a in m (x 1e3 to the connector's mm), goes mm
    # -> km on the connection (x 1e-6), and enters b in m (x 1e3): 1 m arrives as 1 m.
    metres = tmp_path / "GainM.fmu"
    shutil.copy(test_fmus["Gain"], metres)
    patch_md(metres, units={"y": "m", "u": "m"})
    units = w.units(("m", {"m": 1}), ("mm", {"m": 1, "factor": 0.001}),
                    ("km", {"m": 1, "factor": 1000.0}), ("s", {"s": 1}))
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainM.fmu", w.connector("y", "output", unit="mm")),
        w.component("b", R + "GainM.fmu", w.connector("u", "input", unit="km"))],
        [w.connection("a.y", "b.u", w.linear(factor=2.0))]), unit_defs=units)
    [c] = load(make_package({"SystemStructure.ssd": text, R + "GainM.fmu": metres})).connections
    # 2 x (in km) then back to m: b.u = 1e3 * (2 * 1e-6 * (1e3 * a.y)) = 2 a.y
    assert (c.factor, c.offset) == pytest.approx((2.0, 0.0), rel=1e-12)
    # a connector in s on a variable in m is a problem naming both
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainM.fmu", w.connector("y", "output", unit="s")),
        w.component("b", R + "GainM.fmu", w.connector("u", "input"))],
        [w.connection("a.y", "b.u")]), unit_defs=units)
    [problem] = problems_of(make_package, text, extra={R + "GainM.fmu": metres})
    assert problem == (at(text, 'unit="s"', "Connector")
                       + ": a.y: connector unit 's' and the FMU variable's unit 'm': "
                       "incompatible units: unit 'm' (m) cannot be converted to 's' (s)")
    # Said at the connector, once however many connections go through it, out of an
    # output or into an input; an undefined unit too. Unconnected, it is unused (a value
    # bound or set is in the variable's unit): a warning.
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainM.fmu", w.connector("y", "output", unit="s"),
                    w.connector("u", "input", unit="furlong")),
        w.component("b", R + "GainM.fmu", w.connector("u", "input")),
        w.component("c", R + "GainM.fmu", w.connector("u", "input")),
        w.component("d", R + "GainM.fmu", w.connector("y", "output"))],
        [w.connection("a.y", "b.u"), w.connection("a.y", "c.u"), w.connection("d.y", "a.u")]),
        unit_defs=units)
    problems = problems_of(make_package, text, extra={R + "GainM.fmu": metres})
    assert problems == [
        at(text, 'unit="s"', "Connector") + ": a.y: connector unit 's' and the FMU "
        "variable's unit 'm': incompatible units: unit 'm' (m) cannot be converted to "
        "'s' (s)",
        at(text, 'unit="furlong"', "Connector") + ": a.u: connector unit 'furlong' and "
        "the FMU variable's unit 'm': unit 'furlong' is not defined (neither in the SSD "
        "<Units> nor in the FMU's UnitDefinitions)"], problems
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainM.fmu", w.connector("u", "input", unit="s"))]),
        unit_defs=units)
    with pytest.warns(SspWarning, match=r"<Connector>: a\.u: connector unit 's' and the FMU "
                                        r"variable's unit 'm': .* \(unused: the connector is "
                                        r"not connected\)"):
        load(make_package({"SystemStructure.ssd": text, R + "GainM.fmu": metres}))


def test_two_variables_with_one_flattened_name_are_a_problem(make_package, test_fmus,
                                                             tmp_path):
    # Gain's "y" renamed "b.y" in a copy: component a's b.y and component a.b's y would
    # both be the result column (and parameter name) "a.b.y".
    dotted = w.copy_zip(test_fmus["Gain"], tmp_path / "GainDot.fmu", lambda name, data:
                        data.replace(b'name="y"', b'name="b.y"')
                        if name == "modelDescription.xml" else data)
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainDot.fmu", w.connector("b.y", "output")), gain("a.b")]))
    [problem] = problems_of(make_package, text, extra={R + "GainDot.fmu": dotted})
    assert problem == (at(text, 'name="a.b"', "Component") + ": component a.b: its variable "
                       "'y' and variable 'b.y' of component a (" + at(text, 'name="a"',
                       "Component") + ") are both 'a.b.y' (rename a component)")


def test_a_system_connector_fed_twice_is_named_and_not_walked_through(make_package):
    # A chain of 30 "diamonds" (s_i -> a_i -> s_i+1 and s_i -> b_i -> s_i+1): 2^30 paths
    # from a.y to b.u, which validation used to walk one by one. Each s_i+1 has two
    # sources: a problem each, and no path is followed through them.
    n = 30
    conns = [w.connection("a.y", "s0")]
    for i in range(n):
        conns += [w.connection(f"s{i}", f"p{i}"), w.connection(f"s{i}", f"q{i}"),
                  w.connection(f"p{i}", f"s{i + 1}"), w.connection(f"q{i}", f"s{i + 1}")]
    conns.append(w.connection(f"s{n}", "b.u"))
    names = [f"{x}{i}" for i in range(n) for x in "spq"] + [f"s{n}"]
    text = w.ssd(w.system("root", [gain("a"), gain("b")], conns,
                          [w.connector(name, "inout") for name in names]))
    problems = problems_of(make_package, text)
    assert problems == [
        at(text, f'startConnector="q{i}" endConnector="s{i + 1}"', "Connection")
        + f": s{i + 1}: connected from p{i} and from q{i} (a connector takes one source)"
        for i in range(n)]


def test_a_system_connector_declared_of_another_type_than_its_signal(make_package):
    text = w.ssd(w.system("root", [gain("a"), gain("b"), gain("c")], [
        w.connection("a.y", "flag"), w.connection("flag", "b.u"),
        w.connection("b.y", "x"), w.connection("x", "c.u")],
        [w.connector("flag", "inout", "Boolean"), w.connector("x", "inout", "Real")]))
    assert problems_of(make_package, text, fmus=["Gain"]) == [
        at(text, 'endConnector="flag"', "Connection") + ": a.y -> flag: system connector "
        "declared Boolean carries Real values"]


def test_incompatible_and_undefined_units(make_package):
    text = w.ssd(w.system("root", [gain("a", unit="mm"), gain("b", unit="s"),
                                   gain("c", unit="inch")], [
        w.connection("a.y", "b.u"),
        w.connection("a.y", "c.u"),
    ]), unit_defs=UNITS)
    assert problems_of(make_package, text, fmus=["Gain"]) == [
        at(text, 'endElement="b"', 'Connection') + ": a.y -> b.u: incompatible units: unit "
        "'mm' (m) cannot be converted to 's' (s)",
        at(text, 'endElement="c"', 'Connection') + ": a.y -> c.u: unit 'inch' is not defined "
        "(neither in the SSD <Units> nor in the FMU's UnitDefinitions)",
    ]


def _gain_fmu(patch_md, test_fmus, tmp_path, name, units, base_units=None):
    fmu = tmp_path / f"{name}.fmu"
    shutil.copy(test_fmus["Gain"], fmu)
    patch_md(fmu, units=units, base_units=base_units)
    return fmu


def test_fmu_units_defined_by_name_only_convert_to_nothing(patch_md, make_package,
                                                            test_fmus, tmp_path):
    # FMI 2.0 allows <Unit name="mm"/> without a BaseUnit: nothing says it is 1e-3 m, so
    # a.y in "m" into b.u in "mm" is a problem (it passed as 1 m = 1 mm); the same name
    # at both ends needs no conversion, and the SSD <Units> may define both.
    a = _gain_fmu(patch_md, test_fmus, tmp_path, "GainM", {"y": "m", "u": "m"})
    b = _gain_fmu(patch_md, test_fmus, tmp_path, "GainMM", {"y": "mm", "u": "mm"})
    files = {R + "GainM.fmu": a, R + "GainMM.fmu": b}
    comps = [w.component("a", R + "GainM.fmu", w.connector("y", "output")),
             w.component("b", R + "GainMM.fmu", w.connector("u", "input")),
             w.component("c", R + "GainMM.fmu", w.connector("u", "input"),
                         w.connector("y", "output"))]
    conns = [w.connection("a.y", "b.u"), w.connection("c.y", "b.u")]
    text = w.ssd(w.system("root", comps[:2], conns[:1]))
    [problem] = problems_of(make_package, text, extra=files)
    assert problem == (at(text, 'endElement="b"', "Connection") + ": a.y -> b.u: "
                       "incompatible units: unit 'm' is defined without a BaseUnit, so how "
                       "'m' converts to 'mm' is unknown (define both in the SSD <Units>)")
    same = w.ssd(w.system("root", comps[1:], [w.connection("c.y", "b.u")]))
    [c] = load(make_package({"SystemStructure.ssd": same, **files})).connections
    assert (c.factor, c.offset) == (1.0, 0.0)
    text = w.ssd(w.system("root", comps[:2], conns[:1]), unit_defs=UNITS)
    [c] = load(make_package({"SystemStructure.ssd": text, **files})).connections
    assert c.factor == pytest.approx(1e3)


def test_one_unit_name_defined_differently_by_the_ssd_and_an_fmu(patch_md, make_package,
                                                                 test_fmus, tmp_path):
    # The FMU's degC has its offset, the SSD's forgot it: which one a value in degC is in
    # is unknown (it used to be the SSD's, silently: 20 degC arrived as 20 K).
    fmu = _gain_fmu(patch_md, test_fmus, tmp_path, "GainC", {"y": "degC", "u": "K"},
                    {"degC": {"K": "1", "offset": "273.15"}, "K": {"K": "1"}})
    units = w.units(("degC", {"K": 1}), ("K", {"K": 1}))
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainC.fmu", w.connector("y", "output")),
        w.component("b", R + "GainC.fmu", w.connector("u", "input"))],
        [w.connection("a.y", "b.u")]), unit_defs=units)
    [problem] = problems_of(make_package, text, extra={R + "GainC.fmu": fmu})
    assert problem == (at(text, 'endElement="b"', "Connection") + ": a.y -> b.u: unit "
                       "'degC' is defined twice, differently: SI value = 1 x value + 0 (K) "
                       "in the SSD <Units>, SI value = 1 x value + 273.15 (K) in the "
                       "UnitDefinitions of a's FMU")
    # The same definitions in both are one unit: 20 degC arrives as 293.15 K.
    units = w.units(("degC", {"K": 1, "offset": 273.15}), ("K", {"K": 1}))
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainC.fmu", w.connector("y", "output")),
        w.component("b", R + "GainC.fmu", w.connector("u", "input"))],
        [w.connection("a.y", "b.u")]), unit_defs=units)
    [c] = load(make_package({"SystemStructure.ssd": text, R + "GainC.fmu": fmu})).connections
    assert (c.factor, c.offset) == pytest.approx((1.0, 273.15))


def test_unit_definitions_agree_to_the_digits_files_write(patch_md, make_package,
                                                           test_fmus, tmp_path):
    # The FMU writes deg as 0.0174532925199433 (15 digits), the SSD as pi/180 to 17: one
    # unit, and deg -> rad converts.
    fmu = _gain_fmu(patch_md, test_fmus, tmp_path, "GainDeg", {"y": "deg", "u": "rad"},
                    {"deg": {"rad": "1", "factor": "0.0174532925199433"}, "rad": {"rad": "1"}})
    units = w.units(("deg", {"rad": 1, "factor": repr(math.pi / 180)}), ("rad", {"rad": 1}))
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainDeg.fmu", w.connector("y", "output")),
        w.component("b", R + "GainDeg.fmu", w.connector("u", "input"))],
        [w.connection("a.y", "b.u")]), unit_defs=units)
    [c] = load(make_package({"SystemStructure.ssd": text, R + "GainDeg.fmu": fmu})).connections
    assert c.factor == pytest.approx(math.pi / 180, rel=1e-14)


def test_one_unit_name_defined_differently_by_two_fmus_at_one_connection(
        patch_md, make_package, test_fmus, tmp_path):
    # a's degC has the offset, b's not, and both ends say degC: no conversion is asked
    # for, but the value would change meaning on the way (it passed as is).
    a = _gain_fmu(patch_md, test_fmus, tmp_path, "GainC", {"y": "degC"},
                  {"degC": {"K": "1", "offset": "273.15"}})
    b = _gain_fmu(patch_md, test_fmus, tmp_path, "GainK", {"u": "degC"}, {"degC": {"K": "1"}})
    text = w.ssd(w.system("root", [
        w.component("a", R + "GainC.fmu", w.connector("y", "output")),
        w.component("b", R + "GainK.fmu", w.connector("u", "input"))],
        [w.connection("a.y", "b.u")]))
    [problem] = problems_of(make_package, text, extra={R + "GainC.fmu": a,
                                                       R + "GainK.fmu": b})
    assert problem == (at(text, 'endElement="b"', "Connection") + ": a.y -> b.u: unit "
                       "'degC' is defined twice, differently: SI value = 1 x value + 273.15 "
                       "(K) in the UnitDefinitions of a's FMU, SI value = 1 x value + 0 (K) "
                       "in the UnitDefinitions of b's FMU")


def test_every_problem_is_reported_together(make_package):
    text = w.ssd(w.system("root", [
        w.component("missing", R + "Missing.fmu"), gain("a"), gain("b"), integrator("i")], [
        w.connection("a.y", "i.u"),
        w.connection("b.y", "i.u"),
        w.connection("a.u", "b.u"),
        w.connection("ghost.y", "b.u"),
    ]))
    path = make_package({"SystemStructure.ssd": text}, fmus=["Gain", "Integrator"])
    with pytest.raises(SystemStructureError, match=r"\(SystemStructure.ssd\): 4 problems in "
                                                   r"the system structure:\n  - ") as err:
        load(path)
    lines = [int(re.match(r"SystemStructure.ssd:(\d+)", p).group(1)) for p in err.value.problems]
    assert lines == sorted(lines)


def nested_text():
    inner = w.system("sub", [gain("g1"), gain("g2")], [
        w.connection("in1", "g1.u", w.linear(factor=2.0)),
        w.connection("g1.y", "g2.u"),
        w.connection("g2.y", "out1", w.linear(offset=1.0)),
    ], system_connectors=[w.connector("in1", "input"), w.connector("out1", "output")])
    return w.ssd(w.system("root", [gain("src"), inner, integrator("sink")], [
        w.connection("src.y", "sub.in1"),
        w.connection("sub.out1", "sink.u", w.linear(factor=3.0)),
    ]))


def flat_text():
    return w.ssd(w.system("root", [gain("src"), gain("sub.g1"), gain("sub.g2"),
                                   integrator("sink")], [
        w.connection("src.y", "sub.g1.u", w.linear(factor=2.0)),
        w.connection("sub.g1.y", "sub.g2.u"),
        w.connection("sub.g2.y", "sink.u", w.linear(factor=3.0, offset=3.0)),
    ]))


def _shape(config):
    comps = {n: (c.fmu.name, c.parameters) for n, c in config.components.items()}
    conns = sorted((str(c.start), str(c.end), c.factor, c.offset) for c in config.connections)
    return comps, conns, config.experiment


def test_nested_systems_flatten_to_the_flat_system(make_package):
    fmus = ["Gain", "Integrator"]
    nested = load(make_package({"SystemStructure.ssd": nested_text()}, fmus=fmus))
    flat = load(make_package({"SystemStructure.ssd": flat_text()}, fmus=fmus))
    assert _shape(nested) == _shape(flat)
    assert _shape(nested)[1] == [("src.y", "sub.g1.u", 2.0, 0.0),
                                 ("sub.g1.y", "sub.g2.u", 1.0, 0.0),
                                 ("sub.g2.y", "sink.u", 3.0, 3.0)]


def test_experiment_from_default_experiment_and_annotation(make_package):
    text = w.ssd(w.system("root", [gain("g")]), start=0.5, stop=2.5, step_annotation=0.01)
    config = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    assert (config.experiment.start_time, config.experiment.stop_time,
            config.experiment.step_size) == (0.5, 2.5, 0.01)


def test_several_ssds_and_info(make_package):
    one = w.ssd(w.system("root", [gain("g"), integrator("i")], [w.connection("g.y", "i.u")]),
                stop=1.0)
    two = w.ssd(w.system("root", [gain("h")]), name="second")
    path = make_package({"SystemStructure.ssd": one, "second.ssd": two},
                        fmus=["Gain", "Integrator"])
    assert list(load(path, ssd="second.ssd").components) == ["h"]
    description = info(path)
    assert description["ssd_files"] == ["SystemStructure.ssd", "second.ssd"]
    # Nothing is bound: every parameter has the start value of its FMU (orch_gain.py,
    # orch_integrator.py); the test FMUs declare no units.
    assert description["components"] == {
        "g": {"fmu": "resources/Gain.fmu", "parameters": {}, "defaults": {"k": 1.0},
              "units": {}, "order": ["k"], "overridden": {}, "same": [], "bound": [],
              "outputs": {"y": ""}},
        "i": {"fmu": "resources/Integrator.fmu", "parameters": {}, "defaults": {"x0": 0.0},
              "units": {}, "order": ["x0"], "overridden": {}, "same": [], "bound": [],
              "outputs": {"x": ""}}}
    assert "    k = 1.0  (FMU start value)" in format_info(description).splitlines()
    assert "    outputs: y" in format_info(description).splitlines()
    assert description["connections"] == ["g.y -> i.u"]
    assert description["experiment"] == {"start_time": 0.0, "stop_time": 1.0,
                                         "step_size": None}


def test_parameter_route_to_an_output_is_reported(make_package):
    text = w.ssd(w.system("root", [gain("g")], [w.connection("K", "g.y")],
                          system_connectors=[w.connector("K", "parameter")]))
    line = w.line_of(text, "<ssd:Connection ")
    assert problems_of(make_package, text, fmus=["Gain"]) == [
        f"SystemStructure.ssd:{line} <Connection>: g.y: connected from system connector K but "
        f"is a 'output' variable (an input or parameter is expected)"]


def test_cycle_through_system_connectors_is_reported(make_package):
    # A cycle a value can enter has a connector with two sources: where it enters.
    inner = w.system("sub", [], [w.connection("a", "b"), w.connection("b", "a")],
                     system_connectors=[w.connector("a", "inout"), w.connector("b", "inout")])
    text = w.ssd(w.system("root", [gain("g"), inner], [w.connection("g.y", "sub.a")]))
    line = w.line_of(text, 'endElement="sub" endConnector="a"')
    assert problems_of(make_package, text, fmus=["Gain"]) == [
        f"SystemStructure.ssd:{line} <Connection>: sub.a: connected from sub.b and from g.y "
        f"(a connector takes one source)"]


def test_step_size_falls_back_to_the_smallest_fmu_default(patch_md, make_package, test_fmus,
                                                          tmp_path):
    files = {}
    for name, step in (("Fast", "0.002"), ("Slow", "0.05")):
        path = tmp_path / f"{name}.fmu"
        shutil.copy(test_fmus["Gain"], path)
        patch_md(path, default_experiment={"stepSize": step})
        files[R + f"{name}.fmu"] = path
    text = w.ssd(w.system("root", [w.component("a", R + "Slow.fmu"),
                                   w.component("b", R + "Fast.fmu")]), stop=1.0)
    config = load(make_package({"SystemStructure.ssd": text, **files}))
    assert config.experiment.step_size == 0.002
    annotated = w.ssd(w.system("root", [w.component("a", R + "Slow.fmu")]),
                      step_annotation=0.1)
    config = load(make_package({"SystemStructure.ssd": annotated, **files}))
    assert config.experiment.step_size == 0.1


def test_model_descriptions_are_cached_by_content(test_fmus, tmp_path, monkeypatch):
    """A package is extracted into a new folder for every run: the same FMU under another
    path is not parsed again, a changed modelDescription.xml is, and a file that is no
    zip archive gets fmpy's own error."""

    from orchestrator import validate

    calls = []
    real = validate.read_model_description

    def counting(path, *args, **kwargs):
        calls.append(path)
        return real(path, *args, **kwargs)

    monkeypatch.setattr(validate, "read_model_description", counting)
    monkeypatch.setattr(validate, "_md_cache", {})
    monkeypatch.setattr(validate, "_md_keys", {})
    first, second = tmp_path / "a" / "Gain.fmu", tmp_path / "b" / "Gain.fmu"
    for path in (first, second):
        path.parent.mkdir()
        shutil.copy(test_fmus["Gain"], path)
    md = validate.model_description(first)
    assert validate.model_description(second) is md
    assert validate.validated_model_description(second) is md
    assert calls == [str(first)]

    changed = tmp_path / "c" / "Gain.fmu"
    changed.parent.mkdir()
    w.copy_zip(test_fmus["Gain"], changed, lambda name, data: data.replace(
        b'description="', b'description="changed: ', 1)
        if name == "modelDescription.xml" else data)
    assert validate.validated_model_description(changed) is None
    other = validate.model_description(changed)
    assert other is not md and other.description.startswith("changed: ")
    assert len(calls) == 2

    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"not a zip")
    assert validate.validated_model_description(junk) is None
    with pytest.raises(Exception, match="(?i)zip"):
        validate.model_description(junk)


def test_the_model_description_cache_is_bounded(test_fmus, tmp_path, monkeypatch):
    """At most _MD_CACHE_SIZE descriptions are kept, the oldest dropped first."""
    from orchestrator import validate

    monkeypatch.setattr(validate, "_md_cache", {})
    monkeypatch.setattr(validate, "_md_keys", {})
    monkeypatch.setattr(validate, "_MD_CACHE_SIZE", 2)
    for name in ("Gain", "Integrator", "Source"):
        validate.model_description(test_fmus[name])
    assert len(validate._md_cache) == 2
    assert validate.validated_model_description(test_fmus["Gain"]) is None  # the oldest
    assert validate.validated_model_description(test_fmus["Integrator"]) is not None
    assert validate.validated_model_description(test_fmus["Source"]) is not None


def test_a_rewrite_in_place_is_read_again_and_a_huge_description_is_not_hashed(
        test_fmus, tmp_path, monkeypatch):
    """Same path, size and modification time (an unzip of fixed-date entries over the old
    file): the changed content is read, not the cached one. A modelDescription.xml over
    the hashing bound is read by fmpy each time, never inflated for a key."""
    import os

    from orchestrator import validate

    monkeypatch.setattr(validate, "_md_cache", {})
    monkeypatch.setattr(validate, "_md_keys", {})

    def variant(path, old: bytes, new: bytes):
        w.copy_zip(test_fmus["Gain"], path, lambda name, data: data.replace(old, new, 1)
                   if name == "modelDescription.xml" else data)

    fmu = tmp_path / "Gain.fmu"
    variant(fmu, b'description="', b'description="aaaaa ')
    st = fmu.stat()
    assert validate.model_description(fmu).description.startswith("aaaaa ")
    variant(fmu, b'description="', b'description="bbbbb ')
    os.utime(fmu, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert fmu.stat().st_size == st.st_size and fmu.stat().st_mtime_ns == st.st_mtime_ns
    assert validate.model_description(fmu).description.startswith("bbbbb ")

    monkeypatch.setattr(validate, "_MD_HASHED_BYTES", 100)
    monkeypatch.setattr(validate, "_md_keys", {})
    assert validate._md_key(fmu) is None
    assert validate.model_description(fmu).description.startswith("bbbbb ")


def test_info_groups_the_outputs_of_a_vector_in_runs_of_one_unit():
    from orchestrator.loader import _outputs_text

    outputs = {"q[1]": "rad", "q[2]": "rad", "F[1]": "N", "F[2]": "N", "F[3]": "N.m",
               "quat[1]": "", "quat[2]": "", "t": "s", "x[2]": "m", "x[4]": "m", "n": ""}
    assert _outputs_text(outputs) == ("q[1..2] rad, F[1..2] N, F[3] N.m, quat[1..2], t s, "
                                      "x[2] m, x[4] m, n")
