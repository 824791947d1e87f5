"""A fixed set of mutated packages (``fuzz.py``): each loads and runs, or fails with an
SspError and a message; none raises another exception, crashes, hangs or leaves an FMU
instance unfreed. ``python tests/orchestrator/fuzz.py --cases N`` runs a longer campaign."""

from __future__ import annotations

import shutil

import fuzz

#: Cases of the fixed set, about 0.1 s each. Campaigns of 20 300 cases in all (the fuzzer
#: and the orchestrator growing between them) found no bug.
CASES = 150


def test_mutated_packages_end_in_a_result_or_an_ssp_error(tmp_path, test_fmus, c_fmu):
    for name in fuzz.SEED_FMUS:
        (tmp_path / "py").mkdir(exist_ok=True)
        shutil.copy(test_fmus[name], tmp_path / "py" / f"{name}.fmu")
    (tmp_path / "c").mkdir()
    shutil.copy(c_fmu, tmp_path / "c" / "CCounter.fmu")
    outcomes = fuzz.campaign(0, CASES, timeout=60.0, seed_dir=tmp_path)
    assert len(outcomes) == CASES
    bugs = [o for o in outcomes if o["verdict"] == "BUG"]
    assert not bugs, "\n".join(
        f"case {o['case']}: {o['why']}; {o['mutations']}\n{o.get('message', '')}"
        for o in bugs)
    verdicts = {o["verdict"] for o in outcomes}
    # The seed runs and most mutations break it: both ends are reached.
    assert verdicts == {"ok", "error"}


def test_the_seed_package_runs(tmp_path, test_fmus, c_fmu):
    import numpy as np
    import sspwriter as w

    from orchestrator.run import run

    files = fuzz.seed_files(test_fmus, c_fmu)
    result = run(w.write_ssp(tmp_path / "seed.ssp", files), stop_time=fuzz.STOP)
    # c.u = 0.5 src.y + 0.1 (LinearTransformation); k = 3 through c.ssv and c.ssm;
    # n0 = 4 likewise; Gain k = 2 in the subsystem.
    np.testing.assert_allclose(result["c.y"][0], 3.0 * (0.5 * 0.5 + 0.1), rtol=1e-15)
    np.testing.assert_array_equal(result["c.count"], [4, 5, 6, 7])
    np.testing.assert_allclose(result["sub.g.y"][0], 2.0 * result["c.y"][0], rtol=1e-15)
    # t.i_out = i_in + offset 3, i_in the count of the step before, 4 mapped to 40 (at
    # t = 0, t's input holds the count read in initialization mode, CCounter's start 0).
    np.testing.assert_array_equal(result["t.i_out"], [3, 43, 8, 9])
