"""Components that are SSD files of the package (``type="application/x-ssp-definition"``,
SSP 1.0): the referenced SSD's system takes the component's place, named as the
component, with its connectors, connections, bindings and units; sources inside it are
relative to its own folder; the component's bindings rank above the SSD's own."""

from __future__ import annotations

import numpy as np
import pytest
import sspwriter as w

from orchestrator import build
from orchestrator.errors import SystemStructureError
from orchestrator.loader import info
from orchestrator.run import run

SSD_TYPE = "application/x-ssp-definition"


def sub_ssd(fmu_source="Gain.fmu", k=2.0):
    """A system ``in -> g (Gain, k) -> out``, its FMU source relative to its own folder."""
    gain = w.component("g", fmu_source, w.connector("u", "input"), w.connector("y", "output"),
                       params=w.bindings(w.binding(values=w.parameter_set(
                           w.parameter("k", "Real", k)))))
    return w.ssd(w.system("amp", [gain], [w.connection("in", "g.u"), w.connection("g.y", "out")],
                          system_connectors=[w.connector("in", "input"),
                                             w.connector("out", "output")]))


def top(source, params="", connectors=("in", "out")):
    src = w.component("src", "resources/Source.fmu", w.connector("y", "output"),
                      params=w.bindings(w.binding(values=w.parameter_set(
                          w.parameter("a", "Real", 1.0)))))
    kinds = {"in": "input", "out": "output"}
    amp = w.component("amp", source, *(w.connector(c, kinds.get(c, "input"))
                                       for c in connectors),
                      params=params, type_=SSD_TYPE)
    return w.ssd(w.system("top", [src, amp], [w.connection("src.y", "amp.in")]), stop=0.3,
                 step_annotation=0.1)


def test_an_ssd_component_runs_as_its_system(tmp_path, test_fmus):
    # The sub-SSD lies in resources/ beside its FMU and names it relative to itself.
    ssp = w.write_ssp(tmp_path / "p.ssp", {
        "SystemStructure.ssd": top("resources/amp.ssd"),
        "resources/amp.ssd": sub_ssd("Gain.fmu", k=2.0),
        "resources/Source.fmu": test_fmus["Source"], "resources/Gain.fmu": test_fmus["Gain"]})
    result = run(ssp, algorithm="gauss-seidel")
    np.testing.assert_allclose(result["amp.g.y"], 2.0 * result["src.y"], rtol=1e-15)
    assert info(ssp)["components"]["amp.g"]["fmu"] == "resources/Gain.fmu"


def test_the_components_bindings_rank_above_the_ssds_own(tmp_path, test_fmus):
    binding = w.bindings(w.binding(values=w.parameter_set(w.parameter("g.k", "Real", 5.0))))
    ssp = w.write_ssp(tmp_path / "p.ssp", {
        "SystemStructure.ssd": top("resources/amp.ssd", params=binding),
        "resources/amp.ssd": sub_ssd("Gain.fmu", k=2.0),
        "resources/Source.fmu": test_fmus["Source"], "resources/Gain.fmu": test_fmus["Gain"]})
    assert info(ssp)["components"]["amp.g"]["parameters"]["k"] == 5.0
    assert info(ssp, parameters={"amp.g.k": 7})["components"]["amp.g"]["parameters"][
        "k"] == 7.0  # and an override above both


@pytest.mark.parametrize("case,files,problem", [
    ("missing", {}, "component amp: SSD file 'resources/amp.ssd' not found in the package"),
    ("cycle", {"resources/amp.ssd": None},
     "component amp.again: resources/amp.ssd references itself through SystemStructure.ssd -> "
     "resources/amp.ssd (a cycle of SSD files)"),
    ("connector", {"resources/amp.ssd": "sub"},
     "amp.extra: the system of resources/amp.ssd has no connector 'extra'"),
    ("broken", {"resources/amp.ssd": "<ssd:SystemStructureDescription"},
     "resources/amp.ssd:1: not well-formed XML"),
])
def test_bad_ssd_components_are_named(tmp_path, test_fmus, case, files, problem):
    content = {"SystemStructure.ssd": top("resources/amp.ssd",
                                          connectors=("in", "out", "extra")
                                          if case == "connector" else ("in", "out")),
               "resources/Source.fmu": test_fmus["Source"],
               "resources/Gain.fmu": test_fmus["Gain"]}
    for name, text in files.items():
        if text is None:  # the sub-SSD holds a component referencing itself
            text = w.ssd(w.system("amp", [w.component("again", "amp.ssd", type_=SSD_TYPE)],
                                  system_connectors=[w.connector("in", "input"),
                                                     w.connector("out", "output")]))
        elif text == "sub":
            text = sub_ssd()
        content[name] = text
    ssp = w.write_ssp(tmp_path / "p.ssp", content)
    with pytest.raises(SystemStructureError) as caught:
        run(ssp)
    assert problem in str(caught.value)
    assert build.live_instance_count() == 0


def test_a_fragment_reference_is_refused(tmp_path, test_fmus):
    ssp = w.write_ssp(tmp_path / "p.ssp", {
        "SystemStructure.ssd": top("resources/amp.ssd#variant"),
        "resources/amp.ssd": sub_ssd(),
        "resources/Source.fmu": test_fmus["Source"], "resources/Gain.fmu": test_fmus["Gain"]})
    with pytest.raises(SystemStructureError, match="a fragment identifier"):
        run(ssp)


def test_a_connector_declared_otherwise_than_the_systems_is_named(tmp_path, test_fmus):
    text = top("resources/amp.ssd").replace(
        '<ssd:Connector name="out" kind="output"><ssc:Real/>',
        '<ssd:Connector name="out" kind="output"><ssc:Integer/>')
    ssp = w.write_ssp(tmp_path / "p.ssp", {
        "SystemStructure.ssd": text, "resources/amp.ssd": sub_ssd(),
        "resources/Source.fmu": test_fmus["Source"], "resources/Gain.fmu": test_fmus["Gain"]})
    with pytest.raises(SystemStructureError, match=r"amp\.out: declared output Integer, but "
                                                   r"the system of resources/amp\.ssd has it "
                                                   r"as output Real"):
        run(ssp)


def test_a_fragment_in_a_referenced_ssd_of_a_subfolder_is_refused_too(tmp_path, test_fmus):
    inner = w.ssd(w.system("amp", [w.component("deeper", "amp2.ssd#v", type_=SSD_TYPE)],
                           system_connectors=[w.connector("in", "input"),
                                              w.connector("out", "output")]))
    ssp = w.write_ssp(tmp_path / "p.ssp", {
        "SystemStructure.ssd": top("resources/amp.ssd"), "resources/amp.ssd": inner,
        "resources/amp2.ssd": sub_ssd(), "resources/Source.fmu": test_fmus["Source"],
        "resources/Gain.fmu": test_fmus["Gain"]})
    with pytest.raises(SystemStructureError, match=r"component amp\.deeper: 'resources/amp2\.ssd#v'"
                                                   r": a fragment identifier"):
        run(ssp)


def test_references_that_multiply_are_stopped(tmp_path, test_fmus):
    # Each level holds two components of the next: 2^n systems for n small files.
    files = {"SystemStructure.ssd": top("resources/l0.ssd", connectors=()),
             "resources/Source.fmu": test_fmus["Source"]}
    for level in range(12):
        twice = [w.component(f"x{i}", f"l{level + 1}.ssd", type_=SSD_TYPE) for i in (1, 2)]
        files[f"resources/l{level}.ssd"] = w.ssd(w.system(f"l{level}", twice))
    files["resources/l12.ssd"] = w.ssd(w.system("leaf", []))
    ssp = w.write_ssp(tmp_path / "p.ssp", files)
    with pytest.raises(SystemStructureError, match=r"more than 1000 SSD components, or nested "
                                                   r"more than 32 deep"):
        run(ssp)


def test_references_that_bring_in_too_many_components_are_stopped(tmp_path, test_fmus,
                                                                    monkeypatch):
    # 12 references to an SSD of 10 FMUs: 120 components, above a limit lowered to 50
    # (the default 10,000: one file of 300 references to another of 300 FMUs would be
    # 90,000 components from 41 KB).
    from orchestrator import validate

    monkeypatch.setattr(validate, "MAX_SSD_COMPONENTS", 50)
    leaf = w.ssd(w.system("b", [w.component(f"g{i}", "Gain.fmu") for i in range(10)]))
    refs = [w.component(f"r{i}", "resources/b.ssd", type_=SSD_TYPE) for i in range(12)]
    ssp = w.write_ssp(tmp_path / "p.ssp", {"SystemStructure.ssd": w.ssd(w.system("a", refs)),
                                           "resources/b.ssd": leaf,
                                           "resources/Gain.fmu": test_fmus["Gain"]})
    with pytest.raises(SystemStructureError) as err:
        run(ssp)
    assert err.value.problems == [
        "SystemStructure.ssd:15 <Component>: component r5: the SSD components bring in more "
        "than 50 components"], err.value.problems


def test_the_component_limit_counts_nested_references_as_they_expand(tmp_path, test_fmus,
                                                                     monkeypatch):
    # One reference to a file with 12 references to a file of 10 FMUs: stopped at the
    # sixth inner reference, before the others are expanded.
    from orchestrator import validate

    monkeypatch.setattr(validate, "MAX_SSD_COMPONENTS", 50)
    leaf = w.ssd(w.system("c", [w.component(f"g{i}", "Gain.fmu") for i in range(10)]))
    middle = w.ssd(w.system("b", [w.component(f"r{i}", "c.ssd", type_=SSD_TYPE)
                                  for i in range(12)]))
    top_ssd = w.ssd(w.system("a", [w.component("m", "resources/b.ssd", type_=SSD_TYPE)]))
    ssp = w.write_ssp(tmp_path / "p.ssp", {"SystemStructure.ssd": top_ssd,
                                           "resources/b.ssd": middle,
                                           "resources/c.ssd": leaf,
                                           "resources/Gain.fmu": test_fmus["Gain"]})
    with pytest.raises(SystemStructureError) as err:
        run(ssp)
    [problem] = err.value.problems
    assert problem.endswith(": component m.r5: the SSD components bring in more than 50 "
                            "components"), problem
    assert problem.startswith("b.ssd:") or problem.startswith("resources/b.ssd:"), problem
