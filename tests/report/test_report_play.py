"""`cgx play`: video frame counts, offscreen GL detection, and the TorchScript/ONNX export round trip."""

import contextlib
import copy
import io
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from cgx.cli import app
from cgx.errors import CgxError
from cgx.sim import render

runner = CliRunner()


def _policy_on_toy(network: str):
    import torch
    from rsl_rl.runners import OnPolicyRunner

    from cgx.config import default_config
    from cgx.rl.methods import build_train_cfg
    from cgx.sim.tasks.toy_push import make_env

    torch.manual_seed(0)
    cfg = default_config()
    prof = copy.deepcopy(cfg.profiles["smoke"])
    prof.network, prof.rnn_hidden_dim = network, 16
    env = make_env(cfg, num_envs=1, seed=0)
    with contextlib.redirect_stdout(io.StringIO()):
        r = OnPolicyRunner(env, build_train_cfg("mc+ws", prof), log_dir=None, device="cpu")
    policy = r.alg.get_policy()
    obs = env.get_observations()
    seq = []
    for _ in range(30):  # a non-trivial observation normaliser and a varied observation sequence
        seq.append(obs.clone())
        policy.update_normalization(obs)
        obs, *_ = env.step(torch.randn(1, env.num_actions) * 2)
    policy.eval()
    return policy, seq


@pytest.mark.parametrize("network", ["mlp", "lstm"])
def test_export_round_trip(tmp_path, network):
    import torch

    from cgx.play.export import export_policy, roundtrip_error

    torch.set_num_threads(1)
    policy, seq = _policy_on_toy(network)
    paths = export_policy(policy, tmp_path)
    assert paths["torchscript"].exists() and paths["onnx"].exists()
    assert not list(tmp_path.glob("*.data"))  # ONNX weights inside the one file
    meta = json.loads(paths["meta"].read_text())
    assert meta["recurrent"] == (network == "lstm") and meta["obs_groups"] == ["policy"]
    assert meta["obs_history"] == 1 and "obs_layout" not in meta
    err = roundtrip_error(policy, paths, seq)
    assert err["torchscript"] < 1e-5 and err["onnx"] < 1e-5
    # the check can fail: a different policy's export does not match
    other, _ = _policy_on_toy(network)
    with torch.no_grad():
        for p in other.parameters():
            p.add_(0.5)
    assert max(roundtrip_error(other, paths, seq).values()) > 1e-3


def test_gif_writer_keeps_every_frame(tmp_path):
    from PIL import Image

    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (24, 32, 3), dtype=np.uint8) for _ in range(7)]
    path = render.write_video(frames, tmp_path / "v.gif", fps=10)
    assert Image.open(path).n_frames == 7
    assert render.expected_frames(40, 2) == 20 and render.expected_frames(41, 2) == 21


def test_video_name_checks(tmp_path):
    with pytest.raises(CgxError, match=".gif or .mp4"):
        render.check_video_path(tmp_path / "v.avi")
    if render._ffmpeg() is None:
        with pytest.raises(CgxError, match="ffmpeg"):
            render.check_video_path(tmp_path / "v.mp4")


def test_play_cli_errors(tmp_path):
    r = runner.invoke(app, ["play", "3", "--db", str(tmp_path / "none.sqlite"), "--export", str(tmp_path / "e")])
    assert r.exit_code == 2 and "no results store" in r.stderr
    r = runner.invoke(app, ["play", "3", "--db", str(tmp_path / "none.sqlite")])
    assert r.exit_code == 2 and "nothing to do" in r.stderr
    r = runner.invoke(app, ["play", "3", "--video", str(tmp_path / "v.avi")])
    assert r.exit_code == 2 and ".gif or .mp4" in r.stderr
    r = runner.invoke(app, ["play", "not-a-run", "--db", str(tmp_path / "x"), "--export", str(tmp_path / "e")])
    assert r.exit_code == 2 and "run id" in r.stderr


def _gl_backend():
    for b in ([os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else render.GL_BACKENDS):
        if render.probe_gl(b):
            return b
    return None


# A fresh process: MuJoCo picks its GL backend when it is imported.
PLAY_SCRIPT = textwrap.dedent("""
    import contextlib, io, json, sys
    from pathlib import Path
    from cgx.sim import render
    backend = render.select_gl_backend()
    from cgx.play import playback
    import torch
    from rsl_rl.runners import OnPolicyRunner
    from cgx.assets.library import build_sets
    from cgx.config import apply_overrides, default_config, from_raw, read_yaml
    from cgx.rl.methods import build_train_cfg
    from cgx.sim.tasks import make_env
    torch.set_num_threads(1)
    out = Path(sys.argv[1])
    base = default_config()
    cfg = from_raw(apply_overrides(read_yaml(base.source), {"assets.sets.boxes.count": 1}), base.source)
    build_sets(cfg.assets, out / "assets", only=["boxes"], progress=False)
    env = make_env("box_push", cfg, 1, 0, assets_root=out / "assets", episode_length_s=0.2)
    with contextlib.redirect_stdout(io.StringIO()):
        r = OnPolicyRunner(env, build_train_cfg("mc+ws", cfg.profiles["smoke"]), log_dir=None, device="cpu")
    policy = r.alg.get_policy().eval()
    s = playback.play(env, policy, video=out / "v.gif", episodes=2, fps=25, width=160, height=120)
    s["backend"] = backend
    print(json.dumps(s, default=str))
""")


def test_play_renders_the_expected_frames(tmp_path):
    backend = _gl_backend()
    if backend is None:
        pytest.skip(render.GL_HELP)
    env = dict(os.environ, MUJOCO_GL=backend, OMP_NUM_THREADS="1")
    res = subprocess.run([sys.executable, "-c", PLAY_SCRIPT, str(tmp_path)], env=env, capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    s = json.loads(res.stdout.strip().splitlines()[-1])
    from PIL import Image

    gif = Image.open(tmp_path / "v.gif")
    assert s["frame_every"] == 2  # 50 Hz control, 25 fps
    assert sum(e["steps"] for e in s["episodes"]) == s["steps"] and len(s["episodes"]) == 2
    assert gif.n_frames == s["frames"] == render.expected_frames(s["steps"], 2)
    if all(e["outcome"] in ("missed_contact", "timeout", "success") for e in s["episodes"]):
        assert s["steps"] == 20  # two 0.2 s episodes at 50 Hz, ended by the time limit
    gif.seek(3)
    frame = np.asarray(gif.convert("RGB"), dtype=float)
    assert frame.shape == (120, 160, 3) and frame.var() > 10  # a rendered scene, not a blank


@pytest.mark.slow
def test_play_cli_end_to_end(tmp_path):
    """`cgx run` (smoke) then `cgx play RUN --video --export`, each in its own process."""
    backend = _gl_backend()
    env = dict(os.environ, OMP_NUM_THREADS="1")
    sets = ["--set", f"assets.out={tmp_path / 'assets'}", "--set", "assets.sets.boxes.count=1"]
    subprocess.run([sys.executable, "-m", "cgx", *sets, "assets", "build", "--only", "boxes"], check=True, env=env,
                   cwd=tmp_path, capture_output=True)
    res = subprocess.run([sys.executable, "-m", "cgx", *sets, "run", "--task", "box_push", "--method", "ppo",
                          "--seeds", "1", "--profile", "smoke", "--db", str(tmp_path / "r.sqlite"),
                          "--runs-dir", str(tmp_path / "runs")], env=env, cwd=tmp_path, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    args = [sys.executable, "-m", "cgx", "play", "1", "--db", str(tmp_path / "r.sqlite"), "--episode-length", "0.4",
            "--export", str(tmp_path / "exp")]
    if backend:
        args += ["--video", str(tmp_path / "v.gif"), "--width", "160", "--height", "120"]
        env["MUJOCO_GL"] = backend
    res = subprocess.run(args, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (tmp_path / "exp" / "policy.onnx").exists() and "max |action diff|" in res.stdout
    if backend:
        from PIL import Image

        assert Image.open(tmp_path / "v.gif").n_frames == 10  # one 0.4 s episode: 20 steps, every 2nd
    # a run folder works as RUN too
    run_dir = tmp_path / "runs" / "box_push" / "ppo" / "seed0"
    res = subprocess.run([sys.executable, "-m", "cgx", "play", str(run_dir), "--episode-length", "0.4",
                          "--export", str(tmp_path / "exp2")], env=env, cwd=tmp_path, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (tmp_path / "exp2" / "policy.pt").exists()
    # the benchmark of a trained policy's physics starts from the episodes the checkpoint carries
    bench = Path(__file__).resolve().parents[2] / "benchmarks" / "policy_physics.py"
    for extra in (["--threads", "1", "--steps", "2", "--warmup", "0"], ["--stages"], ["--options"]):
        res = subprocess.run([sys.executable, str(bench), str(run_dir), *extra], env=env, cwd=tmp_path,
                             capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr[-3000:]
        assert ("samples/s" in res.stdout) if extra[0] == "--threads" else (" us" in res.stdout)


def test_no_gl_backend_is_one_clear_line(tmp_path, monkeypatch):
    monkeypatch.setattr(render, "probe_gl", lambda backend, timeout=60.0: False)
    for value in ("", "egl"):
        monkeypatch.setenv("MUJOCO_GL", value)
        with pytest.raises(CgxError, match="libosmesa6"):
            render.select_gl_backend()
    r = runner.invoke(app, ["play", "1", "--db", str(tmp_path / "r.sqlite"), "--video", str(tmp_path / "v.gif")])
    assert r.exit_code == 2 and "OpenGL" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_mp4_writer_frame_count(tmp_path):
    if render._ffmpeg() is None or __import__("shutil").which("ffprobe") is None:
        pytest.skip("MP4 needs ffmpeg (apt-get install ffmpeg); ffprobe counts the frames")
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (25, 33, 3), dtype=np.uint8) for _ in range(9)]  # odd sizes: cropped to even
    path = render.write_video(frames, tmp_path / "v.mp4", fps=10)
    res = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                          "stream=nb_read_frames,width,height", "-of", "json", str(path)], capture_output=True, text=True)
    stream = json.loads(res.stdout)["streams"][0]
    assert int(stream["nb_read_frames"]) == 9 and (stream["width"], stream["height"]) == (32, 24)
