"""SSP MappingTransformations on connections (SystemStructureCommon.xsd: Boolean, Integer
and Enumeration maps): each value found in the map is replaced at every transfer, others
pass unchanged; maps along a chain through subsystems compose; an Enumeration map works
on item names. Expected values follow from the FMUs' closed forms: CCounter's
``count = n0 + steps``, ``b_out = b_in``; Typed's ``i_out = i_in + offset``,
``b_out = b_in xor invert``."""

from __future__ import annotations

import io
import re
import warnings
import zipfile

import numpy as np
import pytest
import sspwriter as w

from orchestrator.errors import SspWarning, SystemStructureError
from orchestrator.loader import info
from orchestrator.run import run

COUNT = w.connector("count", "output", "Integer")


def counter_to_typed(tmp_path, test_fmus, c_fmu, links, through_sub=False, typed=None,
                     algorithm_stop=0.5):
    """CCounter ``c`` (count 0, 1, 2, ...) -> Typed ``t`` (or ``sub.t``) by ``links``."""
    c = w.component("c", "resources/C.fmu", COUNT, w.connector("b_out", "output", "Boolean"))
    t = w.component("t", "resources/Typed.fmu", w.connector("i_in", "input", "Integer"),
                    w.connector("b_in", "input", "Boolean"),
                    w.connector("i_out", "output", "Integer"),
                    w.connector("b_out", "output", "Boolean"))
    if through_sub:
        t = w.system("sub", [t], [w.connection("x", "t.i_in", links.pop("inner", ""))],
                     system_connectors=[w.connector("x", "input", "Integer")])
    text = w.ssd(w.system("top", [c, t], links["outer"]), stop=algorithm_stop,
                 step_annotation=0.1)
    return w.write_ssp(tmp_path / "m.ssp", {"SystemStructure.ssd": text,
                                            "resources/C.fmu": c_fmu,
                                            "resources/Typed.fmu": typed or test_fmus["Typed"]})


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_an_integer_map_replaces_the_values_it_has(tmp_path, test_fmus, c_fmu, algorithm):
    ssp = counter_to_typed(tmp_path, test_fmus, c_fmu, {"outer": [
        w.connection("c.count", "t.i_in", w.value_map("Integer", [(1, 10), (3, -3)]))]})
    result = run(ssp, algorithm=algorithm)
    assert info(ssp)["connections"] == ["c.count -> t.i_in (values mapped: 1 -> 10, 3 -> -3)"]
    count = result["c.count"]
    mapped = np.select([count == 1, count == 3], [10, -3], count)
    # Jacobi: t sees the count of the step before; Gauss-Seidel (c first): the new one.
    seen = mapped if algorithm == "gauss-seidel" else np.r_[mapped[0], mapped[:-1]]
    np.testing.assert_array_equal(result["t.i_out"], seen)


@pytest.mark.parametrize("placement", [{"c": 0, "t": 1}, {"c": 1, "t": 0}])
def test_maps_into_and_out_of_a_worker_give_the_one_process_values(tmp_path, test_fmus,
                                                                    c_fmu, placement):
    # The worker gathers its component's inputs itself: the maps apply there too.
    ssp = counter_to_typed(tmp_path, test_fmus, c_fmu, {"outer": [
        w.connection("c.count", "t.i_in", w.value_map("Integer", [(1, 10), (3, -3)])),
        w.connection("c.b_out", "t.b_in", w.value_map("Boolean", [(False, True)]))]})
    expected = run(ssp)
    result = run(ssp, jobs=2, placement=placement)
    assert (expected["t.b_out"] == 1).all()
    for name in expected.dtype.names:
        np.testing.assert_array_equal(result[name], expected[name], err_msg=name)


def test_maps_compose_along_a_chain_through_a_subsystem(tmp_path, test_fmus, c_fmu):
    # 1 -> 10 on the way into the subsystem, 10 -> 100 and 2 -> 20 inside it. (The map
    # of the outer hop was once silently ignored.)
    ssp = counter_to_typed(tmp_path, test_fmus, c_fmu, {
        "outer": [w.connection("c.count", "sub.x", w.value_map("Integer", [(1, 10)]))],
        "inner": w.value_map("Integer", [(10, 100), (2, 20)])}, through_sub=True)
    result = run(ssp, algorithm="gauss-seidel")
    expected = {0: 0, 1: 100, 2: 20, 3: 3, 4: 4, 5: 5}
    assert list(result["sub.t.i_out"]) == [expected[int(k)] for k in result["c.count"]]


def test_a_boolean_map_inverts_a_signal(tmp_path, test_fmus, c_fmu):
    ssp = counter_to_typed(tmp_path, test_fmus, c_fmu, {"outer": [
        w.connection("c.b_out", "t.b_in", w.value_map("Boolean", [(False, True),
                                                                  (True, False)]))]})
    result = run(ssp, algorithm="gauss-seidel")
    assert (result["c.b_out"] == 0).all() and (result["t.b_out"] == 1).all()


def _enumerated_typed(fmu, type_name="Mode", items=(("low", 1), ("high", 2), ("off", 7)),
                      ) -> bytes:
    """Typed with i_in and i_out of the enumeration Mode (low 1, high 2, off 7)."""
    listed = "".join(f'<Item name="{n}" value="{v}"/>' for n, v in items)
    out = io.BytesIO()
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(out, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                md = data.decode().replace(
                    "<LogCategories>", f'<TypeDefinitions><SimpleType name="{type_name}">'
                    f"<Enumeration>{listed}</Enumeration></SimpleType>"
                    "</TypeDefinitions>\n<LogCategories>", 1)
                for var in ("i_in", "i_out"):
                    md = re.sub(rf'(name="{var}"[^>]*>\s*)<Integer([^/]*)/>',
                                rf'\1<Enumeration declaredType="{type_name}"\2/>', md)
                data = md.encode()
            zout.writestr(item, data)
    return out.getvalue()


def enum_fmu(tmp_path, test_fmus):
    """The package files of :func:`_enumerated_typed`, as ``resources/T.fmu``."""
    fmu = tmp_path / "TypedEnum.fmu"
    fmu.write_bytes(_enumerated_typed(test_fmus["Typed"]))
    return {"resources/T.fmu": fmu}


def typed_enum(name, params=""):
    """A component of ``resources/T.fmu`` (:func:`enum_fmu`) with connectors i_in, i_out."""
    return w.component(name, "resources/T.fmu", w.connector("i_in", "input", None),
                       w.connector("i_out", "output", None), params=params)


def with_offset(offset):
    """Bindings of Typed's Integer parameter ``offset``."""
    return w.bindings(w.binding(values=w.parameter_set(w.parameter("offset", "Integer",
                                                                   offset))))


def enum_package(tmp_path, test_fmus, transformation, offset=1):
    """t1.i_out (= offset: the item of that value) -> t2.i_in, both of enumeration Mode."""
    text = w.ssd(w.system("top", [typed_enum("t1", with_offset(offset)), typed_enum("t2")],
                          [w.connection("t1.i_out", "t2.i_in", transformation)]),
                 stop=0.2, step_annotation=0.1)
    return w.write_ssp(tmp_path / "e.ssp", {"SystemStructure.ssd": text,
                                            **enum_fmu(tmp_path, test_fmus)})


@pytest.mark.parametrize("offset,expected", [(1, 2), (2, 7), (7, 7)])
def test_an_enumeration_map_works_on_item_names(tmp_path, test_fmus, offset, expected):
    # low -> high, high -> off; off has no entry and passes.
    ssp = enum_package(tmp_path, test_fmus, w.value_map("Enumeration", [("low", "high"),
                                                                        ("high", "off")]),
                       offset)
    result = run(ssp, algorithm="gauss-seidel")
    assert (result["t1.i_out"] == offset).all()
    assert (result["t2.i_out"] == expected).all()  # t2's offset is 0


def test_an_enumeration_connected_to_another_type_by_value_is_a_warning(tmp_path,
                                                                        test_fmus):
    """Mode (low 1, high 2, off 7) into Level (off 1, low 2, high 7): by value, every item
    arrives as another: a warning lists them (SSP maps enumerations by item name); an
    EnumerationMappingTransformation by name passes the items, with no warning."""
    level = tmp_path / "Level.fmu"
    level.write_bytes(_enumerated_typed(test_fmus["Typed"], "Level",
                                        (("off", 1), ("low", 2), ("high", 7))))
    t2 = w.component("t2", "resources/L.fmu", w.connector("i_in", "input", None),
                     w.connector("i_out", "output", None))

    def package(transformation=""):
        text = w.ssd(w.system("top", [typed_enum("t1", with_offset(2)), t2],
                              [w.connection("t1.i_out", "t2.i_in", transformation)]),
                     stop=0.2, step_annotation=0.1)
        return w.write_ssp(tmp_path / "e.ssp", {"SystemStructure.ssd": text,
                                                **enum_fmu(tmp_path, test_fmus),
                                                "resources/L.fmu": level})

    with pytest.warns(SspWarning) as caught:
        result = run(package(), algorithm="gauss-seidel")
    said = [str(c.message) for c in caught if "pass by value" in str(c.message)]
    assert len(said) == 1 and "t2.i_in: Enumeration values pass by value from Mode to " \
        "Level, whose items differ: low (1) arrives as off, high (2) arrives as low, off " \
        "(7) arrives as high" in said[0], said
    assert (result["t2.i_out"] == 2).all()  # high of Mode, low of Level
    by_name = w.value_map("Enumeration", [(n, n) for n in ("low", "high", "off")])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run(package(by_name), algorithm="gauss-seidel")
    assert not [c for c in caught if "pass by value" in str(c.message)]
    assert (result["t2.i_out"] == 7).all()  # high of Level
    # A map entry that takes an item to one of the same value is the user's choice.
    same_value = w.value_map("Enumeration", [("low", "off"), ("high", "high"), ("off", "off")])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run(package(same_value), algorithm="gauss-seidel")
    assert not [c for c in caught if "pass by value" in str(c.message)]


def test_maps_that_do_not_fit_are_named(tmp_path, test_fmus, c_fmu):
    ssp = enum_package(tmp_path, test_fmus, w.value_map("Enumeration", [("low", "medium")]))
    with pytest.raises(SystemStructureError, match=r"t2\.i_in: the mapping takes item low of "
                                                   r"Mode to 'medium', which is no item of "
                                                   r"Mode"):
        run(ssp)
    ssp = enum_package(tmp_path, test_fmus, w.value_map("Integer", [(1, 5)]))
    with pytest.raises(SystemStructureError, match=r"t2\.i_in: item low of Mode \(value 1\) "
                                                   r"arrives as 5, which is no item of Mode"):
        run(ssp)
    ssp = enum_package(tmp_path, test_fmus, w.value_map("Enumeration", [("hihg", "off"),
                                                                        ("lwo", "off")]))
    with pytest.raises(SystemStructureError, match=r"t2\.i_in: MapEntry sources 'hihg', "
                                                   r"'lwo' are no item of Mode$"):
        run(ssp)
    ssp = counter_to_typed(tmp_path, test_fmus, c_fmu, {"outer": [
        w.connection("c.count", "t.i_in", w.value_map("Enumeration", [("a", "b")]))]})
    with pytest.raises(SystemStructureError, match=r"t\.i_in: EnumerationMappingTransformation "
                                                   r"on Integer values \(it applies to "
                                                   r"Enumeration connections\)"):
        run(ssp)


def test_a_map_on_a_parameter_route_is_refused(tmp_path, c_fmu):
    c = w.component("c", "resources/C.fmu", w.connector("n0", "parameter", "Integer"), COUNT)
    top = w.system("top", [c], [w.connection("n", "c.n0", w.value_map("Integer", [(1, 2)]))],
                   system_connectors=[w.connector("n", "parameter", "Integer")],
                   params=w.bindings(w.binding(values=w.parameter_set(
                       w.parameter("n", "Integer", 1)))))
    ssp = w.write_ssp(tmp_path / "p.ssp", {"SystemStructure.ssd": w.ssd(top, stop=0.2),
                                           "resources/C.fmu": c_fmu})
    with pytest.raises(SystemStructureError, match=r"parameter 'n' bound at 'top': an "
                                                   r"IntegerMappingTransformation on the way "
                                                   r"from system connector 'n' to c\.n0"):
        run(ssp, step_size=0.1)


def test_a_map_entry_given_twice_with_two_targets_is_named(tmp_path, test_fmus, c_fmu):
    ssp = counter_to_typed(tmp_path, test_fmus, c_fmu, {"outer": [
        w.connection("c.count", "t.i_in", w.value_map("Integer", [(1, 10), (1, 20)]))]})
    with pytest.raises(SystemStructureError, match=r"<MapEntry>: MapEntry source 1 is mapped "
                                                   r"twice, to 10 and to 20"):
        run(ssp)


def test_a_map_problem_is_named_at_the_hop_that_holds_the_map(tmp_path, test_fmus, c_fmu):
    ssp = counter_to_typed(tmp_path, test_fmus, c_fmu, {
        "outer": [w.connection("c.count", "sub.x", w.value_map("Boolean", [(True, False)]))]},
        through_sub=True)
    with zipfile.ZipFile(ssp) as archive:
        text = archive.read("SystemStructure.ssd").decode()
    line = w.line_of(text, 'startElement="c"')
    with pytest.raises(SystemStructureError, match=rf"SystemStructure\.ssd:{line} <Connection>: "
                                                   r"sub\.t\.i_in: BooleanMappingTransformation"):
        run(ssp)


@pytest.mark.parametrize("declared", ["Integer", "Enumeration", "Boolean"])
def test_an_enumeration_passes_a_system_connector_declared_integer(tmp_path, test_fmus,
                                                                   declared):
    # FMI enumerations are integers: an Integer system connector may carry one; a
    # Boolean one may not. t1 puts out item high (2), which t2 passes on: what arrives
    # went through S.
    text = w.ssd(w.system("top", [typed_enum("t1", with_offset(2)), typed_enum("t2")],
                          [w.connection("t1.i_out", "S"), w.connection("S", "t2.i_in")],
                          [w.connector("S", "inout", declared).replace(
                              "<ssc:Enumeration", '<ssc:Enumeration name="Mode"')]),
                 stop=0.2, step_annotation=0.1)
    ssp = w.write_ssp(tmp_path / "e.ssp", {"SystemStructure.ssd": text,
                                           **enum_fmu(tmp_path, test_fmus)})
    if declared == "Boolean":
        with pytest.raises(SystemStructureError, match=r"t1\.i_out -> S: system connector "
                                                       r"declared Boolean carries Enumeration "
                                                       r"values"):
            run(ssp)
    else:
        assert (run(ssp, algorithm="gauss-seidel")["t2.i_out"] == 2).all()


def _enum_parameter(tmp_path, test_fmus, value, transformation):
    """Typed of enumeration Mode (low 1, high 2, off 7) with i_in's start value bound to
    the Enumeration ``value`` through a ParameterMapping holding ``transformation``."""
    mapping = w.parameter_mapping(w.mapping_entry("mode", "i_in", transformation))
    t = w.component("t", "resources/T.fmu", w.connector("i_out", "output", None),
                    params=w.bindings(w.binding(values=w.parameter_set(
                        w.parameter("mode", "Enumeration", value)), mapping=mapping)))
    text = w.ssd(w.system("top", [t]), stop=0.1, step_annotation=0.1)
    return w.write_ssp(tmp_path / "p.ssp", {"SystemStructure.ssd": text,
                                            **enum_fmu(tmp_path, test_fmus)})


@pytest.mark.parametrize("value,transformation,expected", [
    ("high", w.value_map("Integer", [(2, 7)]), 7),   # an item by its value
    ("low", w.value_map("Integer", [(2, 7)]), 1),    # not in the map: passes
    ("high", w.value_map("Enumeration", [("high", "low")]), 1),  # by item name
])
def test_a_parameter_mapping_maps_an_enumeration_value(tmp_path, test_fmus, value,
                                                       transformation, expected):
    # SSP 1.0, SystemStructureCommon.xsd: an IntegerMappingTransformation "is valid for
    # parameters of integer and enumeration type"; t.i_out = i_in + offset (0).
    result = run(_enum_parameter(tmp_path, test_fmus, value, transformation))
    assert (result["t.i_out"] == expected).all()


def test_a_parameter_mapping_that_does_not_fit_is_named(tmp_path, test_fmus):
    ssp = _enum_parameter(tmp_path, test_fmus, "high", w.value_map("Integer", [(2, 5)]))
    with pytest.raises(SystemStructureError, match=r"t\.i_in: the mapping takes 2 to 5, the "
                                                   r"value of no item of Mode"):
        run(ssp)
    typed = w.component("t", "resources/Typed.fmu", params=w.bindings(w.binding(
        values=w.parameter_set(w.parameter("gain", "Real", 2.0)),
        mapping=w.parameter_mapping(w.mapping_entry(
            "gain", "gain", w.value_map("Integer", [(2, 7)]))))))
    ssp = w.write_ssp(tmp_path / "r.ssp", {
        "SystemStructure.ssd": w.ssd(w.system("top", [typed]), stop=0.1),
        "resources/Typed.fmu": test_fmus["Typed"]})
    with pytest.raises(SystemStructureError, match=r"t\.gain: IntegerMappingTransformation "
                                                   r"on a Real parameter \(it applies to "
                                                   r"Integer and Enumeration values\)"):
        run(ssp)
