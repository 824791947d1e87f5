"""Parameter bindings (orchestrator.parameters): precedence, prefix, .ssv/.ssm, types, units.

Precedence expected here is the rule of the SSP 1.0 schema documentation of
ParameterBindings: later bindings of one element override earlier ones; bindings at a
higher hierarchy level override lower ones.
"""

import shutil
import warnings

import pytest
import sspwriter as w

from orchestrator.errors import SspWarning, SystemStructureError
from orchestrator.loader import load

R = "resources/"


def real(name, value, unit=None):
    return w.parameter(name, "Real", value, unit)


def inline(*params, prefix=None, mapping=None):
    return w.binding(w.parameter_set(*params), prefix=prefix, mapping=mapping)


def gain(name, *bindings_):
    return w.component(name, R + "Gain.fmu", w.connector("u", "input"),
                       w.connector("y", "output"), params=w.bindings(*bindings_))


def params_of(make_package, text, fmus=("Gain",), extra=None):
    config = load(make_package({"SystemStructure.ssd": text, **(extra or {})}, fmus=fmus))
    return {n: c.parameters for n, c in config.components.items()}


def problems_of(make_package, text, fmus=("Gain",), extra=None):
    with pytest.raises(SystemStructureError) as err:
        load(make_package({"SystemStructure.ssd": text, **(extra or {})}, fmus=fmus))
    return err.value.problems


def test_component_binding(make_package):
    text = w.ssd(w.system("root", [gain("g", inline(real("k", 2.5)))]))
    assert params_of(make_package, text) == {"g": {"k": 2.5}}


def test_later_binding_of_one_element_wins(make_package):
    text = w.ssd(w.system("root", [gain("g", inline(real("k", 1.0)), inline(real("k", 2.0)))]))
    assert params_of(make_package, text) == {"g": {"k": 2.0}}


def test_system_level_overrides_component_level(make_package):
    text = w.ssd(w.system("root", [gain("g", inline(real("k", 1.0))), gain("h")],
                          params=w.bindings(inline(real("g.k", 7.0), real("h.k", 3.0)))))
    assert params_of(make_package, text) == {"g": {"k": 7.0}, "h": {"k": 3.0}}


def test_top_level_overrides_subsystem_and_component(make_package):
    sub = w.system("sub", [gain("g", inline(real("k", 1.0)))],
                   params=w.bindings(inline(real("g.k", 2.0))))
    text = w.ssd(w.system("root", [sub], params=w.bindings(inline(real("sub.g.k", 3.0)))))
    assert params_of(make_package, text) == {"sub.g": {"k": 3.0}}
    text = w.ssd(w.system("root", [sub]))
    assert params_of(make_package, text) == {"sub.g": {"k": 2.0}}


def test_prefix_targets_one_element(make_package):
    text = w.ssd(w.system("root", [gain("g"), gain("h")],
                          params=w.bindings(inline(real("k", 4.0), prefix="h."))))
    assert params_of(make_package, text) == {"g": {}, "h": {"k": 4.0}}


def test_external_ssv_with_prefix(make_package):
    ssv = w.parameter_set(real("k", 5.0), root=True)
    text = w.ssd(w.system("root", [gain("g")],
                          params=w.bindings(w.binding(source="params/g.ssv", prefix="g."))))
    assert params_of(make_package, text, extra={"params/g.ssv": ssv}) == {"g": {"k": 5.0}}


def test_external_ssm_renames_and_transforms(make_package):
    ssv = w.parameter_set(real("gain_mm", 2.0), root=True)
    ssm = w.parameter_mapping(w.mapping_entry("gain_mm", "g.k", w.linear(10.0, 1.0)), root=True)
    text = w.ssd(w.system("root", [gain("g")], params=w.bindings(
        w.binding(source="p.ssv", mapping_source="m.ssm"))))
    # k = 10 * 2 + 1
    assert params_of(make_package, text, extra={"p.ssv": ssv, "m.ssm": ssm}) == \
        {"g": {"k": 21.0}}


def test_one_mapping_source_feeds_every_target_it_is_mapped_to(make_package):
    ssv = w.parameter_set(real("gain", 2.0), root=True)
    ssm = w.parameter_mapping(w.mapping_entry("gain", "g.k"),
                              w.mapping_entry("gain", "h.k", w.linear(3.0)), root=True)
    text = w.ssd(w.system("root", [gain("g"), gain("h")], params=w.bindings(
        w.binding(source="p.ssv", mapping_source="m.ssm"))))
    assert params_of(make_package, text, extra={"p.ssv": ssv, "m.ssm": ssm}) == \
        {"g": {"k": 2.0}, "h": {"k": 6.0}}


def test_inline_mapping_after_prefix(make_package):
    mapping = w.parameter_mapping(w.mapping_entry("g.gain", "g.k"))
    text = w.ssd(w.system("root", [gain("g")], params=w.bindings(
        inline(real("gain", 3.0), prefix="g.", mapping=mapping))))
    assert params_of(make_package, text) == {"g": {"k": 3.0}}


def test_mapping_entries_that_do_nothing_or_undo_another_are_warned_about(make_package):
    # "gian" names no parameter: the value of "gain" goes in under its own name (and is
    # ignored, matching no variable); two entries to "k": the later value wins.
    mapping = w.parameter_mapping(w.mapping_entry("gian", "k"), w.mapping_entry("a", "k"),
                                  w.mapping_entry("b", "k"))
    text = w.ssd(w.system("root", [gain("g", inline(real("a", 1.0), real("b", 2.0),
                                                    real("gain", 3.0), mapping=mapping))]))
    with pytest.warns(SspWarning) as caught:
        assert params_of(make_package, text) == {"g": {"k": 2.0}}
    messages = [str(c.message) for c in caught]
    assert any("MappingEntry source 'gian' names no parameter of the parameter set it "
               "maps: the entry is ignored" in m for m in messages), messages
    line_a, line_b = (w.line_of(text, f'source="{name}"') for name in "ab")
    assert any(f"SystemStructure.ssd:{line_b} <MappingEntry>: MappingEntry target 'k' is "
               f"also the target of the entry at SystemStructure.ssd:{line_a} "
               "<MappingEntry>: the later value wins" in m for m in messages), messages


def typed(*bindings_):
    return w.component("t", R + "Typed.fmu", params=w.bindings(*bindings_))


def test_typed_values_and_value_mappings(make_package):
    mapping = w.parameter_mapping(
        w.mapping_entry("invert", "invert", w.value_map("Boolean", [(False, True)])),
        w.mapping_entry("offset", "offset", w.value_map("Integer", [(3, 30)])))
    text = w.ssd(w.system("root", [typed(w.binding(w.parameter_set(
        w.parameter("gain", "Real", -1.5), w.parameter("offset", "Integer", 3),
        w.parameter("invert", "Boolean", False), w.parameter("label", "String", "abc")),
        mapping=mapping))]))
    values = params_of(make_package, text, fmus=["Typed"])["t"]
    assert values == {"gain": -1.5, "offset": 30, "invert": True, "label": "abc"}
    assert [type(values[k]) for k in ("gain", "offset", "invert", "label")] == \
        [float, int, bool, str]


UNITS = w.units(("m", {"m": 1}), ("mm", {"m": 1, "factor": 0.001}), ("s", {"s": 1}))


@pytest.fixture
def gain_in_m(test_fmus, tmp_path, patch_md):
    path = tmp_path / "GainM.fmu"
    shutil.copy(test_fmus["Gain"], path)
    patch_md(path, units={"k": "m"})
    return path


def test_real_value_in_mm_is_converted_to_the_fmu_unit(make_package, gain_in_m):
    text = w.ssd(w.system("root", [w.component("g", R + "GainM.fmu", params=w.bindings(
        inline(real("k", 250.0, unit="mm"))))]), unit_defs=UNITS)
    assert params_of(make_package, text, extra={R + "GainM.fmu": gain_in_m}) == \
        {"g": {"k": pytest.approx(0.25)}}


def test_a_value_for_a_variable_without_unit_takes_its_connectors_unit(make_package,
                                                                       test_fmus):
    # Gain's k has no unit in its FMU; its connector says m: 250 mm arrive as 0.25, as a
    # connection into that connector would deliver them.
    text = w.ssd(w.system("root", [w.component(
        "g", R + "Gain.fmu", w.connector("k", "parameter", unit="m"),
        params=w.bindings(inline(real("k", 250.0, unit="mm"))))]), unit_defs=UNITS)
    assert params_of(make_package, text, fmus=["Gain"]) == {"g": {"k": pytest.approx(0.25)}}


def test_ssv_units_and_suppressed_conversion(make_package, gain_in_m):
    ssv = w.parameter_set(real("k", 250.0, unit="mm"), root=True,
                          unit_defs=w.units(("mm", {"m": 1, "factor": 0.001}), ("m", {"m": 1})))
    ssm = w.parameter_mapping(w.mapping_entry("k", "k", w.linear(2.0), suppress=True), root=True)
    comp = w.component("g", R + "GainM.fmu", params=w.bindings(
        w.binding(source="p.ssv"), w.binding(source="p.ssv", prefix="", mapping_source="m.ssm")))
    extra = {R + "GainM.fmu": gain_in_m, "p.ssv": ssv, "m.ssm": ssm}
    # the second binding wins: no unit conversion, factor 2
    assert params_of(make_package, w.ssd(w.system("root", [comp])), extra=extra) == \
        {"g": {"k": 500.0}}


def test_a_parameter_set_unit_defined_otherwise_than_the_ssds_is_a_problem(make_package,
                                                                           gain_in_m):
    # The .ssv's "m" is 2 SI metres, the SSD's 1: 250 mm in m is then 0.125 or 0.25 (the
    # .ssv's used to win, silently). The same definition twice is one unit.
    def value_of(m_factor):
        ssv = w.parameter_set(real("k", 250.0, unit="mm"), root=True, unit_defs=w.units(
            ("mm", {"m": 1, "factor": 0.001}), ("m", {"m": 1, "factor": m_factor})))
        text = w.ssd(w.system("root", [w.component("g", R + "GainM.fmu", params=w.bindings(
            w.binding(source="p.ssv")))]), unit_defs=UNITS)
        extra = {R + "GainM.fmu": gain_in_m, "p.ssv": ssv}
        try:
            return params_of(make_package, text, extra=extra)["g"]["k"]
        except SystemStructureError as exc:
            return exc.problems

    assert value_of(1.0) == pytest.approx(0.25)
    [problem] = value_of(2.0)
    assert problem.endswith("unit 'm' is defined twice, differently: SI value = 2 x value "
                            "+ 0 (m) in the parameter set, SI value = 1 x value + 0 (m) in "
                            "the SSD <Units>"), problem


def test_system_connector_parameter_reaches_connected_fmu_variables(make_package):
    text = w.ssd(w.system("root", [
        w.component("g", R + "Gain.fmu", w.connector("k", "parameter")),
        w.component("h", R + "Gain.fmu", w.connector("u", "input"))],
        [w.connection("K", "g.k"), w.connection("K", "h.u", w.linear(factor=2.0))],
        system_connectors=[w.connector("K", "parameter")],
        params=w.bindings(inline(real("K", 1.5)))))
    assert params_of(make_package, text) == {"g": {"k": 1.5}, "h": {"u": 3.0}}


@pytest.mark.parametrize(("via", "value", "unit"), [
    (None, 0.25, "m"),     # S has no unit: the value meets mm first, then enters k in m
    (None, 250.0, "mm"),
    ("m", 0.25, "m"),
    ("mm", 0.25, "m"),
])
def test_a_value_through_a_system_connector_is_converted_once(make_package, gain_in_m, via,
                                                              value, unit):
    # S -> g.k, whose connector says mm while the FMU variable is in m: 0.25 m arrive as
    # 0.25 whatever S declares.
    units = w.units(("m", {"m": 1}), ("mm", {"m": 1, "factor": 0.001}))
    text = w.ssd(w.system("root", [
        w.component("g", R + "GainM.fmu", w.connector("k", "parameter", unit="mm"))],
        [w.connection("S", "g.k")],
        system_connectors=[w.connector("S", "parameter", unit=via)],
        params=w.bindings(inline(real("S", value, unit=unit)))), unit_defs=units)
    assert params_of(make_package, text, extra={R + "GainM.fmu": gain_in_m}) == \
        {"g": {"k": pytest.approx(0.25, rel=1e-12)}}


def test_a_parameter_route_written_from_its_target_sets_the_parameter(make_package):
    # SSP 1.0, ssd:Connection: the kinds, not start and end, give the direction; an
    # element's parameter may be either end, so the system connector decides here.
    text = w.ssd(w.system("root", [
        w.component("g", R + "Gain.fmu", w.connector("k", "parameter"))],
        [w.connection("g.k", "S")],
        system_connectors=[w.connector("S", "parameter")],
        params=w.bindings(inline(real("S", 2.5)))))
    assert params_of(make_package, text) == {"g": {"k": 2.5}}


def test_a_unit_problem_on_a_parameter_route_is_reported(make_package, gain_in_m):
    text = w.ssd(w.system("root", [
        w.component("g", R + "GainM.fmu", w.connector("k", "parameter"))],
        [w.connection("S", "g.k")],
        system_connectors=[w.connector("S", "parameter", unit="s")],
        params=w.bindings(inline(real("S", 1.0, unit="s")))), unit_defs=UNITS)
    [problem] = problems_of(make_package, text, extra={R + "GainM.fmu": gain_in_m})
    assert "parameter 'S' bound at 'root': " in problem
    assert problem.endswith("S -> g.k: incompatible units: unit 's' (s) cannot be converted "
                            "to 'm' (m)"), problem


def test_binding_problems(make_package):
    text = w.ssd(w.system("root", [
        gain("g", inline(real("nope", 1.0), real("y", 1.0), w.parameter("k", "Integer", 2))),
        w.component("t", R + "Typed.fmu")],
        params=w.bindings(inline(real("ghost.k", 1.0)), w.binding(source="missing.ssv"))),
        unit_defs=UNITS)
    loc = w.line_of
    problems = problems_of(make_package, text, fmus=["Gain", "Typed"])
    y, k = (loc(text, f'<ssv:Parameter name="{n}"') for n in ("y", "k"))
    binding = loc(text, 'source="missing.ssv"')
    # The names that match nothing (ghost.k, g.nope) are ignored: see the test below.
    assert problems == [
        f"SystemStructure.ssd:{binding} <ParameterBinding>: parameter file 'missing.ssv' not "
        f"found in the package",
        f"SystemStructure.ssd:{y} <Parameter>: g.y: parameter binding "
        f"to a 'output' variable with initial 'calculated' and variability 'continuous', "
        f"which cannot be set before initialization",
        f"SystemStructure.ssd:{k} <Parameter>: g.k: type mismatch: "
        f"Integer value for a Real variable",
    ]


def test_names_that_match_nothing_are_ignored_with_a_warning(make_package):
    # SSP 1.0, ParameterBindings: names of a parameter source that match no variable "are
    # ignored"; one set may serve several systems. Each is reported, with its line.
    text = w.ssd(w.system("root", [gain("g", inline(real("nope", 1.0), real("k", 2.0)))],
                          params=w.bindings(inline(real("ghost.k", 1.0),
                                                   real("g.also_nope", 3.0)))))
    loc = w.line_of
    with pytest.warns(SspWarning) as caught:
        config = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    assert config.components["g"].parameters == {"k": 2.0}
    ghost, also, nope = (loc(text, f'name="{n}"') for n in ("ghost.k", "g.also_nope", "nope"))
    expected = [
        f"SystemStructure.ssd:{ghost} <Parameter>: parameter 'ghost.k' bound at 'root' matches "
        f"no element or system connector: the binding of it is ignored",
        f"SystemStructure.ssd:{also} <Parameter>: g.also_nope: 'resources/Gain.fmu' has no "
        f"variable 'also_nope': the binding of it is ignored",
        f"SystemStructure.ssd:{nope} <Parameter>: g.nope: 'resources/Gain.fmu' has no "
        f"variable 'nope': the binding of it is ignored",
    ]
    assert sorted(config.warnings) == sorted(expected)
    assert sorted(str(c.message) for c in caught) == sorted(expected)


def test_a_value_for_a_system_connector_that_leads_nowhere_is_ignored_with_a_warning(
        make_package):
    # As OMSimulator's testsuite writes it (toplevelparameter2): a top-level parameter
    # connector no connection leads to an FMU. Given with --set, the name is an error.
    text = w.ssd(w.system("root", [gain("g", inline(real("k", 2.0)))],
                          system_connectors=[w.connector("S", "parameter")],
                          params=w.bindings(inline(real("S", 1.0)))))
    with pytest.warns(SspWarning) as caught:
        config = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    assert config.components["g"].parameters == {"k": 2.0}
    line = w.line_of(text, 'name="S"', 2)
    assert [str(c.message) for c in caught] == [
        f"SystemStructure.ssd:{line} <Parameter>: parameter 'S' bound at 'root' reaches no "
        f"FMU: system connector 'S' is connected to no FMU variable: the binding of it is "
        f"ignored"]
    with pytest.raises(SystemStructureError, match="override S=3: 'S': system connector 'S' "
                                                   "is connected to no FMU variable"):
        load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]), parameters={"S": 3})


def test_thousands_of_unmatched_names_give_twenty_warnings_and_a_count(make_package):
    names = [real(f"nope{k}", 1.0) for k in range(2000)]
    text = w.ssd(w.system("root", [gain("g", inline(*names))]))
    with pytest.warns(SspWarning) as caught:
        config = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    assert len(config.warnings) == 2000 and len(caught) == 21
    assert str(caught[-1].message) == "... and 1980 more (all in SystemConfig.warnings)"


def test_incompatible_unit_of_a_parameter_value(make_package, gain_in_m):
    text = w.ssd(w.system("root", [w.component("g", R + "GainM.fmu", params=w.bindings(
        inline(real("k", 1.0, unit="s"))))]), unit_defs=UNITS)
    [problem] = problems_of(make_package, text, extra={R + "GainM.fmu": gain_in_m})
    line = w.line_of(text, 'name="k"')
    assert problem == (f"SystemStructure.ssd:{line} <Parameter>: g.k: "
                       f"incompatible units: unit 's' (s) cannot be converted to 'm' (m)")


def test_schema_error_in_external_ssv_names_its_line(make_package):
    ssv = w.parameter_set(real("k", 1.0), root=True).replace('<ssv:Real value="1.0"/>',
                                                             '<ssv:Real valu="1.0"/>')
    text = w.ssd(w.system("root", [gain("g")], params=w.bindings(w.binding(source="p.ssv"))))
    line = w.line_of(ssv, "valu=")
    element = "Element '{http://ssp-standard.org/SSP1/SystemStructureParameterValues}Real'"
    assert problems_of(make_package, text, extra={"p.ssv": ssv}) == [
        f"p.ssv:{line}: schema: {element}, attribute 'valu': The attribute 'valu' is not "
        f"allowed.",
        f"p.ssv:{line}: schema: {element}: The attribute 'value' is required but missing.",
    ]


def test_a_value_outside_the_fmus_min_max_is_a_warning_at_its_binding(make_package,
                                                                       test_fmus, tmp_path):
    """FMI 2.0 (2.2.7): min and max are the range the FMU works in; a bound value outside
    it is a warning at the binding (the FMU may still refuse it when it runs)."""
    import io
    import zipfile

    out = io.BytesIO()
    with zipfile.ZipFile(test_fmus["Gain"]) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                at = text.index("<Real", text.index('name="k"'))
                data = (text[:at] + '<Real min="0" max="10"' + text[at + 5:]).encode()
            zout.writestr(item, data)
    bounded = tmp_path / "BoundedGain.fmu"
    bounded.write_bytes(out.getvalue())
    for value, said in [(-1.0, "is below the min = 0.0 its FMU declares"),
                        (20.0, "is above the max = 10.0 its FMU declares"), (5.0, None)]:
        text = w.ssd(w.system("root", [gain("g", inline(real("k", value)))]))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            params = params_of(make_package, text, fmus=(),
                               extra={"resources/Gain.fmu": bounded})
        assert params == {"g": {"k": value}}
        ranged = [str(c.message) for c in caught if "its FMU declares" in str(c.message)]
        if said is None:
            assert ranged == []
        else:
            assert ranged == [f"{at_(text)}: g.k = {value!r} {said}"], ranged


def at_(text):
    line = w.line_of(text, '<ssv:Parameter name="k"')
    return f"SystemStructure.ssd:{line} <Parameter>"
