"""Untrusted packages: zip slip, links, zip bombs, XML entities, escaping sources."""

import stat
import zipfile

import pytest
import sspwriter as w

from orchestrator.errors import PackageError, SystemStructureError
from orchestrator.loader import load
from orchestrator.package import Limits, extract_archive, open_package

SSD_TEXT = w.ssd(w.system("root", []))


def _zip(path, entries, compression=zipfile.ZIP_DEFLATED):
    with zipfile.ZipFile(path, "w", compression) as zf:
        for entry in entries:
            if isinstance(entry, zipfile.ZipInfo):
                zf.writestr(entry, "target")
            else:
                name, data = entry
                zf.writestr(name, data)
    return path


@pytest.mark.parametrize("name,reason", [
    ("../evil.txt", r"entry '../evil.txt' contains '..' \(would be written outside"),
    ("resources/../../evil.txt", r"entry 'resources/../../evil.txt' contains '..'"),
    ("..\\evil.txt", r"entry '..\\\\evil.txt' contains '..'"),
    ("/etc/evil.txt", r"entry '/etc/evil.txt' is an absolute path"),
    ("C:/evil.txt", r"entry 'C:/evil.txt' has a drive letter"),
])
def test_zip_slip_is_refused(tmp_path, name, reason):
    ssp = _zip(tmp_path / "slip.ssp", [("SystemStructure.ssd", SSD_TEXT), (name, "x")])
    with pytest.raises(PackageError, match=rf"slip.ssp: {reason}"):
        open_package(ssp, workdir=tmp_path / "out" / "x")
    assert not (tmp_path / "evil.txt").exists()
    assert not (tmp_path / "out" / "evil.txt").exists()
    assert list((tmp_path / "out" / "x").iterdir()) == []  # refused before writing anything


def test_symlink_entry_is_refused(tmp_path):
    link = zipfile.ZipInfo("resources/link.fmu")
    link.external_attr = (stat.S_IFLNK | 0o777) << 16
    ssp = _zip(tmp_path / "link.ssp", [("SystemStructure.ssd", SSD_TEXT), link])
    with pytest.raises(PackageError, match=r"entry 'resources/link.fmu' is a symbolic link"):
        open_package(ssp)


def test_extraction_never_writes_through_a_link_already_in_the_folder(tmp_path):
    # A folder (or file) of the extraction target that is a link out of it: the entry
    # below it is refused, the one at it is not followed; nothing lands outside.
    outside = tmp_path / "outside"
    outside.mkdir()
    archive = _zip(tmp_path / "a.zip", [("ok/a.txt", "1"), ("sub/deeper/b.txt", "2")])
    dest = tmp_path / "dest"
    dest.mkdir()
    (dest / "sub").symlink_to(outside, target_is_directory=True)
    with pytest.raises(PackageError, match=r"a.zip: entry 'sub/deeper/b.txt' resolves "
                                           r"outside the extraction folder"):
        extract_archive(archive, dest, Limits())
    assert not (outside / "deeper").exists()
    assert (dest / "ok" / "a.txt").read_text() == "1"
    archive = _zip(tmp_path / "b.zip", [("c.txt", "3")])
    dest = tmp_path / "dest2"
    dest.mkdir()
    (dest / "c.txt").symlink_to(outside / "c.txt")
    with pytest.raises(PackageError, match=r"b.zip: entry 'c.txt' cannot be written"):
        extract_archive(archive, dest, Limits())
    assert not (outside / "c.txt").exists()


def test_duplicate_entry_is_refused(tmp_path):
    path = tmp_path / "dup.ssp"
    with zipfile.ZipFile(path, "w") as zf, pytest.warns(UserWarning, match="Duplicate name"):
        zf.writestr("a.txt", "1")
        zf.writestr("a.txt", "2")
    with pytest.raises(PackageError, match=r"entry 'a.txt' appears twice"):
        open_package(path)


def test_too_many_entries(tmp_path):
    ssp = _zip(tmp_path / "many.ssp", [(f"f{i}.txt", "x") for i in range(11)])
    with pytest.raises(PackageError, match=r"many.ssp: 11 entries exceed the limit of 10"):
        open_package(ssp, limits=Limits(max_entries=10))


def test_entry_too_large(tmp_path):
    ssp = _zip(tmp_path / "big.ssp", [("big.bin", b"\x01" * 5000)], zipfile.ZIP_STORED)
    with pytest.raises(PackageError, match=r"entry 'big.bin' has 5000 B uncompressed, over "
                                           r"the limit of 4096 B"):
        open_package(ssp, limits=Limits(max_entry_size=4096))


def test_total_too_large(tmp_path):
    ssp = _zip(tmp_path / "total.ssp", [(f"f{i}.bin", b"\x01" * 1000) for i in range(5)])
    with pytest.raises(PackageError, match=r"total.ssp: uncompressed size 5000 B exceeds the "
                                           r"limit of 4000 B \(zip bomb\?\)"):
        open_package(ssp, limits=Limits(max_total_size=4000))


def test_compression_ratio_bomb(tmp_path):
    ssp = _zip(tmp_path / "bomb.ssp", [("zeros.bin", b"\x00" * (4 * 2**20))])
    with pytest.raises(PackageError, match=r"entry 'zeros.bin' has compression ratio \d+, "
                                           r"over the limit of 200 \(zip bomb\?\)"):
        open_package(ssp)


def test_lying_size_header_is_caught_while_decompressing(tmp_path):
    path = _zip(tmp_path / "liar.ssp", [("data.bin", b"\x07" * 3000)], zipfile.ZIP_STORED)
    raw = bytearray(path.read_bytes())
    # Patch the central-directory uncompressed size (offset 24 in the entry) to 100.
    cd = raw.rfind(b"PK\x01\x02")
    raw[cd + 24:cd + 28] = (100).to_bytes(4, "little")
    path.write_bytes(bytes(raw))
    with pytest.raises(PackageError, match=r"liar.ssp: entry 'data.bin' is corrupt"):
        open_package(path)


XXE = ('<?xml version="1.0"?>\n<!DOCTYPE foo [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n')
BILLION_LAUGHS = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
                  '<!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">]>\n')


@pytest.mark.parametrize("prolog", [XXE, BILLION_LAUGHS])
def test_doctype_in_ssd_is_refused(make_package, prolog):
    text = w.ssd(w.system("root", [])).replace('<?xml version="1.0" encoding="UTF-8"?>\n',
                                               prolog)
    path = make_package({"SystemStructure.ssd": text})
    with pytest.raises(SystemStructureError, match=r"SystemStructure.ssd:1: DOCTYPE "
                                                   r"declarations are not allowed"):
        load(path)


def test_doctype_in_external_ssv_is_refused(make_package):
    ssv = w.parameter_set(w.parameter("k", "Real", 2.0), root=True).replace(
        '<?xml version="1.0" encoding="UTF-8"?>\n', XXE)
    text = w.ssd(w.system("root", [w.component("g", "resources/Gain.fmu")],
                          params=w.bindings(w.binding(source="p.ssv"))))
    path = make_package({"SystemStructure.ssd": text, "p.ssv": ssv}, fmus=["Gain"])
    with pytest.raises(SystemStructureError, match=r"p.ssv:1: DOCTYPE declarations are not "
                                                   r"allowed"):
        load(path)


def test_component_source_escaping_the_package(make_package):
    text = w.ssd(w.system("root", [w.component("g", "../Gain.fmu")]))
    line = w.line_of(text, "<ssd:Component")
    path = make_package({"SystemStructure.ssd": text}, ssp=False)
    (path.parent / "Gain.fmu").write_bytes(b"not read")
    with pytest.raises(SystemStructureError, match=rf"SystemStructure.ssd:{line} <Component>: "
                                                   r"component g: source '../Gain.fmu' "
                                                   r"escapes the package"):
        load(path)


def test_component_source_on_the_network(make_package):
    text = w.ssd(w.system("root", [w.component("g", "https://example.com/Gain.fmu")]))
    with pytest.raises(SystemStructureError, match=r"component g: source "
                                                   r"'https://example.com/Gain.fmu' is a "
                                                   r"network URI"):
        load(make_package({"SystemStructure.ssd": text}))


def test_parameter_source_escaping_the_package(make_package):
    text = w.ssd(w.system("root", [w.component("g", "resources/Gain.fmu")],
                          params=w.bindings(w.binding(source="../../etc/p.ssv"))))
    with pytest.raises(SystemStructureError, match=r"<ParameterBinding>: source "
                                                   r"'../../etc/p.ssv' escapes the package"):
        load(make_package({"SystemStructure.ssd": text}, fmus=["Gain"]))
