"""Open an SSP package safely: a ``.ssp`` zip archive or an unpacked folder.

An ``.ssp`` comes from someone else. Extraction refuses every entry that could land
outside the extraction folder (``../``, absolute paths, drive letters, symbolic links,
anything whose resolved path leaves the folder) and stops zip bombs with limits on the
number of entries, the size of each entry, the total size and the compression ratio.
Sizes are counted while decompressing, so a lying zip header does not help.

References inside the package (``Component source``, ``ParameterBinding source``) are
URIs relative to the SSD file (SSP 1.0, section 2 "Packaging": every ``.ssd`` sits at
the root of the archive). :meth:`Package.resolve` turns one into a path inside the
package or says why it cannot: no network schemes, no escape from the package.
"""

from __future__ import annotations

import os
import re
import stat
import tempfile
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlsplit

from .errors import PackageError

DEFAULT_SSD = "SystemStructure.ssd"
#: An FMI 2.0 modelIdentifier: a C name (section 2.2.1). It names an FMU's extraction
#: folder and the shared library that is loaded, so nothing else may pass.
C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class Limits:
    """Zip-bomb limits of the extraction.

    Attributes
    ----------
    max_entries : int
        Number of entries in the archive.
    max_entry_size : int
        Uncompressed size of one entry, in bytes.
    max_total_size : int
        Uncompressed size of all entries, in bytes.
    max_ratio : float
        Uncompressed / compressed size of one entry; checked for entries larger than
        ``ratio_threshold`` bytes (small files of zeros compress legitimately well).
    ratio_threshold : int
        See ``max_ratio``.
    """

    max_entries: int = 10_000
    max_entry_size: int = 512 * 2**20
    max_total_size: int = 2 * 2**30
    max_ratio: float = 200.0
    ratio_threshold: int = 2**20


@dataclass
class Package:
    """An opened SSP package.

    Attributes
    ----------
    root : Path
        Absolute, resolved folder holding the package files (extracted or given).
    source : str
        The path the user gave, for messages.
    ssd_files : list of str
        Names of the ``.ssd`` files at the root, sorted.
    default_ssd : str
        The SSD run when none is named: ``SystemStructure.ssd``, or the ``.ssd`` file the
        package was opened by.
    opened_by_ssd : bool
        Opened by one ``.ssd`` file: that is the SSD, and naming another is an error.
    """

    root: Path
    source: str
    ssd_files: list[str]
    default_ssd: str = DEFAULT_SSD
    opened_by_ssd: bool = False
    _tmp: tempfile.TemporaryDirectory | None = field(default=None, repr=False)

    def close(self) -> None:
        """Remove the extraction folder (no-op for an unpacked folder)."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> Package:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def ssd_path(self, ssd: str | None = None) -> Path:
        """Path of the selected SSD file (:attr:`default_ssd` by default).

        Raises
        ------
        PackageError
            If the package has no such SSD; the message lists the ones it has.
        """
        name = self.default_ssd if ssd is None else ssd
        if self.opened_by_ssd and name != self.default_ssd:
            raise PackageError(f"{self.source}: an SSD file is itself the SSD of the run, "
                               f"so the SSD {name!r} asked for besides cannot be run from "
                               "it (open the package folder or .ssp to choose among its "
                               "SSD files)")
        if name not in self.ssd_files:
            have = ", ".join(self.ssd_files) if self.ssd_files else "none"
            deeper = sorted(p.relative_to(self.root).as_posix()
                            for p in self.root.glob("*/*.ssd")) if not self.ssd_files else []
            listed = ", ".join(deeper[:3]) + (", ..." if len(deeper) > 3 else "")
            hint = (f"; the package root must hold them, and {listed} "
                    f"{'lies' if len(deeper) == 1 else 'lie'} in a folder below it (zip the "
                    "folder's content, not the folder)" if deeper else "")
            raise PackageError(f"{self.source}: no SSD file {name!r} at the package root "
                               f"(SSD files found: {have}){hint}")
        return self.root / name

    def missing_hint(self, uri: str, base: Path | None = None) -> str:
        """For a ``source`` that names no file: a hint when the URI has backslashes and the
        same path with slashes is a file of the package (a Windows path; a URI separates
        with ``/`` only, RFC 3986), else an empty string."""
        if "\\" not in uri:
            return ""
        fixed = uri.replace("\\", "/")
        try:
            found = self.resolve(fixed, base).is_file()
        except (ValueError, OSError):
            return ""
        return (f" (a backslash separates nothing in a URI: {fixed!r} is a file of the "
                f"package)") if found else ""

    def resolve(self, uri: str, base: Path | None = None) -> Path:
        """Resolve a ``source`` URI of the package to a path inside it.

        Parameters
        ----------
        uri : str
            Relative path or URI (``resources/a.fmu``, ``file:resources/a.fmu``,
            ``file:///abs/path/a.fmu``, percent-encoding allowed).
        base : Path, optional
            Folder relative URIs start from; the package root by default.

        Returns
        -------
        Path
            The resolved absolute path (it may not exist; the caller checks).

        Raises
        ------
        ValueError
            If the URI uses another scheme than ``file`` (no network access), or if it
            resolves outside the package; the message says which.
        """
        parts = urlsplit(uri)
        scheme = parts.scheme.lower()
        if scheme in ("http", "https", "ftp", "ftps"):
            raise ValueError(f"source {uri!r} is a network URI ({scheme}:); only files "
                             f"inside the package are allowed")
        if scheme not in ("", "file") or (len(scheme) == 1 and scheme.isalpha()):
            raise ValueError(f"source {uri!r} has unsupported URI scheme {scheme!r}; "
                             f"use a path relative to the package")
        if parts.netloc not in ("", "localhost"):
            raise ValueError(f"source {uri!r} names a remote host {parts.netloc!r}")
        path = unquote(parts.path)
        if not path and parts.fragment:
            raise ValueError(f"source {uri!r} refers to an element of this document by "
                             "its id, which is not supported: give the file of the "
                             "component")
        if not path:
            raise ValueError(f"source {uri!r} is empty")
        if parts.query or parts.fragment:
            raise ValueError(f"source {uri!r} has a query or fragment ('?...', '#...'), "
                             "which is not supported: give the file alone")
        start = self.root if base is None else base
        target = Path(path) if os.path.isabs(path) else start / path
        resolved = target.resolve()
        if not resolved.is_relative_to(self.root):
            raise ValueError(f"source {uri!r} escapes the package (resolves outside it)")
        return resolved


def _zip_signature(path: Path) -> bool:
    """The file starts as a zip archive does (a local file header), so it is one whose
    end (the central directory) is missing or damaged."""
    try:
        with open(path, "rb") as f:
            return f.read(4) == b"PK\x03\x04"
    except OSError:
        return False


def open_package(path: str | os.PathLike, workdir: str | os.PathLike | None = None,
                 limits: Limits | None = None) -> Package:
    """Open an SSP package: extract a ``.ssp`` archive safely, or use a folder as is.

    Parameters
    ----------
    path : str or PathLike
        A ``.ssp`` (zip) file, an unpacked package folder, or one ``.ssd`` file (its
        folder is then the package).
    workdir : str or PathLike, optional
        Empty folder to extract into; the caller owns it. By default a temporary
        folder owned by the returned :class:`Package` (removed by ``close()``).
    limits : Limits, optional
        Zip-bomb limits; :class:`Limits` defaults otherwise.

    Returns
    -------
    Package

    Raises
    ------
    PackageError
        If the path does not exist, is not a zip archive or folder, or an entry is
        unsafe or too large (the message names the entry).
    """
    src = Path(path)
    limits = Limits() if limits is None else limits
    if src.is_dir():
        root = src.resolve()
        return Package(root=root, source=str(path), ssd_files=_ssd_files(root))
    if src.is_file() and src.suffix.lower() == ".ssd":
        root = src.parent.resolve()
        return Package(root=root, source=str(path), ssd_files=_ssd_files(root),
                       default_ssd=src.name, opened_by_ssd=True)
    if not src.exists():
        raise PackageError(f"{path}: no such SSP file or folder")
    if not src.is_file():  # a FIFO or a device would block or never end
        raise PackageError(f"{path}: not an SSP package (not a regular file or folder)")
    if not zipfile.is_zipfile(src):
        what = "a zip archive that is cut short or damaged" if _zip_signature(src) \
            else "neither a zip archive nor a folder"
        raise PackageError(f"{path}: not an SSP package ({what})")
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="ssp_")
        dest = Path(tmp.name)
    else:
        dest = Path(workdir)
        dest.mkdir(parents=True, exist_ok=True)
    try:
        extract_archive(src, dest, limits)
    except BaseException:
        if tmp is not None:
            tmp.cleanup()
        raise
    root = dest.resolve()
    return Package(root=root, source=str(path), ssd_files=_ssd_files(root), _tmp=tmp)


def _ssd_files(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir()
                  if p.is_file() and p.suffix.lower() == ".ssd")


def check_entry_name(name: str) -> PurePosixPath:
    """Check one archive entry name and return it as a relative POSIX path.

    Parameters
    ----------
    name : str
        The entry name as stored in the zip archive.

    Returns
    -------
    PurePosixPath

    Raises
    ------
    ValueError
        If the name is absolute, has a drive letter, contains ``..``, a NUL or is empty.
    """
    norm = name.replace("\\", "/")
    if "\x00" in norm:
        raise ValueError("contains a NUL character")
    if norm.startswith("/"):
        raise ValueError("is an absolute path")
    if len(norm) >= 2 and norm[1] == ":" and norm[0].isalpha():
        raise ValueError("has a drive letter (absolute path)")
    rel = PurePosixPath(norm)
    if ".." in rel.parts:
        raise ValueError("contains '..' (would be written outside the extraction folder)")
    if not rel.parts or rel.parts == (".",):
        raise ValueError("is empty")
    return rel


def extract_archive(archive: Path, dest: Path, limits: Limits) -> None:
    """Extract a zip archive into ``dest``, refusing unsafe or oversized entries.

    Parameters
    ----------
    archive : Path
        The zip file.
    dest : Path
        Existing folder to extract into.
    limits : Limits
        Zip-bomb limits.

    Raises
    ------
    PackageError
        For the first unsafe entry (``../``, absolute path, symbolic link, resolving
        outside ``dest``, duplicate) or exceeded limit, naming the entry.
    """
    where = archive.name
    root = dest.resolve()
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as exc:
        raise PackageError(f"{where}: cannot read the zip archive: {exc}") from exc
    with zf:
        infos = zf.infolist()
        if len(infos) > limits.max_entries:
            raise PackageError(f"{where}: {len(infos)} entries exceed the limit of "
                               f"{limits.max_entries} (zip bomb?)")
        declared = sum(i.file_size for i in infos)
        if declared > limits.max_total_size:
            raise PackageError(f"{where}: uncompressed size {declared} B exceeds the limit "
                               f"of {limits.max_total_size} B (zip bomb?)")
        seen: set[str] = set()
        plan = []
        for info in infos:
            try:
                rel = check_entry_name(info.filename)
            except ValueError as exc:
                raise PackageError(f"{where}: entry {info.filename!r} {exc}") from None
            mode = info.external_attr >> 16
            if stat.S_ISLNK(mode):
                raise PackageError(f"{where}: entry {info.filename!r} is a symbolic link "
                                   f"(links are not allowed in a package)")
            key = str(rel).lower()
            if key in seen:
                raise PackageError(f"{where}: entry {info.filename!r} appears twice")
            seen.add(key)
            _check_entry_size(where, info, limits)
            plan.append((info, rel))
        total = 0
        folders = _Folders(root, where)
        for info, rel in plan:
            try:
                total = _extract_entry(zf, info, rel, folders, where, limits, total)
            except (zipfile.BadZipFile, zlib.error, EOFError) as exc:
                raise PackageError(f"{where}: entry {info.filename!r} is corrupt "
                                   f"({exc})") from None
            except (RuntimeError, NotImplementedError) as exc:  # encrypted, unknown method
                raise PackageError(f"{where}: entry {info.filename!r} cannot be read: "
                                   f"{exc}") from None
            except OSError as exc:  # a file/folder clash, a name too long, a full disk
                raise PackageError(f"{where}: entry {info.filename!r} cannot be written: "
                                   f"{exc.strerror or exc}") from None


class _Folders:
    """The folders of an extraction, each created and checked once.

    A folder is checked to resolve inside the extraction root (a link that was there
    before could lead elsewhere), then created, when an entry first needs it; files are
    created with ``O_EXCL``, which never follows a link at the last component.
    """

    def __init__(self, root: Path, where: str):
        self.root = root
        self.where = where
        self.checked: set[tuple[str, ...]] = {()}

    def make(self, parts: tuple[str, ...], entry: str) -> Path:
        """The folder ``root/parts``, created and checked if not done yet."""
        path = self.root.joinpath(*parts)
        if parts not in self.checked:
            if not path.resolve().is_relative_to(self.root):
                raise PackageError(f"{self.where}: entry {entry!r} resolves outside the "
                                   f"extraction folder")
            path.mkdir(parents=True, exist_ok=True)
            self.checked.add(parts)
        return path


def _extract_entry(zf: zipfile.ZipFile, info: zipfile.ZipInfo, rel: PurePosixPath,
                   folders: _Folders, where: str, limits: Limits, total: int) -> int:
    """Write one checked entry; return the running total of decompressed bytes."""
    if info.is_dir():
        folders.make(rel.parts, info.filename)
        return total
    target = folders.make(rel.parts[:-1], info.filename) / rel.parts[-1]
    return _copy_entry(zf, info, target, where, limits, total)


def _check_entry_size(where: str, info: zipfile.ZipInfo, limits: Limits) -> None:
    if info.file_size > limits.max_entry_size:
        raise PackageError(f"{where}: entry {info.filename!r} has {info.file_size} B "
                           f"uncompressed, over the limit of {limits.max_entry_size} B")
    if info.file_size > limits.ratio_threshold:
        ratio = info.file_size / max(info.compress_size, 1)
        if ratio > limits.max_ratio:
            raise PackageError(f"{where}: entry {info.filename!r} has compression ratio "
                               f"{ratio:.0f}, over the limit of {limits.max_ratio:g} "
                               f"(zip bomb?)")


def _copy_entry(zf: zipfile.ZipFile, info: zipfile.ZipInfo, target: Path, where: str,
                limits: Limits, total: int) -> int:
    """Stream one entry to disk, counting the real decompressed bytes."""
    size = 0
    with zf.open(info) as src, open(target, "xb") as dst:
        while chunk := src.read(1 << 20):
            size += len(chunk)
            total += len(chunk)
            if size > limits.max_entry_size or size > info.file_size:
                raise PackageError(f"{where}: entry {info.filename!r} decompresses to more "
                                   f"than its declared or allowed size")
            if total > limits.max_total_size:
                raise PackageError(f"{where}: entry {info.filename!r} takes the total past "
                                   f"the limit of {limits.max_total_size} B (zip bomb?)")
            dst.write(chunk)
    return total

