"""The thesis-style plot of a run (scenarios.plots), inspected as a matplotlib figure."""

from __future__ import annotations

import numpy as np

from scenarios import plots

T = np.arange(0.0, 1.0 + 5e-4, 1e-3)


def _result(F: np.ndarray, ref: np.ndarray) -> np.ndarray:
    cols = {"time": T}
    cols.update({f"contact.F_contact[{i + 1}]": F[:, i] for i in range(6)})
    cols.update({f"contact.dX[{i + 1}]": np.zeros(len(T)) for i in range(6)})
    cols.update({f"fref.y[{i + 1}]": ref[:, i] for i in range(6)})
    data = np.column_stack(list(cols.values()))
    return np.ascontiguousarray(data).view([(n, float) for n in cols]).reshape(len(T))


def _figure(monkeypatch, tmp_path, *args, **kwargs):
    kept = []
    monkeypatch.setattr(plots.plt, "close", kept.append)
    path = plots.plot_run(*args, path=tmp_path / "p.png", **kwargs)
    assert path.stat().st_size > 0
    return kept[0]


def test_the_response_panels_show_the_run_minus_its_twin_against_f_ref(monkeypatch, tmp_path):
    motion = 20.0 * np.sin(2 * np.pi * T)[:, None] * np.ones(6)
    ref = np.where(T[:, None] >= 0.5, [1.0, 2.0, 3.0, 0.2, 0.1, 0.05], 0.0)
    response = ref * (1.0 - np.exp(-np.maximum(T - 0.5, 0.0) / 0.05))[:, None]
    run = _result(motion + response, ref)
    twin = _result(motion, np.zeros((len(T), 6)))
    fig = _figure(monkeypatch, tmp_path, run, "x", ref_twin=twin)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "contact force [N]", "contact torque [N.m]", "response to F_ref [N]",
        "response to F_ref [N.m]", "beam end - gripper, TCP frame [mm]"]
    drawn = {line.get_label(): line.get_ydata() for line in fig.axes[2].get_lines()}
    np.testing.assert_allclose(drawn["Fz"], response[:, 2], atol=1e-12)
    np.testing.assert_array_equal(drawn["Fz ref"], ref[:, 2])
    assert "response to F_ref" in fig._suptitle.get_text()


def test_without_a_twin_the_plot_has_the_three_panels_of_the_thesis(monkeypatch, tmp_path):
    run = _result(np.zeros((len(T), 6)), np.zeros((len(T), 6)))
    fig = _figure(monkeypatch, tmp_path, run, "x", pulse=(0.25, 0.05))
    assert len(fig.axes) == 3
    assert not [line for line in fig.axes[0].get_lines() if "ref" in line.get_label()]


def test_a_long_title_wraps_inside_the_figure(monkeypatch, tmp_path):
    """The longest experiment title (with F_ref, the pulse and the figure number) and a
    line of changes stay inside the figure: they were cut at both edges."""
    title = ("direct_force_fref_const_pulse: Direct force control, F_ref = (1, 2, 3) N, "
             "(0.2, 0.1, 0.05) N.m, 10 N pulse on Fz at 2.5 s (thesis Fig. 5.16)\n"
             "changed: step 0.002 s, my_gains.ssv, controller.Kc[1]=0.001, "
             "controller.Kc[2]=0.001, contact.K[1]=8000, trajectory my_path.csv")
    run = _result(np.zeros((len(T), 6)), np.zeros((len(T), 6)))
    fig = _figure(monkeypatch, tmp_path, run, title)
    text = fig._suptitle
    box = text.get_window_extent(renderer=fig.canvas.get_renderer())
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width, (box, fig.bbox)
    lines = text.get_text().split("\n")
    assert max(map(len, lines)) <= plots.TITLE_WIDTH
    assert " ".join(lines).replace("  ", " ").startswith(title.split("\n")[0][:60])
    assert "Fig.\u00a05.16)" in lines[1]  # not broken between "Fig." and its number


def test_dollar_signs_in_a_title_are_text(monkeypatch, tmp_path):
    """A parameter-set name with two "$" would start matplotlib's math text (and a bad
    formula raised while the plot was drawn): they stay characters."""
    run = _result(np.zeros((len(T), 6)), np.zeros((len(T), 6)))
    fig = _figure(monkeypatch, tmp_path, run, "x\nchanged: weird/g$\\frac$.ssv")
    assert "g\\$\\frac\\$.ssv" in fig._suptitle.get_text()
