"""Parameter overrides from outside the package (``--parameter-set FILE.ssv``, ``--set
NAME=VALUE``, ``run(..., parameter_sets=, parameters=)``): they rank above every binding
of the package, later over earlier, are typed and unit-converted for the FMU variable, and
every bad one is named before any FMU is instantiated."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import sspwriter as w

from orchestrator import build
from orchestrator.cli import main
from orchestrator.errors import SspWarning, SystemStructureError
from orchestrator.loader import format_info, info
from orchestrator.record import read_csv
from orchestrator.run import run

MS = w.units(("ms", {"s": "1", "factor": "0.001"}))


def package(tmp_path, test_fmus, c_fmu, typed_params=""):
    """src (y = a t + b; a = 1, b = 0.5 inline) -> sub.g (k = 2 inline) -> t.r_in (Typed,
    bound ``typed_params``); c (CCounter) with k = 3 from ``resources/c.ssv``."""
    src = w.component("src", "resources/Source.fmu", w.connector("y", "output"),
                      params=w.bindings(w.binding(values=w.parameter_set(
                          w.parameter("a", "Real", 1.0), w.parameter("b", "Real", 0.5)))))
    gain = w.component("g", "resources/Gain.fmu", w.connector("u", "input"),
                       w.connector("y", "output"),
                       params=w.bindings(w.binding(values=w.parameter_set(
                           w.parameter("k", "Real", 2.0)))))
    sub = w.system("sub", [gain], [w.connection("in", "g.u"), w.connection("g.y", "out")],
                   system_connectors=[w.connector("in", "input"), w.connector("out", "output")])
    typed = w.component("t", "resources/Typed.fmu", w.connector("r_in", "input"),
                        w.connector("r_out", "output"), w.connector("i_out", "output", "Integer"),
                        w.connector("b_out", "output", "Boolean"), params=typed_params)
    c = w.component("c", "resources/CCounter.fmu", w.connector("count", "output", "Integer"),
                    params=w.bindings(w.binding(source="resources/c.ssv")))
    links = [w.connection("src.y", "sub.in"), w.connection("sub.out", "t.r_in")]
    files = {
        "SystemStructure.ssd": w.ssd(w.system("top", [src, sub, typed, c], links),
                                     stop=0.2, step_annotation=0.1),
        "resources/c.ssv": w.parameter_set(w.parameter("k", "Real", 3.0), root=True),
        "resources/Source.fmu": test_fmus["Source"], "resources/Gain.fmu": test_fmus["Gain"],
        "resources/Typed.fmu": test_fmus["Typed"], "resources/CCounter.fmu": c_fmu}
    return w.write_ssp(tmp_path / "p.ssp", files)


def ssv(tmp_path, name, *params, unit_defs=""):
    path = tmp_path / name
    path.write_text(w.parameter_set(*params, unit_defs=unit_defs, root=True), encoding="utf-8")
    return path


def test_overrides_rank_above_the_package_later_over_earlier(tmp_path, test_fmus, c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu)
    first = ssv(tmp_path, "first.ssv", w.parameter("src.a", "Real", 10.0),
                w.parameter("src.b", "Real", 7.0), w.parameter("c.k", "Real", 4.0))
    second = ssv(tmp_path, "second.ssv", w.parameter("src.b", "Real", 8.0))
    result = run(ssp, parameter_sets=[first, second], parameters={"sub.g.k": "5"})
    t = result["time"]
    y = 10.0 * t + 8.0  # a from first, b from second (later file wins over earlier)
    np.testing.assert_allclose(result["src.y"], y, rtol=1e-15)
    # sub.g.k = 5 (a --set value, nested name) on the Jacobi-delayed input.
    np.testing.assert_allclose(result["sub.g.y"][1:], 5.0 * y[:-1], rtol=1e-15)
    params = info(ssp, parameter_sets=[first, second])["components"]
    assert params["c"]["parameters"]["k"] == 4.0  # over resources/c.ssv's 3
    assert params["sub.g"]["parameters"]["k"] == 2.0  # untouched without the --set
    assert info(ssp, parameters={"src.b": 1.0}, parameter_sets=[first]
                )["components"]["src"]["parameters"]["b"] == 1.0  # --set over files


def test_override_values_are_converted_to_the_fmu_unit(tmp_path, test_fmus, c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu)
    file = ssv(tmp_path, "u.ssv", w.parameter("c.fail_time", "Real", 250.0, unit="ms"),
               unit_defs=MS)
    description = info(ssp, parameter_sets=[file])
    values = description["components"]["c"]["parameters"]
    assert values["fail_time"] == pytest.approx(0.25, rel=1e-15)  # ms -> the FMU's s
    lines = format_info(description).splitlines()
    assert "    fail_time = 0.25 s  (override; the FMU start value is 1e+300)" in lines
    assert "    u_max = 1e+300 m  (FMU start value)" in lines


@pytest.mark.parametrize("value,expected", [
    ({"t.offset": "4", "t.invert": "true", "t.gain": "-2.5"}, (4, True, -2.5)),
    ({"t.offset": 4, "t.invert": True, "t.gain": 3}, (4, True, 3.0)),
    ({"t.offset": 6.0, "t.invert": "0", "t.gain": 1e-3}, (6, False, 1e-3)),
])
def test_set_values_are_typed_for_the_variable(tmp_path, test_fmus, c_fmu, value, expected):
    ssp = package(tmp_path, test_fmus, c_fmu)
    result = run(ssp, parameters=value)
    offset, invert, gain = expected
    assert (result["t.i_out"] == offset).all()  # i_in 0 + offset
    assert (result["t.b_out"] == float(invert)).all()  # b_in false xor invert
    np.testing.assert_allclose(result["t.r_out"][2:], gain * result["sub.g.y"][1:-1],
                               rtol=1e-15)
    got = info(ssp, parameters=value)["components"]["t"]["parameters"]
    assert type(got["offset"]) is int and type(got["invert"]) is bool
    assert type(got["gain"]) is float


def test_every_bad_override_is_named_before_anything_is_instantiated(tmp_path, test_fmus,
                                                                    c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu)
    bad_unit = ssv(tmp_path, "bad.ssv", w.parameter("c.fail_time", "Real", 2.0, unit="kg"))
    with pytest.raises(SystemStructureError) as caught:
        run(ssp, parameter_sets=[bad_unit, tmp_path / "missing.ssv"], parameters={
            "t.gain": "fast", "t.offset": "2.5", "t.invert": "yes", "nowhere.x": 1,
            "src.y": 1.0, "src.nothing": 2.0, "t.offset ": True, "c.n0": 7.9,
            "c.k": np.bool_(True)})
    text = str(caught.value)
    # Only the user's overrides are wrong: the header says so, not "system structure".
    assert "p.ssp (SystemStructure.ssd): 11 problems in the parameter overrides:" in text
    for expected in [
        "missing.ssv: cannot read the file (No such file or directory)",  # with the others
        "override t.gain=fast: t.gain: 'fast' is not a number (Real variable)",
        "override t.offset=2.5: t.offset: '2.5' is not an integer (Integer variable)",
        "override t.invert=yes: t.invert: 'yes' is not a Boolean (true, false, 1 or 0)",
        "override nowhere.x=1: 'nowhere.x': no element or system connector of that name "
        "in system 'top'",
        "override src.y=1.0: src.y: parameter binding to a 'output' variable",
        "override src.nothing=2.0: src (resources/Source.fmu) has no variable 'nothing'",
        "override t.offset =True: t (resources/Typed.fmu) has no variable 'offset '",
        "override c.n0=7.9: c.n0: 7.9 is not an integer (Integer variable)",
        "override c.k=True: c.k: a Boolean value for a Real variable",  # numpy's bool too
        "bad.ssv:",
    ]:
        assert expected in text, text
    assert "unit 'kg' is not defined" in text
    assert build.live_instance_count() == 0


def test_the_likely_slips_get_a_hint(tmp_path, test_fmus, c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu)
    with pytest.raises(SystemStructureError) as caught:
        run(ssp, parameters={"gain": 2.0, "t.gain": "2 mm"})
    text = str(caught.value)
    # A component-relative name (as in a component's own .ssv), a value with a unit.
    assert ("override gain=2.0: 'gain': no element or system connector of that name in "
            "system 'top' (names are relative to the top-level system: t.gain?)") in text
    assert ("t.gain: '2 mm' is not a number (Real variable); a value given here is in the "
            "variable's unit, one with its own unit goes in an .ssv file") in text
    # A misspelt component: the closest one; a name like none: the list of components.
    with pytest.raises(SystemStructureError) as caught:
        run(ssp, parameters={"scr.a": 2.0, "zzz.a": 1.0})
    text = str(caught.value)
    assert "'scr.a': no element or system connector of that name in system 'top' (did you " \
        "mean src.a?)" in text
    assert "'zzz.a': no element or system connector of that name in system 'top' " \
        "(components: src, sub.g, t, c)" in text
    with pytest.raises(SystemStructureError, match=r"'sub\.gg\.k': .* \(did you mean "
                                                   r"sub\.g\.k\?\)"):
        run(ssp, parameters={"sub.gg.k": 2.0})  # in a nested system: the whole name


@pytest.mark.parametrize("value,problem", [
    (2 ** 31, "2147483648 is outside the range of a 32-bit fmi2Integer"),
    ("-2147483649", "-2147483649 is outside the range of a 32-bit fmi2Integer"),
    (np.float64(2.5), "2.5 is not an integer (Integer variable)"),
    (True, "a Boolean value for an Integer variable"),
])
def test_integer_overrides_are_exact_and_in_range(tmp_path, test_fmus, c_fmu, value, problem):
    ssp = package(tmp_path, test_fmus, c_fmu)
    with pytest.raises(SystemStructureError, match=re.escape(f"c.n0: {problem}")):
        info(ssp, parameters={"c.n0": value})
    for fine in (2 ** 31 - 1, np.int64(-5), 3.0, " 12 "):
        assert info(ssp, parameters={"c.n0": fine})["components"]["c"]["parameters"][
            "n0"] == int(fine)


def test_boolean_overrides_take_numbers_zero_and_one(tmp_path, test_fmus, c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu)
    for value, expected in ((1, True), (0, False), (np.bool_(True), True), ("FALSE", False)):
        got = info(ssp, parameters={"t.invert": value})["components"]["t"]["parameters"]
        assert got["invert"] is expected


def test_unreadable_or_invalid_parameter_set_files_are_named(tmp_path, test_fmus, c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu)
    broken = tmp_path / "broken.ssv"
    broken.write_text("<ssv:ParameterSet", encoding="utf-8")
    with pytest.raises(SystemStructureError) as caught:
        run(ssp, parameter_sets=[tmp_path / "missing.ssv", broken, tmp_path])
    text = str(caught.value)
    assert "missing.ssv: cannot read the file (No such file or directory)" in text
    assert "broken.ssv:1: not well-formed XML" in text
    assert f"{tmp_path}: cannot read the file (Is a directory)" in text


def test_command_line_set_and_parameter_set(tmp_path, test_fmus, c_fmu, capsys):
    ssp = package(tmp_path, test_fmus, c_fmu)
    file = ssv(tmp_path, "a.ssv", w.parameter("src.a", "Real", 2.0))
    out = tmp_path / "out.csv"
    code = main(["run", str(ssp), "-q", "--no-progress", "-o", str(out),
                 "--parameter-set", str(file), "--set", "src.b=-1", "--set", "t.offset=9"])
    assert code == 0, capsys.readouterr().err
    result = read_csv(out)
    np.testing.assert_allclose(result["src.y"], 2.0 * result["time"] - 1.0, rtol=1e-15)
    assert (result["t.i_out"] == 9).all()
    assert main(["validate", str(ssp), "--set", "t.offset=x"]) == 1
    assert "override t.offset=x: t.offset: 'x' is not an integer" in capsys.readouterr().err
    assert main(["info", str(ssp), "--set", "src.b=4"]) == 0
    assert "    b = 4.0" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_:
        main(["run", str(ssp), "--set", "src.b"])
    assert exit_.value.code == 2
    assert "expected NAME=VALUE, got 'src.b'" in capsys.readouterr().err


def _patched(fmu, edit) -> bytes:
    import io
    import zipfile

    out = io.BytesIO()
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return out.getvalue()


MM = w.units(("m", {"m": "1"}), ("mm", {"m": "1", "factor": "0.001"}))


def routed(tmp_path, c_fmu, binding: str = "") -> Path:
    """CCounter ``c`` whose input ``u`` (m) is reached by the top-level connector ``ux`` in
    mm; ``c.u_max`` made an alias of ``c.k`` (valueReference 0); optional SSD binding."""
    fmu = _patched(c_fmu, lambda md: md.replace('name="u_max" valueReference="5"',
                                                'name="u_max" valueReference="0"'))
    c = w.component("c", "resources/C.fmu", w.connector("u", "input", "Real", "m"),
                    w.connector("count", "output", "Integer"))
    top = w.system("top", [c], [w.connection("ux", "c.u")],
                   system_connectors=[w.connector("ux", "input", "Real", "mm")],
                   params=binding)
    text = w.ssd(top, stop=0.2, step_annotation=0.1, unit_defs=MM)
    return w.write_ssp(tmp_path / "routed.ssp", {"SystemStructure.ssd": text,
                                                  "resources/C.fmu": fmu})


def test_a_value_routed_through_a_system_connector_is_converted_once(tmp_path, c_fmu):
    # 2 m bound to the mm connector reaches c.u as 2 m (before: converted twice, 0.002 m).
    in_metres = w.bindings(w.binding(values=w.parameter_set(
        w.parameter("ux", "Real", 2.0, unit="m"), unit_defs=MM)))
    ssp = routed(tmp_path, c_fmu, in_metres)
    assert info(ssp)["components"]["c"]["parameters"]["u"] == pytest.approx(2.0, rel=1e-15)
    file = ssv(tmp_path, "cm.ssv", w.parameter("ux", "Real", 250.0, unit="cm"),
               unit_defs=w.units(("cm", {"m": "1", "factor": "0.01"})))
    got = info(ssp, parameter_sets=[file])["components"]["c"]["parameters"]["u"]
    assert got == pytest.approx(2.5, rel=1e-15)
    # A --set value is in the unit of what it names: the connector's mm here.
    got = info(ssp, parameters={"ux": "1500"})["components"]["c"]["parameters"]["u"]
    assert got == pytest.approx(1.5, rel=1e-15)
    assert info(ssp, parameters={"c.u": "1500"})["components"]["c"]["parameters"]["u"] == 1500


def test_an_override_wins_over_the_package_binding_of_an_alias(tmp_path, c_fmu):
    package_binding = w.bindings(w.binding(values=w.parameter_set(
        w.parameter("c.u_max", "Real", 1e300))))
    ssp = routed(tmp_path, c_fmu, package_binding)
    values = info(ssp, parameters={"c.k": 5.0})["components"]["c"]["parameters"]
    assert values["k"] == values["u_max"] == 5.0  # one value: the override's
    result = run(ssp, parameters={"c.k": 5.0}, record=["c.count"])
    assert list(result["c.count"]) == [0, 1, 2]
    with pytest.raises(SystemStructureError, match=r"override c\.u_max=6\.0: c\.u_max = 6\.0 "
                                                   r"contradicts c\.k = 5\.0 \(override "
                                                   r"c\.k=5\.0\).*\(aliases\)"):
        info(ssp, parameters={"c.k": 5.0, "c.u_max": 6.0})  # same rank: a contradiction


def test_enumeration_overrides_name_an_item_or_give_its_value(tmp_path, test_fmus, c_fmu):
    def enumerate_offset(md: str) -> str:
        md = md.replace("<LogCategories>", '<TypeDefinitions><SimpleType name="Mode">'
                        '<Enumeration><Item name="low" value="1"/><Item name="high" value="2"/>'
                        '<Item name="7" value="3"/></Enumeration></SimpleType>'
                        "</TypeDefinitions>\n<LogCategories>", 1)
        return re.sub(r'(name="offset"[^>]*>\s*)<Integer[^/]*/>',
                      r'\1<Enumeration declaredType="Mode" start="1"/>', md)
    typed = tmp_path / "Typed.fmu"
    typed.write_bytes(_patched(test_fmus["Typed"], enumerate_offset))
    ssp = package(tmp_path, {**test_fmus, "Typed": typed}, c_fmu)

    def offset(value):
        return info(ssp, parameters={"t.offset": value})["components"]["t"]["parameters"][
            "offset"]
    assert offset("high") == 2 and offset(2) == 2 and offset("7") == 3  # names first
    for bad, problem in [("99", "99 is the value of no item of the enumeration"),
                         (4, "4 is the value of no item"),
                         ("medium", "enumeration item 'medium' is not one of: low = 1")]:
        with pytest.raises(SystemStructureError, match=re.escape(problem)):
            offset(bad)


def test_a_name_set_twice_on_the_command_line_is_refused(tmp_path, test_fmus, c_fmu, capsys):
    ssp = package(tmp_path, test_fmus, c_fmu)
    with pytest.raises(SystemExit) as exit_:
        main(["info", str(ssp), "--set", "src.b=1", "--set", "src.b=2"])
    assert exit_.value.code == 2
    assert "argument --set: src.b is given twice (src.b=1 and src.b=2)" in \
        capsys.readouterr().err


def test_an_override_of_a_connected_input_is_refused(tmp_path, test_fmus, c_fmu):
    ssp = package(tmp_path, test_fmus, c_fmu)
    with pytest.raises(SystemStructureError, match=re.escape(
            "override t.r_in=2.0: t.r_in is an input connected from sub.g.y, which sets it")):
        info(ssp, parameters={"t.r_in": 2.0})
    assert info(ssp, parameters={"t.s_in": "free"})["components"]["t"]["parameters"][
        "s_in"] == "free"  # an input no connection feeds keeps the override


def test_a_binding_of_a_connected_input_is_a_warning(tmp_path, test_fmus, c_fmu):
    """The package binds t.r_in, which the connection from sub.g.y sets at initialization:
    the bound value is never used, and a warning at the binding says so."""
    binding = w.bindings(w.binding(values=w.parameter_set(w.parameter("r_in", "Real", 9.0))))
    bound = package(tmp_path, test_fmus, c_fmu, typed_params=binding)
    with pytest.warns(SspWarning) as caught:
        described = info(bound)
    said = [str(c.message) for c in caught if "r_in" in str(c.message)]
    assert len(said) == 1 and said[0].startswith("SystemStructure.ssd:") and \
        said[0].endswith("t.r_in is an input connected from sub.g.y, which sets it at "
                         "initialization: the value bound here is not used"), said
    assert described["components"]["t"]["parameters"]["r_in"] == 9.0


def test_a_unit_on_a_value_for_a_variable_without_one_must_not_scale(tmp_path, test_fmus,
                                                                      c_fmu):
    """src.a declares no unit: a value in ms (factor 0.001) has nothing to be converted
    to and is refused, naming file, variable and unit; a unit with factor 1 and offset 0
    (s) is no conversion and is taken as it is."""
    ssp = package(tmp_path, test_fmus, c_fmu)
    scaled = ssv(tmp_path, "ms.ssv", w.parameter("src.a", "Real", 250.0, unit="ms"),
                 unit_defs=MS)
    with pytest.raises(SystemStructureError) as caught:
        info(ssp, parameter_sets=[scaled])
    text = str(caught.value)
    assert "ms.ssv:" in text and "src.a: the value is in 'ms' (SI value = 0.001 x value + 0 (s))" \
        in text and "declares no unit" in text, text
    plain = ssv(tmp_path, "s.ssv", w.parameter("src.a", "Real", 250.0, unit="s"),
                unit_defs=w.units(("s", {"s": "1"})))
    assert info(ssp, parameter_sets=[plain])["components"]["src"]["parameters"]["a"] == 250.0
    # The undefined "1" (dimensionless, as other tools write it) converts nothing either.
    bare = ssv(tmp_path, "bare.ssv", w.parameter("src.a", "Real", 4.0, unit="1"))
    assert info(ssp, parameter_sets=[bare])["components"]["src"]["parameters"]["a"] == 4.0
    # Any other name nothing defines may scale (200 N.mm for 0.2 N.m): refused.
    bare = ssv(tmp_path, "bare.ssv", w.parameter("src.a", "Real", 200.0, unit="N.mm"))
    with pytest.raises(SystemStructureError) as caught:
        info(ssp, parameter_sets=[bare])
    text = str(caught.value)
    assert "bare.ssv:" in text and "src.a" in text and "unit 'N.mm' is not defined" in text \
        and "declares no unit" in text, text


def test_an_ssv_unit_of_the_fmus_own_name_must_be_the_fmus_unit(tmp_path, test_fmus, c_fmu):
    """An .ssv defining the FMU's unit name 'm' as something else (a km) is refused, naming
    both definitions, though the names match and nothing is converted; the same
    definition is taken."""
    ssp = package(tmp_path, test_fmus, c_fmu)
    unit = info(ssp)["components"]["c"]["units"]
    var = next(name for name, u in unit.items() if u == "m")
    other = ssv(tmp_path, "km.ssv", w.parameter(f"c.{var}", "Real", 8.0, unit="m"),
                unit_defs=w.units(("m", {"m": "1", "factor": "1000"})))
    with pytest.raises(SystemStructureError) as caught:
        info(ssp, parameter_sets=[other])
    text = str(caught.value)
    assert "km.ssv:" in text and "unit 'm' is defined twice, differently" in text, text
    same = ssv(tmp_path, "m.ssv", w.parameter(f"c.{var}", "Real", 8.0, unit="m"),
               unit_defs=w.units(("m", {"m": "1"})))
    assert info(ssp, parameter_sets=[same])["components"]["c"]["parameters"][var] == 8.0


CELSIUS = w.units(("K", {"K": "1"}), ("degC", {"K": "1", "offset": "273.15"}),
                  ("degF", {"K": "1", "factor": "0.5555555555555556",
                            "offset": "255.3722222222222"}))


def test_an_offset_unit_routed_through_a_system_connector_converts_once(tmp_path, c_fmu):
    """c.u in K reached by the top-level connector tx in degC: 20 degC bound at tx is
    293.15 K in the FMU (the offset added once); 68 degF is 293.15 K as well."""
    def in_kelvin(md: str) -> str:
        md = md.replace('<Real start="0" unit="m"/>', '<Real start="0" unit="K"/>', 1)
        return md.replace('<Unit name="m"><BaseUnit m="1"/></Unit>',
                          '<Unit name="m"><BaseUnit m="1"/></Unit>'
                          '<Unit name="K"><BaseUnit K="1"/></Unit>', 1)

    c = w.component("c", "resources/C.fmu", w.connector("u", "input", "Real", "K"),
                    w.connector("count", "output", "Integer"))
    binding = w.bindings(w.binding(values=w.parameter_set(
        w.parameter("tx", "Real", 20.0, unit="degC"), unit_defs=CELSIUS)))
    top = w.system("top", [c], [w.connection("tx", "c.u")],
                   system_connectors=[w.connector("tx", "input", "Real", "degC")],
                   params=binding)
    ssp = w.write_ssp(tmp_path / "celsius.ssp", {
        "SystemStructure.ssd": w.ssd(top, stop=0.2, step_annotation=0.1, unit_defs=CELSIUS),
        "resources/C.fmu": _patched(c_fmu, in_kelvin)})
    assert info(ssp)["components"]["c"]["parameters"]["u"] == pytest.approx(293.15, rel=1e-15)
    fahrenheit = ssv(tmp_path, "f.ssv", w.parameter("tx", "Real", 68.0, unit="degF"),
                     unit_defs=CELSIUS)
    got = info(ssp, parameter_sets=[fahrenheit])["components"]["c"]["parameters"]["u"]
    assert got == pytest.approx(293.15, rel=1e-12)
    # A --set value is in the connector's degC.
    got = info(ssp, parameters={"tx": "-273.15"})["components"]["c"]["parameters"]["u"]
    assert got == pytest.approx(0.0, abs=1e-12)
