"""Opening packages (orchestrator.package): archives, folders, SSD choice, source URIs."""

import zipfile
from pathlib import Path

import pytest
import sspwriter as w

from orchestrator.errors import PackageError
from orchestrator.package import open_package

SSD_TEXT = w.ssd(w.system("root", []))


def test_archive_is_extracted_and_removed_on_close(tmp_path):
    ssp = w.write_ssp(tmp_path / "a.ssp", {"SystemStructure.ssd": SSD_TEXT,
                                           "other.ssd": SSD_TEXT,
                                           "resources/x.txt": "hello"})
    package = open_package(ssp)
    root = package.root
    assert (root / "resources" / "x.txt").read_text() == "hello"
    assert package.ssd_files == ["SystemStructure.ssd", "other.ssd"]
    assert package.ssd_path() == root / "SystemStructure.ssd"
    assert package.ssd_path("other.ssd") == root / "other.ssd"
    package.close()
    assert not root.exists()


def test_workdir_extraction_is_left_to_the_caller(tmp_path):
    ssp = w.write_ssp(tmp_path / "a.ssp", {"SystemStructure.ssd": SSD_TEXT})
    with open_package(ssp, workdir=tmp_path / "out") as package:
        assert package.root == (tmp_path / "out").resolve()
    assert (tmp_path / "out" / "SystemStructure.ssd").is_file()


def test_folder_and_ssd_file_are_used_in_place(tmp_path):
    folder = w.write_dir(tmp_path / "pkg", {"SystemStructure.ssd": SSD_TEXT, "b.ssd": SSD_TEXT})
    with open_package(folder) as package:
        assert package.root == folder.resolve()
        assert package.ssd_files == ["SystemStructure.ssd", "b.ssd"]
    with open_package(folder / "b.ssd") as package:
        assert package.root == folder.resolve()
        # The file given is the SSD: it runs by default or named, another is refused.
        assert package.ssd_path() == package.ssd_path("b.ssd") == folder.resolve() / "b.ssd"
        with pytest.raises(PackageError, match=r"b\.ssd: an SSD file is itself the SSD of "
                                               r"the run, so the SSD 'SystemStructure\.ssd' "
                                               r"asked for besides cannot be run from it"):
            package.ssd_path("SystemStructure.ssd")
    assert (folder / "b.ssd").is_file()


def test_missing_ssd_lists_the_available_ones(tmp_path):
    ssp = w.write_ssp(tmp_path / "a.ssp", {"one.ssd": SSD_TEXT, "two.ssd": SSD_TEXT})
    with open_package(ssp) as package, pytest.raises(
            PackageError, match=r"no SSD file 'SystemStructure.ssd' at the package root "
                                r"\(SSD files found: one.ssd, two.ssd\)"):
        package.ssd_path()


def test_ssd_files_in_a_folder_below_the_root_get_a_hint(tmp_path):
    # Zipping the folder instead of its content puts every file one level down.
    ssp = w.write_ssp(tmp_path / "a.ssp", {"coop/SystemStructure.ssd": SSD_TEXT,
                                           "coop/b.ssd": SSD_TEXT})
    with open_package(ssp) as package, pytest.raises(
            PackageError, match=r"\(SSD files found: none\); the package root must hold them, "
                                r"and coop/SystemStructure.ssd, coop/b.ssd lie in a folder "
                                r"below it \(zip the folder's content, not the folder\)$"):
        package.ssd_path()


def test_not_a_package(tmp_path):
    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    with pytest.raises(PackageError, match=r"bad.ssp: not an SSP package \(neither a zip "
                                           r"archive nor a folder\)"):
        open_package(bad)
    # A download cut short: a zip without its end (the central directory).
    ssp = w.write_ssp(tmp_path / "a.ssp", {"SystemStructure.ssd": SSD_TEXT})
    bad.write_bytes(ssp.read_bytes()[:-30])
    with pytest.raises(PackageError, match=r"bad.ssp: not an SSP package \(a zip archive "
                                           r"that is cut short or damaged\)"):
        open_package(bad)
    with pytest.raises(PackageError, match=r"nothere.ssp: no such SSP file or folder"):
        open_package(tmp_path / "nothere.ssp")


@pytest.fixture
def package(tmp_path):
    folder = w.write_dir(tmp_path / "pkg", {"SystemStructure.ssd": SSD_TEXT,
                                            "resources/my model.fmu": b"x"})
    with open_package(folder) as opened:
        yield opened


@pytest.mark.parametrize("uri", ["resources/my model.fmu", "resources/my%20model.fmu",
                                 "file:resources/my%20model.fmu",
                                 "./resources/../resources/my model.fmu"])
def test_resolve_relative_and_file_uris(package, uri):
    assert package.resolve(uri) == package.root / "resources" / "my model.fmu"


def test_a_missing_source_written_with_backslashes_gets_a_hint(package):
    assert package.missing_hint("resources\\my model.fmu") == (
        " (a backslash separates nothing in a URI: 'resources/my model.fmu' is a file of the "
        "package)")
    assert package.missing_hint("resources\\other.fmu") == ""
    assert package.missing_hint("resources/other.fmu") == ""


def test_resolve_absolute_file_uri_inside_the_package(package):
    target = package.root / "resources" / "my model.fmu"
    assert package.resolve(target.as_uri()) == target


@pytest.mark.parametrize("uri,message", [
    ("http://example.com/a.fmu", r"source 'http://example.com/a.fmu' is a network URI \(http:\)"),
    ("https://example.com/a.fmu", r"is a network URI \(https:\)"),
    ("../outside.fmu", r"source '../outside.fmu' escapes the package"),
    ("file:///etc/passwd", r"source 'file:///etc/passwd' escapes the package"),
    ("/etc/passwd", r"source '/etc/passwd' escapes the package"),
    ("file://server/share/a.fmu", r"names a remote host 'server'"),
    ("C:/models/a.fmu", r"unsupported URI scheme 'c'"),
    ("ftp2://x/a.fmu", r"unsupported URI scheme 'ftp2'"),
    ("#disturbance", r"source '#disturbance' refers to an element of this document by its "
                     r"id, which is not supported"),
    ("resources/my%20model.fmu?x=1", r"has a query or fragment \('\?\.\.\.', '#\.\.\.'\), "
                                     r"which is not supported: give the file alone"),
    ("resources/my%20model.fmu#part", r"has a query or fragment"),
])
def test_resolve_refuses(package, uri, message):
    with pytest.raises(ValueError, match=message):
        package.resolve(uri)


def test_resolve_refuses_a_link_leading_out(package, tmp_path):
    outside = tmp_path / "secret.fmu"
    outside.write_bytes(b"x")
    (package.root / "resources" / "link.fmu").symlink_to(outside)
    with pytest.raises(ValueError, match="'resources/link.fmu' escapes the package"):
        package.resolve("resources/link.fmu")


def test_extraction_keeps_nested_folders(tmp_path):
    path = tmp_path / "n.ssp"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", SSD_TEXT)
        zf.writestr("resources/", "")
        zf.writestr("resources/deep/er/f.txt", "1")
    with open_package(path) as package:
        assert (package.root / "resources/deep/er/f.txt").read_text() == "1"
        assert isinstance(package.root, Path)
