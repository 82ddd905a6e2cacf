"""Figure layout: what a reader sees is not clipped or overlapped (measured on the drawn figure)."""

import pandas as pd
import pytest

from cgx.report import figures

OUTCOMES = ["success", "missed_contact", "tipover", "timeout", "collision"]


def _rates(labels):
    rows = [{"task": "chair_transport", "label": lab, "outcome": o, "mean": 0.2, "std": 0.05}
            for lab in labels for o in OUTCOMES]
    return pd.DataFrame(rows)


@pytest.mark.parametrize("labels", [
    ["PPO", "MC"],  # short labels, upright
    [f"{m} [chair-sharp-contact]" for m in ("PPO", "MC", "MC+WS", "MC+WS (no exp.)")],  # one panel, rotated
])
def test_fig5_legend_fits_and_ylabel_clears_the_ticks(labels):
    fig = figures.fig5(_rates(labels), OUTCOMES, {"chair_transport": "profile cpu · 1 seed"})
    renderer = fig.canvas.get_renderer()
    fig.canvas.draw()
    width_px = fig.get_figwidth() * fig.dpi
    legend = fig.legends[0].get_window_extent(renderer)
    assert legend.x0 >= 0 and legend.x1 <= width_px  # the legend row is not cut at the edges
    ax = fig.axes[0]
    ylabel = ax.yaxis.label.get_window_extent(renderer)
    ticks = [t.get_window_extent(renderer) for t in ax.get_yticklabels() if t.get_text()]
    assert ticks and ylabel.x1 <= min(t.x0 for t in ticks)  # the y label is left of its tick labels


def test_fig5_draws_no_error_bar_for_a_one_seed_method():
    rates = _rates(["PPO", "MC"])
    rates.loc[rates["label"] == "MC", "std"] = float("nan")  # one seed: std undefined
    fig = figures.fig5(rates, OUTCOMES, {"chair_transport": "profile cpu · 1-3 seeds"})
    fig.canvas.draw()
    drawn = [seg for c in fig.axes[0].containers if getattr(c, "errorbar", None) is not None
             for seg in c.errorbar.lines[2][0].get_segments() if len(seg)]
    assert len(drawn) == len(OUTCOMES)  # PPO's five bars, none of MC's


def test_method_colours_are_one_per_method_and_never_an_outcome_colour():
    from cgx.report.names import METHOD_COLOURS, OUTCOME_COLOURS, _EXTRA_COLOURS, method_colour

    outcome = {c.upper() for c in OUTCOME_COLOURS.values()}
    assert not outcome & {c.upper() for c in (*METHOD_COLOURS.values(), *_EXTRA_COLOURS)}
    assert len(set(METHOD_COLOURS.values())) == len(METHOD_COLOURS)
    for m in METHOD_COLOURS:  # a variant keeps its method's colour
        assert method_colour(m, "", 0) == method_colour(m, "some-ablation", 3) == METHOD_COLOURS[m]
    assert method_colour("my-method", "", 0) != method_colour("my-method", "", 1)


def _curve_rows(groups):
    return pd.DataFrame([{"task": "chair_transport", "label": lab, "method": m, "variant": v, "metric": "success_rate",
                          "x": float(x), "mean": 0.1 * x, "std": 0.01} for lab, m, v in groups for x in range(3)])


def test_curves_give_one_methods_variants_a_colour_each_and_methods_their_own():
    sweep = figures.curves(_curve_rows([("MC+WS [5]", "mc+ws", "c5"), ("MC+WS [25]", "mc+ws", "c25")]),
                           ["success_rate"], "update", {})
    colours = [line.get_color() for line in sweep.axes[0].get_lines()]
    assert len(colours) == 2 and colours[0] != colours[1]
    both = figures.curves(_curve_rows([("PPO", "ppo", ""), ("MC+WS", "mc+ws", "")]), ["success_rate"], "update", {})
    assert [line.get_color() for line in both.axes[0].get_lines()] == [figures.method_colour("ppo"),
                                                                       figures.method_colour("mc+ws")]
