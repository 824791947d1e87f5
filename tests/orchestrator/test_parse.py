"""Parsing (orchestrator.ssd): schema validation with file:line, SSP 2.0, records, and
the test-FMU fixture itself."""

import pytest
import sspwriter as w
from fmpy import read_model_description

from orchestrator.errors import SspWarning, SystemStructureError
from orchestrator.loader import load
from orchestrator.ssd import LinearMap, ValueMap, read_ssd

R = "resources/"
SSD_NS = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"


def write(tmp_path, text, name="SystemStructure.ssd"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_fixture_fmus_declare_their_dependencies(test_fmus):
    md = read_model_description(str(test_fmus["Gain"]))
    [out] = md.outputs
    assert out.variable.name == "y"
    assert [v.name for v in out.dependencies] == ["u"]
    [init] = md.initialUnknowns
    assert [v.name for v in init.dependencies] == ["u"]
    md = read_model_description(str(test_fmus["Integrator"]))
    assert md.outputs[0].dependencies == []
    assert md.coSimulation.modelIdentifier == "Integrator"


def test_records_keep_types_units_transformations_and_lines(tmp_path):
    text = w.ssd(w.system("root", [
        w.component("g", R + "Gain.fmu", w.connector("u", "input", unit="mm"),
                    w.connector("y", "output", type_=None)),
        w.component("t", R + "Typed.fmu", w.connector("b_in", "input", "Boolean"),
                    w.connector("b_out", "output", "Boolean"))], [
        w.connection("g.y", "g.u", w.linear(factor=2.0, offset=-1.0)),
        w.connection("t.b_out", "t.b_in", w.value_map("Boolean", [(True, False)]),
                     suppress=True),
    ]), start=1.0, stop=3.0)
    doc = read_ssd(write(tmp_path, text), "SystemStructure.ssd")
    assert doc.problems == []
    g, t = doc.system.elements
    assert (g.connectors["u"].type, g.connectors["u"].unit) == ("Real", "mm")
    assert g.connectors["y"].type is None
    assert g.location.line == w.line_of(text, 'name="g"')
    c1, c2 = doc.system.connections
    assert c1.transformation == LinearMap(2.0, -1.0)
    assert (c1.start_element, c1.start_connector, c1.end_element, c1.end_connector) == \
        ("g", "y", "g", "u")
    assert c2.transformation == ValueMap("Boolean", {True: False})
    assert c2.suppress_unit_conversion is True
    assert c2.location.line == w.line_of(text, 'startElement="t"')
    assert (doc.experiment.start_time, doc.experiment.stop_time, doc.experiment.step_size) == \
        (1.0, 3.0, None)


def test_schema_errors_name_file_and_line(tmp_path):
    text = w.ssd(w.system("root", [
        w.component("g", R + "Gain.fmu", w.connector("u", "sideways"))],
        [w.connection("g.u", "g.u")]))
    text = text.replace('startConnector="u"', 'startConector="u"')
    with pytest.raises(SystemStructureError) as err:
        read_ssd(write(tmp_path, text), "SystemStructure.ssd")
    kind_line = w.line_of(text, "sideways")
    conn_line = w.line_of(text, "startConector")
    assert err.value.problems == [
        f"SystemStructure.ssd:{kind_line}: schema: Element '{SSD_NS}Connector', attribute "
        f"'kind': [facet 'enumeration'] The value 'sideways' is not an element of the set "
        f"{{'input', 'output', 'parameter', 'calculatedParameter', 'inout'}}.",
        f"SystemStructure.ssd:{conn_line}: schema: Element '{SSD_NS}Connection', attribute "
        f"'startConector': The attribute 'startConector' is not allowed.",
        f"SystemStructure.ssd:{conn_line}: schema: Element '{SSD_NS}Connection': The "
        f"attribute 'startConnector' is required but missing.",
    ]


def test_an_element_out_of_order_is_named_with_the_order_the_schema_wants(tmp_path):
    # As libcosim's test data and older OMSimulator files have it: Annotations first.
    annotations = '<ssd:Annotations><ssc:Annotation type="org.example"/></ssd:Annotations>\n'
    text = w.ssd(w.system("root", [w.component("g", R + "Gain.fmu")]))
    text = text.replace('<ssd:System name="root">\n',
                        '<ssd:System name="root">\n' + annotations, 1)
    with pytest.raises(SystemStructureError) as err:
        read_ssd(write(tmp_path, text), "SystemStructure.ssd")
    [problem] = err.value.problems
    assert problem.endswith(
        "This element is not expected. (in <ssd:System> the elements go in this order: "
        "Connectors, ElementGeometry, ParameterBindings, Elements, Connections, "
        "SignalDictionaries, SystemGeometry, GraphicalElements, Annotations; the one before "
        "it may be out of place)")
    assert problem.startswith(f"SystemStructure.ssd:{w.line_of(text, '<ssd:Elements>')}:")


def test_empty_lists_other_tools_write_are_ignored_with_a_warning(tmp_path):
    # libcosim and OMSimulator write an empty <ssd:Connections>; the SSP 1.0 schema wants
    # one child at least. It means nothing: dropped, with a warning naming the line.
    text = w.ssd(w.system("root", [w.component("g", R + "Gain.fmu")]))
    text = text.replace("</ssd:Elements>\n", "</ssd:Elements>\n<ssd:Connections>\n"
                        "<!-- none yet -->\n</ssd:Connections>\n<ssd:Annotations/>\n", 1)
    doc = read_ssd(write(tmp_path, text), "SystemStructure.ssd")
    assert doc.warnings == [
        f"SystemStructure.ssd:{w.line_of(text, '<ssd:Connections>')}: an empty "
        f"<ssd:Connections> (the SSP 1.0 schema wants at least one element in it) is ignored",
        f"SystemStructure.ssd:{w.line_of(text, '<ssd:Annotations/>')}: an empty "
        f"<ssd:Annotations> (the SSP 1.0 schema wants at least one element in it) is ignored"]
    assert [e.name for e in doc.system.elements] == ["g"] and doc.system.connections == []


def test_signal_dictionaries_are_ignored_with_a_warning(tmp_path):
    # No element may refer to one (a SignalDictionaryReference is refused), so it is inert.
    text = w.ssd(w.system("root", [w.component("g", R + "Gain.fmu")]))
    text = text.replace("</ssd:Elements>\n", "</ssd:Elements>\n<ssd:SignalDictionaries>"
                        '<ssd:SignalDictionary name="d"><ssd:DictionaryEntry name="s">'
                        "<ssc:Real/></ssd:DictionaryEntry></ssd:SignalDictionary>"
                        "</ssd:SignalDictionaries>\n", 1)
    doc = read_ssd(write(tmp_path, text), "SystemStructure.ssd")
    assert doc.warnings == [
        f"SystemStructure.ssd:{w.line_of(text, '<ssd:SignalDictionaries>')}: "
        "<ssd:SignalDictionaries> are not supported and are ignored (no element may refer "
        "to them)"]


def test_the_warning_of_an_empty_list_reaches_the_config(make_package):
    text = w.ssd(w.system("root", [w.component("g", R + "Gain.fmu")]))
    text = text.replace("</ssd:Elements>\n", "</ssd:Elements>\n<ssd:Connections/>\n", 1)
    with pytest.warns(SspWarning, match=r"an empty <ssd:Connections> .* is ignored"):
        config = load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    assert len(config.warnings) == 1 and "empty <ssd:Connections>" in config.warnings[0]


def test_not_well_formed(tmp_path):
    text = w.ssd(w.system("root", [])).replace("</ssd:System>", "</ssd:Sys>")
    with pytest.raises(SystemStructureError, match=r"SystemStructure.ssd:\d+: not well-formed "
                                                   r"XML: Opening and ending tag mismatch"):
        read_ssd(write(tmp_path, text), "SystemStructure.ssd")


def test_ssp_2_0_is_accepted_and_3_0_is_not(tmp_path):
    doc = read_ssd(write(tmp_path, w.ssd(w.system("root", []), version="2.0")), "a.ssd")
    assert doc.version == "2.0"
    with pytest.raises(SystemStructureError, match=r"a.ssd:2: schema: version '3.0' is "
                                                   r"neither SSP 1.x nor 2.x"):
        read_ssd(write(tmp_path, w.ssd(w.system("root", []), version="3.0")), "a.ssd")


def test_the_types_ssp_2_0_adds_are_named_as_not_supported(tmp_path):
    tail = "is a type of SSP 2.0 (for FMI 3.0), not supported: the types are those of SSP " \
           "1.0 and FMI 2.0 (Real, Integer, Boolean, String, Enumeration)"
    connector = w.component("g", R + "Gain.fmu", w.connector("y", "output", "Float64"))
    parameter = w.component("g", R + "Gain.fmu", params=w.bindings(w.binding(
        w.parameter_set(w.parameter("k", "Int32", 2)))))
    text = w.ssd(w.system("root", [connector]), version="2.0")
    with pytest.raises(SystemStructureError) as err:
        read_ssd(write(tmp_path, text), "a.ssd")
    assert err.value.problems == [f"a.ssd:{w.line_of(text, 'Float64')}: <ssc:Float64>: "
                                  f"Float64 {tail}"]
    text = w.ssd(w.system("root", [parameter]), version="2.0")  # inline: checked on its own
    doc = read_ssd(write(tmp_path, text), "a.ssd")
    assert doc.problems == [f"a.ssd:{w.line_of(text, 'Int32')}: <ssv:Int32>: Int32 {tail}"]
    array = w.connector("y", "output").replace("<ssc:Real/>",
                                               '<ssc:Real/><ssc:Dimension size="2"/>')
    text = w.ssd(w.system("root", [w.component("g", R + "Gain.fmu", array)]), version="2.0")
    with pytest.raises(SystemStructureError) as err:
        read_ssd(write(tmp_path, text), "a.ssd")
    assert err.value.problems == [
        f"a.ssd:{w.line_of(text, 'Dimension')}: <ssc:Dimension>: arrays (ssc:Dimension) are "
        f"SSP 2.0 (for FMI 3.0), not supported: connectors and parameters are scalars in "
        f"SSP 1.0"]


@pytest.mark.parametrize("element,given", [
    ("ParameterBinding", '<ssd:ParameterBinding source="p.csv" type="text/csv">'),
    ("ParameterMapping", '<ssd:ParameterMapping source="m.csv" type="text/csv">'),
])
def test_a_binding_or_mapping_of_another_format_is_named_once(tmp_path, element, given):
    binding = w.binding(source="p.csv", mapping_source="m.csv")
    binding = binding.replace(given.replace(' type="text/csv"', ""), given)
    text = w.ssd(w.system("root", [w.component("g", R + "Gain.fmu",
                                               params=w.bindings(binding))]))
    doc = read_ssd(write(tmp_path, text), "a.ssd")
    known = {"ParameterBinding": "application/x-ssp-parameter-set",
             "ParameterMapping": "application/x-ssp-parameter-mapping"}[element]
    kind = {"ParameterBinding": "binding", "ParameterMapping": "mapping"}[element]
    assert doc.problems == [f"a.ssd:{w.line_of(text, given)} <{element}>: unsupported "
                            f"parameter {kind} type 'text/csv' (only {known!r})"]


def test_inline_parameter_set_is_schema_checked_at_its_line(make_package):
    bad = w.parameter_set(w.parameter("k", "Real", 1.0)).replace("<ssv:Real", "<ssv:Rea")
    text = w.ssd(w.system("root", [w.component("g", R + "Gain.fmu",
                                               params=w.bindings(w.binding(bad)))]))
    with pytest.raises(SystemStructureError) as err:
        load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    line = w.line_of(text, "<ssv:Rea ")
    assert err.value.problems[0].startswith(
        f"SystemStructure.ssd:{line}: schema: Element "
        f"'{{http://ssp-standard.org/SSP1/SystemStructureParameterValues}}Rea': This element "
        f"is not expected.")


def test_inline_parameter_set_of_ssp_2_0_keeps_lines(make_package):
    bad = w.parameter_set(w.parameter("k", "Real", 1.0), version="2.0").replace(
        'value="1.0"', 'value="one"')
    text = w.ssd(w.system("root", [w.component("g", R + "Gain.fmu",
                                               params=w.bindings(w.binding(bad)))]),
                 version="2.0")
    with pytest.raises(SystemStructureError) as err:
        load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    line = w.line_of(text, 'value="one"')
    assert err.value.problems[0].startswith(f"SystemStructure.ssd:{line}: schema: Element ")
    assert "'one' is not a valid value of the atomic type 'xs:double'" in err.value.problems[0]


def test_step_size_annotation_on_the_system(tmp_path):
    annotations = ('<ssd:Annotations>\n<ssc:Annotation type="org.openmodelica">\n'
                   '<oms:FixedStepMaster xmlns:oms="https://raw.githubusercontent.com/'
                   'OpenModelica/OMSimulator/master/schema/oms.xsd" stepSize="0.002"/>\n'
                   '</ssc:Annotation>\n</ssd:Annotations>\n')
    text = w.ssd(w.system("root", [], annotations=annotations))
    assert read_ssd(write(tmp_path, text), "x.ssd").experiment.step_size == 0.002


def test_a_step_size_attribute_of_another_annotation_is_not_the_step_size(tmp_path):
    """A plot's stepSize (its own annotation type) is not the communication step: not
    read, and a warning names the element and the type; the FixedStepMaster of another
    annotation after it still is."""
    annotations = ('<ssd:Annotations>\n<ssc:Annotation type="com.example.plotting">\n'
                   '<x:Plot xmlns:x="urn:x" stepSize="5" title="output grid"/>\n'
                   '</ssc:Annotation>\n</ssd:Annotations>\n')
    text = w.ssd(w.system("root", [], annotations=annotations))
    doc = read_ssd(write(tmp_path, text), "x.ssd")
    assert doc.experiment.step_size is None
    line = w.line_of(text, "<x:Plot")
    assert doc.warnings == [
        f"x.ssd:{line} <Plot>: its stepSize, in an annotation of type "
        "'com.example.plotting', is not read as the step size (only a FixedStepMaster's "
        "stepSize and OSP's FixedStepAlgorithm baseStepSize are)"]
    master = ('<ssc:Annotation type="org.example.master"><FixedStepMaster '
              'stepSize="0.002"/></ssc:Annotation>\n</ssd:Annotations>')
    text = text.replace("</ssd:Annotations>", master, 1)
    assert read_ssd(write(tmp_path, text), "x.ssd").experiment.step_size == 0.002


def test_the_systems_step_annotation_is_not_read_when_the_experiment_has_one(tmp_path):
    annotations = ('<ssd:Annotations>\n<ssc:Annotation type="org.example.master">'
                   '<FixedStepMaster stepSize="oops"/></ssc:Annotation>\n</ssd:Annotations>\n')
    text = w.ssd(w.system("root", [], annotations=annotations), stop=1.0, step_annotation=0.1)
    doc = read_ssd(write(tmp_path, text), "x.ssd")
    assert doc.experiment.step_size == 0.1 and doc.problems == []


def test_osps_step_size_ranks_first_and_other_step_sizes_are_warned_of(tmp_path):
    """libcosim's baseStepSize wins over a FixedStepMaster written before it (as
    libcosim itself reads the file); the step sizes not taken are named."""
    annotations = (
        '<ssd:Annotations>\n<ssc:Annotation type="org.example.master">'
        '<FixedStepMaster stepSize="0.002"/></ssc:Annotation>\n'
        '<ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm '
        'xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">'
        '<osp:FixedStepAlgorithm baseStepSize="0.0005"/></osp:Algorithm></ssc:Annotation>\n'
        '<ssc:Annotation type="org.example.master"><FixedStepMaster stepSize="0.0005"/>'
        '</ssc:Annotation>\n</ssd:Annotations>\n')
    text = w.ssd(w.system("root", [], annotations=annotations))
    doc = read_ssd(write(tmp_path, text), "x.ssd")
    assert doc.experiment.step_size == 0.0005
    line = w.line_of(text, "<osp:FixedStepAlgorithm")
    assert doc.warnings == [
        f"x.ssd:{line} <FixedStepAlgorithm>: the step size 0.0005 s is taken; the other "
        f"step sizes given here are not (0.002 s at line {w.line_of(text, '0.002')})"]


def test_step_size_of_an_osp_fixed_step_algorithm(tmp_path):
    # As libcosim writes and reads it (its ssp_parser: DefaultExperiment annotation of
    # type com.opensimulationplatform, osp:Algorithm/osp:FixedStepAlgorithm).
    osp = ('<ssd:Annotations>\n<ssc:Annotation type="com.opensimulationplatform">\n'
           '<osp:Algorithm xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">'
           '<osp:FixedStepAlgorithm baseStepSize="0.0025" numWorkerThreads="2"/>'
           '</osp:Algorithm>\n</ssc:Annotation>\n</ssd:Annotations>\n')
    text = w.ssd(w.system("root", []), stop=1.0).replace(
        '<ssd:DefaultExperiment stopTime="1.0">\n',
        f'<ssd:DefaultExperiment stopTime="1.0">\n{osp}')
    assert "baseStepSize" in text
    assert read_ssd(write(tmp_path, text), "x.ssd").experiment.step_size == 0.0025


def test_a_value_map_of_another_type_than_its_connection_is_reported(make_package):
    text = w.ssd(w.system("root", [
        w.component("t", R + "Typed.fmu", w.connector("b_in", "input", "Boolean"),
                    w.connector("b_out", "output", "Boolean"))], [
        w.connection("t.b_out", "t.b_in", w.value_map("Integer", [(1, 0)]))]))
    with pytest.raises(SystemStructureError) as err:
        load(make_package({"SystemStructure.ssd": text}, fmus=["Typed"]))
    line = w.line_of(text, "<ssd:Connection ")
    assert err.value.problems == [
        f"SystemStructure.ssd:{line} <Connection>: t.b_in: IntegerMappingTransformation on "
        f"Boolean values (it applies to Integer and Enumeration connections)"]


def test_duplicate_names_are_reported(make_package):
    text = w.ssd(w.system("root", [
        w.component("g", R + "Gain.fmu", w.connector("u", "input"), w.connector("u", "input")),
        w.component("g", R + "Gain.fmu")]))
    with pytest.raises(SystemStructureError) as err:
        load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
    second_u = w.line_of(text, 'name="u"', 2)
    first_g, second_g = (w.line_of(text, 'name="g"', n) for n in (1, 2))
    assert err.value.problems == [
        f"SystemStructure.ssd:{second_u} <Connector>: connector 'u' declared twice",
        f"SystemStructure.ssd:{second_g} <Component>: element name 'g' is used twice in "
        f"system 'root' (first at line {first_g})",
    ]
