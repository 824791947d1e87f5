"""Build every FMU of the project, standard-conformant and byte-reproducible.

Usage::

    python -m fmus.build --out build/fmus [--only NAME ...]

Discovery: every slave script ``fmus/**/coop_*.py`` is one FMU (the module name is the
script's stem, unique across the project, see DESIGN.md's traps). ``NAME`` matches the
script stem (``coop_irb6``), the stem without ``coop_`` (``irb6``) or the class name
(``IRB6``), case-insensitively.

For each script the build

1. stages the bundle: a copy of ``robotics/`` (sources, ``robotics/data`` and the compiled
   kernels ``robotics/_kernels.*.so`` when the install built them, see
   :mod:`robotics.compiled`), of
   ``fmus/__init__.py`` + ``fmus/common.py`` and of the non-``coop_`` modules of the
   script's own folder (support code shared by the FMUs of that folder), without caches;
2. runs ``python -m pythonfmu build --handle-state`` on it in a fresh interpreter, with the
   FMU's ``README.md`` as ``documentation/`` (and as text in ``documentation/index.html``,
   the entry point FMI 2.0 names); the slave's :meth:`fmus.common.CoopSlave.to_xml`
   already writes units, descriptions and the complete ModelStructure;
3. normalizes the archive: drops pythonfmu's ``__pycache__``/``*.pyc``, removes the
   ``generationDateAndTime`` attribute, derives the GUID from a SHA-256 of the content,
   writes the entries sorted, with a fixed timestamp (1980-01-01) and fixed permissions;
4. adds the bytecode of every Python file of ``resources/`` for the building interpreter
   (``__pycache__/<name>.cpython-311.pyc`` for Python 3.11), hash-checked (PEP 552): an
   importer extracts an FMU into a fresh folder, where Python would otherwise compile
   every module again at each instantiation in a new process (about 50 ms for the seven
   FMUs of a run). Python uses such a file only while the hash of the ``.py`` beside it
   matches; another Python version ignores it.

Building twice from the same sources with the same Python therefore gives byte-identical
FMUs.
"""

from __future__ import annotations

import argparse
import hashlib
import html
import os
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from xml.etree import ElementTree

REPO = Path(__file__).resolve().parent.parent
FMU_ROOT = REPO / "fmus"
#: Files of the ``fmus`` package every FMU carries (the shared support code).
SUPPORT_FILES = ("__init__.py", "common.py", "plant.py")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


class BuildError(RuntimeError):
    """An FMU could not be built; the message names the slave script."""


def discover(root: Path = FMU_ROOT) -> list[Path]:
    """Slave scripts ``coop_*.py`` under ``root``, sorted by path."""
    return sorted(p for p in root.glob("**/coop_*.py") if "__pycache__" not in p.parts)


def class_name(script: Path) -> str | None:
    """Name of the first class defined at module level in ``script`` (its model name)."""
    match = re.search(r"^class (\w+)\(", script.read_text(encoding="utf-8"), re.MULTILINE)
    return match.group(1) if match else None


def select(scripts: list[Path], names: list[str] | None) -> list[Path]:
    """Scripts matching any of ``names`` (stem, stem without ``coop_``, or class name).

    Raises
    ------
    BuildError
        If a name matches no script.
    """
    if not names:
        return scripts
    chosen = []
    for name in names:
        key = name.lower()
        hits = [s for s in scripts
                if key in {s.stem.lower(), s.stem.lower().removeprefix("coop_"),
                           (class_name(s) or "").lower()}]
        if not hits:
            known = ", ".join(class_name(s) or s.stem for s in scripts)
            raise BuildError(f"--only {name}: no FMU of that name; known: {known}")
        chosen += [h for h in hits if h not in chosen]
    return chosen


def _copy_tree(src: Path, dst: Path) -> None:
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".*"))


def _stage(stage: Path, script: Path) -> list[Path]:
    """Copy the bundled project files into ``stage``; return the paths to pass to pythonfmu."""
    _copy_tree(REPO / "robotics", stage / "robotics")
    (stage / "fmus").mkdir()
    for name in SUPPORT_FILES:
        shutil.copy(FMU_ROOT / name, stage / "fmus" / name)
    # Support modules shared by the FMUs of one folder (every .py there that is not a
    # slave script), importable as fmus.<folder>.<module>.
    folder = script.parent.relative_to(FMU_ROOT)
    if folder.parts:
        dst = stage / "fmus" / folder
        dst.mkdir(parents=True)
        for src in sorted(script.parent.glob("*.py")):
            if not src.name.startswith("coop_"):
                shutil.copy(src, dst / src.name)
    return [stage / "robotics", stage / "fmus"]


def documentation_index(readme: str) -> str:
    """``documentation/index.html``, the entry point FMI 2.0 (2.3) names: the FMU's README
    (Markdown) as preformatted text, titled by its first heading."""
    first = next((line.lstrip("# ").strip() for line in readme.splitlines()
                  if line.startswith("#")), "FMU")
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(first)}</title>\n</head>\n<body>\n"
            f"<pre style=\"white-space: pre-wrap\">{html.escape(readme)}</pre>\n"
            "</body>\n</html>\n")


def _normalized_xml(data: bytes) -> bytes:
    root = ElementTree.fromstring(data)
    root.attrib.pop("generationDateAndTime", None)
    root.set("guid", _GUID_PLACEHOLDER)
    ElementTree.indent(root, space="  ")
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


#: Compiles the files named on stdin (one relative path per line) under the folder argv[1]
#: into hash-checked bytecode beside them; ``dfile`` keeps build paths out of the code.
_COMPILE = """
import py_compile, sys
for name in sys.stdin.read().split():
    py_compile.compile(sys.argv[1] + '/' + name, dfile=name, doraise=True,
                       invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
"""


def _bytecode(sources: dict[str, bytes]) -> dict[str, bytes]:
    """Hash-checked ``.pyc`` entries of the ``.py`` entries ``sources`` (name -> bytes).

    Compiled in a fresh interpreter without site packages (``-S``, no ``PYTHONPATH``) and
    with ``PYTHONHASHSEED=0``: the order of a set constant in the bytecode follows the
    string hashes, which differ per process otherwise. (``-I`` or ``-E`` would ignore
    that variable.) The bytecode is that of the building Python: builds with one Python
    version are byte-identical.
    """
    with tempfile.TemporaryDirectory(prefix="coop_fmu_pyc_") as tmp:
        for name, data in sources.items():
            (Path(tmp) / name).parent.mkdir(parents=True, exist_ok=True)
            (Path(tmp) / name).write_bytes(data)
        env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
        env["PYTHONHASHSEED"] = "0"
        proc = subprocess.run([sys.executable, "-S", "-s", "-c", _COMPILE, tmp], env=env,
                              input="\n".join(sorted(sources)), capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError(f"compiling the FMU's Python files failed:\n{proc.stderr}")
        tag = sys.implementation.cache_tag
        out = {}
        for name in sources:
            folder, _, file = name.rpartition("/")
            pyc = f"{folder}/__pycache__/{file[:-3]}.{tag}.pyc"
            out[pyc] = (Path(tmp) / pyc).read_bytes()
        return out


def normalize(fmu: Path, dest: Path) -> str:
    """Rewrite ``fmu`` to ``dest`` reproducibly (see the module docstring); return the GUID."""
    entries: dict[str, bytes] = {}
    with zipfile.ZipFile(fmu) as zf:
        for info in zf.infolist():
            name = info.filename
            if info.is_dir() or "__pycache__" in name.split("/") or name.endswith(".pyc"):
                continue
            entries[name.replace("\\", "/")] = zf.read(info)
    entries["modelDescription.xml"] = _normalized_xml(entries["modelDescription.xml"])
    entries.update(_bytecode({name: data for name, data in entries.items()
                              if name.startswith("resources/") and name.endswith(".py")}))
    digest = hashlib.sha256()
    for name in sorted(entries):
        digest.update(name.encode() + b"\0" + hashlib.sha256(entries[name]).digest())
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=4)) + "}"
    entries["modelDescription.xml"] = entries["modelDescription.xml"].replace(
        _GUID_PLACEHOLDER.encode(), guid.encode())
    tmp = dest.with_suffix(".fmu.part")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(entries):
            info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            mode = 0o755 if name.startswith("binaries/") else 0o644
            info.external_attr = (0o100000 | mode) << 16
            info.create_system = 3
            zf.writestr(info, entries[name], compresslevel=9)
    os.replace(tmp, dest)
    return guid


def build_one(script: Path, out: Path) -> Path:
    """Build the FMU of one slave script into directory ``out``; return the FMU's path.

    Raises
    ------
    BuildError
        If pythonfmu fails; the message names the script and carries pythonfmu's output.
    """
    script = script.resolve()
    with tempfile.TemporaryDirectory(prefix="coop_fmu_build_") as tmp:
        tmp = Path(tmp)
        stage, raw, doc = tmp / "stage", tmp / "raw", tmp / "doc"
        stage.mkdir()
        raw.mkdir()
        project = _stage(stage, script)
        cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(raw),
               "--handle-state"]
        readme = script.parent / "README.md"
        if readme.is_file():
            doc.mkdir()
            shutil.copy(readme, doc / "README.md")
            (doc / "index.html").write_text(documentation_index(readme.read_text("utf-8")),
                                            encoding="utf-8", newline="\n")
            cmd += ["--doc", str(doc)]
        cmd += [str(p) for p in project]
        env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONDONTWRITEBYTECODE="1")
        proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        built = sorted(raw.glob("*.fmu"))
        if proc.returncode != 0 or len(built) != 1:
            raise BuildError(f"{script.relative_to(REPO)}: pythonfmu build failed "
                             f"(exit {proc.returncode}):\n{proc.stdout}{proc.stderr}")
        out.mkdir(parents=True, exist_ok=True)
        dest = out / built[0].name
        normalize(built[0], dest)
    return dest


def build_all(out: Path, only: list[str] | None = None, jobs: int | None = None) -> list[Path]:
    """Build the selected FMUs (all by default) into ``out``, ``jobs`` at a time."""
    scripts = select(discover(), only)
    jobs = jobs or min(len(scripts), os.cpu_count() or 1) or 1
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(lambda s: build_one(s, out), scripts))


def main(argv: list[str] | None = None) -> int:
    """Command line entry point; returns the exit status (0 ok, 1 build error)."""
    parser = argparse.ArgumentParser(prog="python -m fmus.build",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("build/fmus"),
                        help="output directory (default build/fmus)")
    parser.add_argument("--only", action="append", metavar="NAME",
                        help="build only this FMU (repeatable)")
    parser.add_argument("--jobs", type=int, default=None,
                        help="parallel builds (default: the number of CPUs, at most the "
                             "number of FMUs)")
    args = parser.parse_args(argv)
    try:
        for path in build_all(args.out, args.only, args.jobs):
            print(path)
    except BuildError as exc:
        print(f"fmus.build: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
