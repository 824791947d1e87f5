"""The wires of every shipped SSD against the signal flow of the study, written out by hand
here (not from ``scenarios.wiring``, which the SSD writer, the monolithic reference and the
libcosim comparison all share: a wrong wire there would be wrong on every side).

Signal flow (one control period): the trajectory drives the IRB 6 (``q6_ref``) and gives
the controller the IRB 2000's nominal joints (``q_nom``, ``qd_nom``); the controller's
``q_ref``, ``qd_ref`` drive the IRB 2000, whose measured joints ``q`` it reads back; both
robots' TCP poses feed the beam contact, whose JR3 reading ``F_sensor`` the controller
reads; the F_ref source feeds the controller, the disturbance source the contact. Without
a controller (position control) the nominal joints drive the IRB 2000 directly.
"""

from __future__ import annotations

import zipfile

import pytest
from lxml import etree

from scenarios import experiments as ex

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"


def _wires(start: str, out: str, end: str, inp: str, n: int) -> set[tuple[str, str]]:
    return {(f"{start}.{out}[{i}]", f"{end}.{inp}[{i}]") for i in range(1, n + 1)}


def _common() -> set[tuple[str, str]]:
    return (_wires("trajectory", "q6_ref", "irb6", "q_ref", 5)
            | _wires("irb6", "p", "contact", "p6", 3)
            | _wires("irb6", "quat", "contact", "quat6", 4)
            | _wires("irb2000", "p", "contact", "p2000", 3)
            | _wires("irb2000", "quat", "contact", "quat2000", 4)
            | _wires("disturbance", "y", "contact", "F_dist", 6))


FORCE_CONTROL = (_common()
                 | _wires("trajectory", "q_nom", "controller", "q_nom", 6)
                 | _wires("trajectory", "qd_nom", "controller", "qd_nom", 6)
                 | _wires("controller", "q_ref", "irb2000", "q_ref", 6)
                 | _wires("controller", "qd_ref", "irb2000", "qd_ref", 6)
                 | _wires("irb2000", "q", "controller", "q", 6)
                 | _wires("contact", "F_sensor", "controller", "F_sensor", 6)
                 | _wires("fref", "y", "controller", "F_ref", 6))
POSITION = (_common()
            | _wires("trajectory", "q_nom", "irb2000", "q_ref", 6)
            | _wires("trajectory", "qd_nom", "irb2000", "qd_ref", 6))
CONTROLLER_FMU = {"direct_force": "DirectForce", "impedance": "Impedance",
                  "admittance": "Admittance"}


def _read(ssp, name: str) -> tuple[dict[str, str], set[tuple[str, str]]]:
    with zipfile.ZipFile(ssp) as archive:
        root = etree.fromstring(archive.read(name))
    system = root.find(f"{{{SSD_NS}}}System")
    sources = {c.get("name"): c.get("source")
               for c in system.iter(f"{{{SSD_NS}}}Component")}
    wires = [(f"{c.get('startElement')}.{c.get('startConnector')}",
              f"{c.get('endElement')}.{c.get('endConnector')}")
             for c in system.iter(f"{{{SSD_NS}}}Connection")]
    assert len(wires) == len(set(wires)), f"{name}: a connection is given twice"
    return sources, set(wires)


@pytest.mark.parametrize("exp", ex.all_experiments(), ids=lambda e: e.name)
def test_every_ssd_wires_the_signal_flow_of_the_study(ssp_package, exp):
    sources, wires = _read(ssp_package, exp.ssd)
    expected = POSITION if exp.scheme == "position" else FORCE_CONTROL
    assert wires - expected == set(), "wires the signal flow does not have"
    assert expected - wires == set(), "wires of the signal flow missing"
    assert len(wires) == (37 if exp.scheme == "position" else 67)
    models = {"trajectory": "Trajectory", "irb6": "IRB6", "irb2000": "IRB2000",
              "contact": "BeamContact", "disturbance": "Signals"}
    if exp.scheme != "position":
        models |= {"controller": CONTROLLER_FMU[exp.scheme], "fref": "Signals"}
    assert sources == {name: f"resources/{model}.fmu" for name, model in models.items()}
