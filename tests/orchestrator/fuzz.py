"""Mutation fuzzing of the orchestrator with broken SSP packages.

A valid seed package (:func:`seed_files`: a nested subsystem, Python and C FMUs, Real,
Integer and Boolean connections, a LinearTransformation and a value map, units, inline and external
parameter values, a parameter mapping, a DefaultExperiment) is mutated a few times per
case (:func:`mutate`): XML elements deleted, duplicated, moved or renamed, attributes
deleted or given hostile values, text changed, files truncated or their bytes flipped,
the C FMU's modelDescription edited the same way. Each case is reproducible from its
number alone.

The contract checked (:func:`check_case`): loading and running a package either works or
raises :class:`orchestrator.errors.SspError` with a message; never another exception,
never a crash or a hang, and every FMU instance is freed.

``python tests/orchestrator/fuzz.py --cases 2000`` runs a campaign in worker processes
(a crash or a hang of one case does not end it) and prints each failing case with the
command that replays it; ``tests/orchestrator/test_fuzz.py`` runs a fixed set in CI.
"""

from __future__ import annotations

import argparse
import io
import json
import random
import select
import subprocess
import sys
import tempfile
import time
import traceback
import zipfile
from pathlib import Path

from lxml import etree

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import sspwriter as w  # noqa: E402

#: Attribute values that have broken parsers before: empty, not numbers, not finite,
#: out of range, paths out of the package, URIs, names that exist elsewhere.
HOSTILE = ["", " ", "NaN", "INF", "-INF", "-1", "0", "1e400", "-0", "1e-320", "0x10",
           "true", "false", "2", "1.5", "abc", "a.b", "a..b", ".", "..", "../x",
           "/etc/passwd", "file:///etc/passwd", "http://example.com/x.fmu",
           "resources/missing.fmu", "resources", "resources/", "SystemStructure.ssd",
           "\u00e9\u00e8", "x" * 5000, "y[1]", "1 2", "\t", "%s%n", "{}", "0.0.0",
           "application/x-ssp-definition", "application/x-ssp-package"]

def _ns(prefix: str) -> str:
    return {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
            "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
            "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
            "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"}[prefix]


#: Element names a renamed element may take (SSD, SSC, SSV, FMI).
RENAMES = [f"{{{_ns('ssd')}}}{t}" for t in (
    "System", "Component", "Connector", "Connectors", "Connection", "Connections",
    "Elements", "ParameterBinding", "ParameterBindings", "ParameterValues",
    "DefaultExperiment", "Annotations", "SignalDictionary", "SignalDictionaryReference",
    "Units")] + [f"{{{_ns('ssc')}}}{t}" for t in (
        "Real", "Integer", "Boolean", "String", "Enumeration", "Binary", "Unit",
        "BaseUnit", "LinearTransformation", "Annotation")] + [
    f"{{{_ns('ssv')}}}{t}" for t in ("Parameter", "Real", "Integer", "Boolean", "String")
] + ["ScalarVariable", "Real", "Integer", "Boolean", "String", "Unknown", "Unit",
     "CoSimulation", "ModelVariables", "ModelStructure", "Outputs", "InitialUnknowns"]

#: Stop time of every case, s (3 steps of the seed's 0.1 s).
STOP = 0.3
#: The Python test FMUs of the seed (``conftest.TEST_FMUS``).
SEED_FMUS = ("Source", "Gain", "Typed")


def seed_files(fmus: dict[str, Path], c_fmu: Path) -> dict[str, str | bytes]:
    """The seed package: name -> content; it runs without error."""
    src = w.component(
        "src", "resources/Source.fmu", w.connector("y", "output", "Real", "m"),
        params=w.bindings(w.binding(values=w.parameter_set(
            w.parameter("a", "Real", 1.0), w.parameter("b", "Real", 0.5)))))
    c = w.component(
        "c", "resources/CCounter.fmu", w.connector("u", "input", "Real", "m"),
        w.connector("y", "output", "Real", "m"), w.connector("x", "output"),
        w.connector("count", "output", "Integer"), w.connector("b_out", "output", "Boolean"),
        params=w.bindings(w.binding(source="resources/c.ssv",
                                    mapping_source="resources/c.ssm")))
    gain = w.component("g", "resources/Gain.fmu", w.connector("u", "input"),
                       w.connector("y", "output"),
                       params=w.bindings(w.binding(values=w.parameter_set(
                           w.parameter("k", "Real", 2.0)))))
    sub = w.system("sub", [gain],
                   [w.connection("in", "g.u"), w.connection("g.y", "out")],
                   system_connectors=[w.connector("in", "input"),
                                      w.connector("out", "output")])
    typed = w.component(
        "t", "resources/Typed.fmu", w.connector("r_in", "input"),
        w.connector("i_in", "input", "Integer"), w.connector("b_in", "input", "Boolean"),
        w.connector("r_out", "output"), w.connector("i_out", "output", "Integer"),
        params=w.bindings(w.binding(values=w.parameter_set(
            w.parameter("offset", "Integer", 3), w.parameter("label", "String", "fz")))))
    links = [w.connection("src.y", "c.u", w.linear(factor=0.5, offset=0.1)),
             w.connection("c.y", "sub.in"), w.connection("sub.out", "t.r_in"),
             w.connection("c.count", "t.i_in", w.value_map("Integer", [(4, 40)])),
             w.connection("c.b_out", "t.b_in")]
    text = w.ssd(w.system("top", [src, c, sub, typed], links),
                 unit_defs=w.units(("m", {"m": "1"})), start=0.0, stop=STOP,
                 step_annotation=0.1)
    return {
        "SystemStructure.ssd": text,
        "resources/c.ssv": w.parameter_set(
            w.parameter("gain", "Real", 3.0), w.parameter("start_count", "Integer", 4),
            root=True),
        "resources/c.ssm": w.parameter_mapping(
            w.mapping_entry("gain", "k"), w.mapping_entry("start_count", "n0"), root=True),
        "resources/Source.fmu": fmus["Source"].read_bytes(),
        "resources/Gain.fmu": fmus["Gain"].read_bytes(),
        "resources/Typed.fmu": fmus["Typed"].read_bytes(),
        "resources/CCounter.fmu": c_fmu.read_bytes(),
    }


# ------------------------------------------------------------------------ mutations

#: Values an attribute of this name may take that stay valid by the schemas, to reach
#: the checks behind them.
KINDS = {"kind": ["input", "output", "parameter", "calculatedParameter", "inout"],
         "causality": ["input", "output", "parameter", "calculatedParameter", "local",
                       "independent"],
         "variability": ["constant", "fixed", "tunable", "discrete", "continuous"],
         "initial": ["exact", "approx", "calculated"],
         "suppressUnitConversion": ["true", "false"],
         "type": ["application/x-fmu-sharedlibrary", "application/x-ssp-definition",
                  "application/x-ssp-package"]}
NUMBERS = ["0", "-1", "1", "0.5", "1e-12", "1e300", "-1e300", "3", "7", "100000000000"]


def _same_kind(rng: random.Random, name: str, value: str, vocabulary: dict) -> str:
    """Another value of attribute ``name`` that the schemas still accept."""
    if name in KINDS:
        return rng.choice(KINDS[name])
    try:
        float(value)
    except ValueError:
        return rng.choice(vocabulary.get(name) or [value])
    return rng.choice(NUMBERS)


def _mutate_tree(rng: random.Random, root: etree._Element, vocabulary: dict) -> str:
    elements = [e for e in root.iter() if isinstance(e.tag, str)]
    target = rng.choice(elements)
    everything = sorted({v for values in vocabulary.values() for v in values})
    op = rng.choice(["delete", "duplicate", "move", "rename", "drop_attr", "set_attr",
                     "swap_attr", "add_attr", "text", "same_kind", "same_kind", "same_kind",
                     "same_kind", "retype"])
    if op == "retype":
        typed = [e for e in elements if etree.QName(e).localname
                 in ("Real", "Integer", "Boolean", "String", "Enumeration")]
        if typed:
            target = rng.choice(typed)
            kind = rng.choice(["Real", "Integer", "Boolean", "String"])
            target.tag = f"{{{etree.QName(target).namespace}}}{kind}" \
                if etree.QName(target).namespace else kind
            return f"retype to <{kind}>"
        op = "same_kind"
    if op == "same_kind":
        with_attrs = [e for e in elements if e.attrib]
        target = rng.choice(with_attrs)
        name = rng.choice(sorted(target.attrib))
        target.set(name, _same_kind(rng, name, target.get(name), vocabulary))
        return f"same_kind {name}={target.get(name)!r} <{etree.QName(target).localname}>"
    parent = target.getparent()
    if op in ("delete", "duplicate", "move") and parent is None:
        op = "set_attr"
    if op == "delete":
        parent.remove(target)
    elif op == "duplicate":
        parent.insert(parent.index(target), etree.fromstring(etree.tostring(target)))
    elif op == "move":
        parent.remove(target)
        hosts = [e for e in root.iter() if isinstance(e.tag, str)]
        rng.choice(hosts).append(target)
    elif op == "rename":
        target.tag = rng.choice(RENAMES)
    elif op == "drop_attr" and target.attrib:
        del target.attrib[rng.choice(sorted(target.attrib))]
    elif op in ("set_attr", "swap_attr", "drop_attr") and target.attrib:
        name = rng.choice(sorted(target.attrib))
        value = rng.choice(HOSTILE if op != "swap_attr" else everything)
        target.set(name, value)
        op = f"{op} {name}"
    elif op == "add_attr":
        name = rng.choice(["name", "kind", "unit", "factor", "offset", "stopTime",
                           "stepSize", "source", "prefix", "valueReference", "causality",
                           "variability", "initial", "start", "type", "version", "zz"])
        target.set(name, rng.choice(HOSTILE + everything))
        op = f"add_attr {name}"
    else:
        target.text = rng.choice(HOSTILE + ["<x/>", "]]>", "&amp;"])
        op = "text"
    return f"{op} <{etree.QName(target).localname}>"


def _vocabulary(files: dict[str, bytes]) -> dict[str, list[str]]:
    """Attribute name -> every value it has in the seed's XML files and modelDescriptions."""
    words: dict[str, set[str]] = {}
    texts = [data for name, data in files.items() if name.endswith((".ssd", ".ssv", ".ssm"))]
    with zipfile.ZipFile(io.BytesIO(files["resources/CCounter.fmu"])) as fmu:
        texts.append(fmu.read("modelDescription.xml"))
    for data in texts:
        for e in etree.fromstring(data).iter():
            if isinstance(e.tag, str):
                for k, v in e.attrib.items():
                    words.setdefault(k, set()).add(v)
    return {k: sorted(v) for k, v in words.items()}


def _mutated_fmu(fmu: bytes, rng: random.Random, vocabulary: dict) -> tuple[bytes, str]:
    """``fmu`` with one tree mutation of its modelDescription.xml, and what it was."""
    out = io.BytesIO()
    said = ""
    with zipfile.ZipFile(io.BytesIO(fmu)) as zin, zipfile.ZipFile(out, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                root = etree.fromstring(data)
                said = _mutate_tree(rng, root, vocabulary)
                data = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
            zout.writestr(info, data)
    return out.getvalue(), said


def mutate(case: int, seed: dict[str, str | bytes]) -> tuple[dict[str, bytes], list[str]]:
    """Case ``case``'s package (name -> bytes) and the list of mutations made."""
    rng = random.Random(case)
    files = {k: v.encode() if isinstance(v, str) else v for k, v in seed.items()}
    vocabulary = _vocabulary(files)
    done: list[str] = []
    xml_names = [n for n in files if n.endswith((".ssd", ".ssv", ".ssm"))]
    for _ in range(rng.choice([1, 1, 1, 2, 2, 3, 5])):
        roll = rng.random()
        xml_names = [n for n in xml_names if n in files]
        if roll < 0.70 and xml_names:
            name = rng.choice(xml_names)
            try:
                root = etree.fromstring(files[name])
            except etree.XMLSyntaxError:
                continue  # broken by an earlier mutation of this case
            done.append(f"{name}: {_mutate_tree(rng, root, vocabulary)}")
            files[name] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
        elif roll < 0.85 and "resources/CCounter.fmu" in files:
            files["resources/CCounter.fmu"], said = _mutated_fmu(
                files["resources/CCounter.fmu"], rng, vocabulary)
            done.append(f"CCounter modelDescription.xml: {said}")
        elif roll < 0.93 and xml_names:
            name = rng.choice(xml_names)
            data = files[name]
            cut = rng.randrange(max(len(data), 1))
            files[name] = data[:cut]
            done.append(f"{name}: truncated at byte {cut}")
        elif roll < 0.97 and xml_names:
            name = rng.choice(xml_names)
            data = bytearray(files[name])
            if not data:
                continue
            at = rng.randrange(len(data))
            data[at] = rng.randrange(256)
            files[name] = bytes(data)
            done.append(f"{name}: byte {at} set to {data[at]}")
        else:
            name = rng.choice(sorted(files))
            del files[name]
            done.append(f"{name}: removed")
    return files, done


# ------------------------------------------------------------------------ the check

def check_case(case: int, seed: dict, workdir: Path) -> dict:
    """Run case ``case``; the outcome as a dict (``verdict``: ok, error, BUG)."""
    from orchestrator import build
    from orchestrator.errors import SspError
    from orchestrator.run import run

    files, done = mutate(case, seed)
    pkg = w.write_ssp(workdir / f"case{case}.ssp", files)
    live = build.live_instance_count()
    outcome = {"case": case, "mutations": done}
    try:
        run(pkg, stop_time=STOP, output=workdir / f"case{case}.csv")
        outcome["verdict"] = "ok"
    except SspError as exc:
        message = str(exc)
        outcome["verdict"] = "error"
        outcome["message"] = message[:1000]
        if not message.strip() or "Traceback" in message:
            outcome["verdict"] = "BUG"
            outcome["why"] = "an SspError without a readable message"
    except Exception:  # noqa: BLE001 - the point of the check
        outcome["verdict"] = "BUG"
        outcome["why"] = "not an SspError"
        outcome["message"] = traceback.format_exc()[-2000:]
    finally:
        pkg.unlink(missing_ok=True)
        (workdir / f"case{case}.csv").unlink(missing_ok=True)
    if build.live_instance_count() != live:
        outcome["verdict"] = "BUG"
        outcome["why"] = f"{build.live_instance_count() - live} FMU instance(s) not freed"
    return outcome


def build_seed_fmus(dest: Path) -> tuple[dict[str, Path], Path]:
    """The test FMUs the seed needs, built as the test fixtures build them."""
    import conftest

    fmus = conftest.build_test_fmus(dest / "py", list(SEED_FMUS))
    return fmus, conftest.build_c_fmu(dest / "c")


def _seed(seed_dir: Path) -> dict:
    """The seed package of the FMUs in ``seed_dir`` (``py/<name>.fmu``, ``c/CCounter.fmu``)."""
    fmus = {name: seed_dir / "py" / f"{name}.fmu" for name in SEED_FMUS}
    return seed_files(fmus, seed_dir / "c" / "CCounter.fmu")


def _worker(seed_dir: Path) -> None:
    """Read case numbers from stdin, answer one JSON line each."""
    seed = _seed(seed_dir)
    with tempfile.TemporaryDirectory(prefix="fuzz_case_") as tmp:
        for line in sys.stdin:
            outcome = check_case(int(line), seed, Path(tmp))
            print(json.dumps(outcome), flush=True)


def campaign(first: int, cases: int, timeout: float, seed_dir: Path) -> list[dict]:
    """Cases ``first`` .. ``first + cases - 1`` in a worker process, restarted after a
    crash or a hang; returns the outcomes, a crash or hang as a BUG."""
    outcomes: list[dict] = []
    command = [sys.executable, __file__, "--worker", str(seed_dir)]
    case = first
    while case < first + cases:
        proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True)
        try:
            while case < first + cases:
                proc.stdin.write(f"{case}\n")
                proc.stdin.flush()
                ready, _, _ = select.select([proc.stdout], [], [], timeout)
                line = proc.stdout.readline() if ready else ""
                if not line:
                    if not ready:
                        proc.kill()  # hung in a case: no end of input will end it
                    why = "hang" if not ready else f"crash (exit {proc.wait()})"
                    outcomes.append({"case": case, "verdict": "BUG", "why": why,
                                     "mutations": mutate(case, _seed(seed_dir))[1]})
                    case += 1
                    break
                outcomes.append(json.loads(line))
                case += 1
        finally:
            # End of input ends a healthy worker, which then removes its extracted FMUs.
            proc.stdin.close()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    return outcomes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=500, help="number of cases")
    parser.add_argument("--first", type=int, default=0, help="number of the first case")
    parser.add_argument("--timeout", type=float, default=60.0, help="s per case")
    parser.add_argument("--case", type=int, help="replay one case in this process")
    parser.add_argument("--worker", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        from orchestrator.process import exit_process

        _worker(args.worker)
        exit_process(0)
    with tempfile.TemporaryDirectory(prefix="fuzz_seed_") as tmp:
        seed_dir = Path(tmp)
        build_seed_fmus(seed_dir)
        if args.case is not None:
            outcome = check_case(args.case, _seed(seed_dir), seed_dir)
            print(json.dumps(outcome, indent=1))
            return 0 if outcome["verdict"] != "BUG" else 1
        began = time.perf_counter()
        outcomes = campaign(args.first, args.cases, args.timeout, seed_dir)
    counts: dict[str, int] = {}
    for o in outcomes:
        counts[o["verdict"]] = counts.get(o["verdict"], 0) + 1
        if o["verdict"] == "BUG":
            print(f"case {o['case']}: {o['why']}; mutations {o['mutations']}")
            print("  " + o.get("message", "").replace("\n", "\n  "))
            print(f"  replay: python tests/orchestrator/fuzz.py --case {o['case']}")
    print(f"{len(outcomes)} cases in {time.perf_counter() - began:.0f} s: "
          + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 1 if counts.get("BUG") else 0


if __name__ == "__main__":
    from orchestrator.process import exit_process

    exit_process(main())  # not sys.exit: pythonfmu's exit-time bug (orchestrator.process)
