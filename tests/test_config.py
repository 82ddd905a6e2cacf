"""Config loading: the shipped file is valid, and every kind of bad input is one clear line, exit 2."""

from pathlib import Path

import pytest
from typer.testing import CliRunner

from cgx.cli import app
from cgx.config import ConfigError, apply_overrides, load_config, parse_override, read_yaml

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "experiments.yaml"


def test_shipped_config_is_valid_and_holds_paper_numbers():
    cfg = load_config(SHIPPED)
    r = cfg.assets.sets.chairs_procedural.ranges
    assert r.height == (0.70, 1.10) and r.seat_height == (0.35, 0.55) and r.leg_section == (0.03, 0.06)
    assert cfg.assets.sets.chairs_procedural.count == 100 and cfg.assets.sets.chairs_ikea_style.count == 15
    assert cfg.assets.contacts.count == 25
    assert set(cfg.profiles) >= {"paper", "cpu", "smoke"}
    assert cfg.profiles["paper"].num_envs == 4096 and cfg.profiles["paper"].network == "lstm"
    assert cfg.weights.initial == {"task": 0.75, "exploration": 0.10, "regularisation": 0.15}
    assert cfg.weights.final == {"task": 0.75, "exploration": 0.01, "regularisation": 0.24}


def _write(tmp_path, text):
    p = tmp_path / "exp.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text, key, fragment",
    [
        ("profiles: {cpu: {}}\nbogus: 1\n", "bogus", "unknown key"),
        ("profiles: {cpu: {num_envs: many}}\n", "profiles.cpu.num_envs", "integer"),
        ("profiles: {cpu: {num_envs: 0}}\n", "profiles.cpu.num_envs", "at least 1"),
        ("profiles: {cpu: {network: gru}}\n", "profiles.cpu.network", "one of"),
        ("profiles: {cpu: {}}\nprofile: gpu\n", "profile", "no such profile"),
        ("profiles: {cpu: {}}\nassets: {sets: {boxes: {mass: [4, 2]}}}\n", "assets.sets.boxes.mass", "lower bound"),
        ("profiles: {cpu: {}}\ntasks: {t: {sets: [sofas]}}\n", "tasks.t.sets[0]", "no such asset set"),
        ("profiles: {cpu: {}}\nweights: {initial: {explore: 0.5}}\n", "weights.initial.explore", "not a reward group"),
        ("profiles: {cpu: {}}\nweights: {final: {task: -1}}\n", "weights.final.task", ">= 0"),
        ("profiles: {cpu: {}}\nweights: {window: [0.5, 1.5]}\n", "weights.window", "fractions"),
        ("profiles: {cpu: {}}\nablations: {a: {method: []}}\n", "ablations.a.method", "non-empty list"),
        ("profiles: {cpu: {std_range: [0.3, 0.1]}}\n", "profiles.cpu.std_range", "0 < min <= max"),
        ("profiles: {cpu: {std_range: [0.1]}}\n", "profiles.cpu.std_range", "[min, max]"),
        ("profiles: {cpu: {std_range: [0.1, 0.2], std_schedule: {kind: constant, value: 0.1}}}\n",
         "profiles.cpu.std_schedule", "leave std_range unset"),
        ("profiles: {cpu: {std_schedule: {kind: linear, from: 0.2, to: 0, start: 0, end: 1}}}\n",
         "profiles.cpu.std_schedule", "positive"),
        ("profiles: {cpu: {std_schedule: {kind: cosine}}}\n", "profiles.cpu.std_schedule", "must be one of"),
        ("profiles: {cpu: {obs_history: 0}}\n", "profiles.cpu.obs_history", "at least 1"),
    ],
)
def test_bad_values_name_file_key_and_value(tmp_path, text, key, fragment):
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(p)
    msg = str(info.value)
    assert msg.startswith(str(p)) and f"{key} = " in msg and fragment in msg
    assert "\n" not in msg


def test_malformed_yaml_names_line(tmp_path):
    p = _write(tmp_path, "profiles: {cpu: [\n")
    with pytest.raises(ConfigError, match="malformed YAML at line"):
        load_config(p)


def test_overrides_are_validated_like_the_file():
    cfg = load_config(SHIPPED, ["profiles.cpu.updates=7", "seeds=2"])
    assert cfg.profiles["cpu"].updates == 7 and cfg.seeds == 2
    with pytest.raises(ConfigError, match="profiles.cpu.updates = 'x'"):
        load_config(SHIPPED, ["profiles.cpu.updates=x"])
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        parse_override("novalue")
    raw = apply_overrides({"a": {"b": 1}}, {"a.c": [1, 2]})
    assert raw == {"a": {"b": 1, "c": [1, 2]}}
    assert read_yaml(SHIPPED)["seeds"] == 5  # the original is untouched


def test_cli_config_errors_exit_2_with_one_line(tmp_path):
    runner = CliRunner()
    p = _write(tmp_path, "profiles: {cpu: {}}\nbogus: 1\n")
    res = runner.invoke(app, ["--config", str(p), "config"])
    assert res.exit_code == 2
    assert "bogus" in res.output and "unknown key" in res.output
    # brackets in a message are text, not rich markup
    bad = runner.invoke(app, ["--config", str(SHIPPED), "--set", "profiles.cpu.std_range=[0.3,0.1]", "config"])
    assert bad.exit_code == 2 and "must be [min, max]" in bad.output
    ok = runner.invoke(app, ["--config", str(SHIPPED), "--set", "seeds=3", "config", "--json"])
    assert ok.exit_code == 0 and '"seeds": 3' in ok.output
