"""Several runs in one process: a Python FMU's modules outlive its instance.

pythonfmu FMUs import their modules from their ``resources`` folder into the host
interpreter, and a later instance of the same FMU reuses them. Deleting the folder between
runs made the second run crash the process (segmentation fault in ``fmi2Instantiate``), so
the orchestrator extracts each distinct FMU once per process. Run in a subprocess, so that
a crash fails this test instead of killing the test session, and so that every FMU runs the
code bundled in it (the test process itself has imported the repository's ``robotics``).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import sys
    from orchestrator.run import run
    assert "robotics" not in sys.modules  # the FMUs run their own bundled code
    for ssd in ["position_fref0.ssd", "position_fref0.ssd", "direct_force_fref0.ssd",
                "impedance_fref0.ssd", "admittance_fref0_pulse.ssd"]:
        r = run(sys.argv[1], ssd=ssd, stop_time=0.05, record=["contact.F_contact[3]"])
        print(ssd, len(r), flush=True)
    from orchestrator.process import exit_process  # past pythonfmu's exit-time bug
    exit_process(0)
""")


def test_five_runs_of_four_systems_in_one_process(ssp_package):
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(ssp_package)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr[-3000:]}"
    assert proc.stdout.split() == ["position_fref0.ssd", "51", "position_fref0.ssd", "51",
                                   "direct_force_fref0.ssd", "51", "impedance_fref0.ssd", "51",
                                   "admittance_fref0_pulse.ssd", "51"]
