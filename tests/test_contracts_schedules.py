"""Weight schedules and the presets' weights over a run."""

import pytest

from cgx.errors import CgxError
from cgx.contracts import schedules
from cgx.rl import methods


def test_constant():
    spec = {"kind": "constant", "value": 0.75}
    assert [schedules.value(spec, u) for u in (0, 10, 1e9)] == [0.75, 0.75, 0.75]


def test_linear_window_in_updates_at_and_around_the_ends():
    spec = {"kind": "linear", "from": 0.1, "to": 0.01, "start": 5000, "end": 10000, "unit": "updates"}
    v = lambda u: schedules.value(spec, u)  # noqa: E731
    assert v(0) == 0.1 and v(4999) == 0.1 and v(5000) == 0.1
    assert v(5001) == pytest.approx(0.1 - 0.09 / 5000)
    assert v(7500) == pytest.approx(0.055)
    assert v(9999) == pytest.approx(0.01 + 0.09 / 5000)
    assert v(10000) == pytest.approx(0.01) and v(10001) == 0.01 and v(10**6) == 0.01


def test_linear_window_as_fractions_scales_with_the_run():
    spec = {"kind": "linear", "from": 0.15, "to": 0.24, "start": 1 / 3, "end": 2 / 3, "unit": "fraction"}
    # The paper's run: 15k updates -> exactly 5k..10k.
    assert schedules.window_in_updates(spec, 15000) == (5000.0, 10000.0)
    assert schedules.value(spec, 5000, 15000) == pytest.approx(0.15)
    assert schedules.value(spec, 10000, 15000) == pytest.approx(0.24)
    # A 600-update run: 200..400.
    assert schedules.value(spec, 199, 600) == 0.15
    assert schedules.value(spec, 300, 600) == pytest.approx(0.195)
    assert schedules.value(spec, 400, 600) == pytest.approx(0.24)
    with pytest.raises(CgxError, match="total updates"):
        schedules.value(spec, 10)


def test_zero_length_window_is_a_step():
    assert schedules.linear_window(1.0, 0.0, 5, 5, 4) == 1.0
    assert schedules.linear_window(1.0, 0.0, 5, 5, 5) == 0.0


@pytest.mark.parametrize("spec,match", [
    ({"kind": "cosine"}, "kind"),
    ({"kind": "constant"}, "value"),
    ({"kind": "constant", "value": 1, "extra": 2}, "unknown key"),
    ({"kind": "linear", "from": 1, "to": 0, "start": 10, "end": 5}, "window"),
    ({"kind": "linear", "from": 1, "to": 0, "start": 0.1, "end": 1.5, "unit": "fraction"}, "at most 1"),
    ({"kind": "linear", "from": 1, "to": 0, "start": 1, "end": 2, "unit": "epochs"}, "unit"),
    ("0.5", "mapping"),
])
def test_validate_rejects_bad_specs(spec, match):
    with pytest.raises(CgxError, match=match):
        schedules.validate(spec, "algorithm.group_schedules.exploration")


def test_preset_weights_over_a_run():
    total = 600
    assert methods.group_weights("mc+ws", 0, total) == [0.75, 0.10, 0.15]
    assert methods.group_weights("mc+ws", 200, total) == pytest.approx([0.75, 0.10, 0.15])
    assert methods.group_weights("mc+ws", 300, total) == pytest.approx([0.75, 0.055, 0.195])
    assert methods.group_weights("mc+ws", 400, total) == pytest.approx([0.75, 0.01, 0.24])
    assert methods.group_weights("mc+ws", 599, total) == pytest.approx([0.75, 0.01, 0.24])
    assert methods.group_weights("ppo+ws", 300, total) == methods.group_weights("mc+ws", 300, total)
    for u in (0, 300, 599):
        assert methods.group_weights("mc", u, total) == [0.75, 0.10, 0.15]
        assert methods.group_weights("ppo", u, total) == [0.75, 0.10, 0.15]
    assert methods.group_weights("mc+ws-noexp", 300, total) == pytest.approx([0.75, 0.0, 0.195])
    with pytest.raises(CgxError, match="unknown method"):
        methods.group_weights("sac", 0, total)
