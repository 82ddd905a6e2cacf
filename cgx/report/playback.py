"""``cgx play``: roll out a trained checkpoint, render it offscreen to a video, export the policy.

Offscreen rendering on a headless machine needs an OpenGL backend, chosen by MuJoCo from the
``MUJOCO_GL`` environment variable *when mujoco is imported*:

- ``MUJOCO_GL=egl``: EGL; hardware with a GPU driver, or Mesa's software renderer on a CPU-only
  machine (Debian/Ubuntu: ``apt-get install libegl1 libegl-mesa0``);
- ``MUJOCO_GL=osmesa``: Mesa's off-screen software renderer (``apt-get install libosmesa6``).

Without ``MUJOCO_GL`` set, :func:`select_gl_backend` probes egl then osmesa in a child process (a
failing backend can abort the process that tries it) and sets the first that renders; if none
does, the user gets one line naming the packages, not a crash.

Videos: ``.gif`` is written with Pillow (always available); ``.mp4`` (H.264) needs an ``ffmpeg``
executable on PATH (``apt-get install ffmpeg``) or the ``imageio-ffmpeg`` package. Every frame
carries a thin progress bar at its bottom edge (time within the episode), which also keeps
consecutive GIF frames distinct (GIF writers merge identical ones), so a video of S control steps
rendered every k steps has exactly ceil(S / k) frames.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from cgx.contracts import OUTCOMES
from cgx.errors import CgxError

GL_BACKENDS = ("egl", "osmesa")
GL_HELP = ("no OpenGL backend for offscreen rendering: install EGL (apt-get install libegl1 libegl-mesa0) "
           "or OSMesa (apt-get install libosmesa6) and set MUJOCO_GL=egl or MUJOCO_GL=osmesa")

_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><light pos="0 0 2"/><geom type="sphere" size=".1"/></worldbody></mujoco>')
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
r = mujoco.Renderer(m, 16, 16)
r.update_scene(d)
assert r.render().std() > 0
print("ok")
"""


def probe_gl(backend: str, timeout: float = 60.0) -> bool:
    """Whether MuJoCo renders offscreen with ``MUJOCO_GL=backend`` (tried in a child process)."""
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend == "osmesa":
        env.setdefault("PYOPENGL_PLATFORM", "osmesa")
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=timeout)
    except (subprocess.TimeoutExpired, OSError):
        return False
    return res.returncode == 0 and "ok" in res.stdout


def select_gl_backend() -> str:
    """Set ``MUJOCO_GL`` to a working backend (the user's choice if set) and return it.

    Must run before mujoco is imported in this process; raises CgxError with the packages to
    install when no backend works.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if "mujoco" in sys.modules:
        # Too late to choose: mujoco read MUJOCO_GL at import. Check the one it has.
        if chosen and probe_gl(chosen):
            return chosen
        if not chosen:
            for b in GL_BACKENDS:
                if probe_gl(b):
                    raise CgxError(f"mujoco was imported before MUJOCO_GL was set; run with MUJOCO_GL={b}")
        raise CgxError(GL_HELP)
    if chosen:
        if not probe_gl(chosen):
            raise CgxError(f"MUJOCO_GL={chosen} does not render here; {GL_HELP}")
        return chosen
    for b in GL_BACKENDS:
        if probe_gl(b):
            os.environ["MUJOCO_GL"] = b
            if b == "osmesa":
                os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
            return b
    raise CgxError(GL_HELP)


# ---------------------------------------------------------------------------------------------
# Which run, which checkpoint
# ---------------------------------------------------------------------------------------------


@dataclass
class RunHandle:
    """Everything needed to rebuild a run's env and policy, from the store or its run folder."""

    label: str
    task: str
    method: str
    variant: str
    seed: int
    raw_config: dict
    train_cfg: dict
    run_dir: Path
    source: str = "<store>"

    def config(self):
        from cgx.config import from_raw

        return from_raw(self.raw_config, self.source)

    def checkpoints(self) -> dict[int, Path]:
        from cgx.experiments.checkpoints import list_checkpoints

        return list_checkpoints(self.run_dir)

    def checkpoint(self, which: int | None) -> tuple[int, Path]:
        found = self.checkpoints()
        if not found:
            raise CgxError(f"{self.label} ({self.run_dir}): no checkpoints (train it with `cgx run`)")
        k = max(found) if which is None else which
        if k not in found:
            raise CgxError(f"{self.label}: no checkpoint {k} (have: {', '.join(map(str, found))})")
        return k, found[k]


def open_run(ref: str, db: str | Path) -> RunHandle:
    """``ref``: a run id in the store ``db``, or a run folder (with config.yaml and checkpoints/)."""
    path = Path(ref)
    if path.is_dir():
        cfg_file = path / "config.yaml"
        if not cfg_file.exists():
            raise CgxError(f"{path}: not a run folder (no config.yaml)")
        import yaml

        data = yaml.safe_load(cfg_file.read_text())
        return RunHandle(f"run folder {path}", data["task"], data["method"], data.get("variant") or "",
                         int(data["seed"]), data["config"], data["train_cfg"], path, str(cfg_file))
    if not ref.isdigit():
        raise CgxError(f"RUN {ref!r}: give a run id from the store (see `cgx status`) or a run folder")
    from cgx.report.data import Store

    with Store(db) as store:
        runs = store.all_runs()
    row = runs[runs["run_id"] == int(ref)]
    if row.empty:
        raise CgxError(f"{db}: no run with id {ref}")
    r = row.iloc[0]
    try:
        stored = json.loads(r["config_json"])
        raw, train_cfg = stored["raw"], stored["train_cfg"]
    except (TypeError, ValueError, KeyError):
        raise CgxError(f"{db}: run {ref} has no usable config_json (raw config and train_cfg)") from None
    return RunHandle(f"run {ref}", r["task"], r["method"], r["variant"] or "", int(r["seed"]), raw, train_cfg,
                     Path(r["run_dir"]), stored.get("source", "<store>"))


def load_env_and_policy(handle: RunHandle, checkpoint: int | None, num_envs: int, seed: int,
                        env_kwargs: dict | None = None):
    """(env, policy, checkpoint number): the run's task env (its own config) and actor."""
    try:
        from cgx.experiments.evaluate import load_policy
    except ImportError as err:
        raise CgxError(f"playback needs the experiment manager (cgx.experiments.evaluate): {err}") from None
    from cgx.sim.tasks import make_env

    cfg = handle.config()
    k, path = handle.checkpoint(checkpoint)
    kwargs = dict(env_kwargs or {})
    prof = cfg.profiles[cfg.profile]
    if prof.episode_length_s is not None:
        kwargs.setdefault("episode_length_s", prof.episode_length_s)
    env = make_env(handle.task, cfg, num_envs, seed, **kwargs)
    policy = load_policy(env, handle.train_cfg, path)
    return env, policy, k


# ---------------------------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------------------------


class SceneRenderer:
    """Renders env ``index`` of a :class:`cgx.sim.vec_env.CgxVecEnv` from its state buffer, with
    the goal (a green disc of the success radius) and the sampled contact target (an orange ball)."""

    def __init__(self, env: Any, index: int = 0, width: int = 640, height: int = 480):
        import mujoco

        for attr in ("models", "state"):
            if not hasattr(env, attr):
                raise CgxError(f"task {getattr(env, 'cfg', {}).get('task', '?')}: its env has no MuJoCo scene to render")
        from cgx.sim.scene import STATE_SPEC

        self.mj, self.env, self.index = mujoco, env, index
        self.model = env.models[index]
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
        self.data = mujoco.MjData(self.model)
        self.spec = STATE_SPEC
        self.renderer = mujoco.Renderer(self.model, height, width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 4.5, -35.0, 135.0

    def _marker(self, kind, size, pos, rgba) -> None:
        scn = self.renderer.scene
        if scn.ngeom >= scn.maxgeom:
            return
        import numpy as np

        self.mj.mjv_initGeom(scn.geoms[scn.ngeom], kind, np.asarray(size, float), np.asarray(pos, float),
                             np.eye(3).ravel(), np.asarray(rgba, np.float32))
        scn.ngeom += 1

    def frame(self, progress: float = 0.0):
        import numpy as np

        env, i, mj = self.env, self.index, self.mj
        mj.mj_setState(self.model, self.data, np.asarray(env.state[i], float), self.spec)
        mj.mj_forward(self.model, self.data)
        base = np.asarray(env.base_pos[i], float) if hasattr(env, "base_pos") else np.zeros(3)
        obj = np.asarray(env.obj_pos[i], float) if hasattr(env, "obj_pos") else base
        self.camera.lookat[:] = [(base[0] + obj[0]) / 2, (base[1] + obj[1]) / 2, 0.3]
        self.renderer.update_scene(self.data, self.camera)
        if hasattr(env, "goal"):
            g = np.asarray(env.goal[i], float)
            r = float(getattr(getattr(env, "spec", None), "success_radius", 0.2))
            self._marker(mj.mjtGeom.mjGEOM_CYLINDER, [r, 0.002, 0.0], [g[0], g[1], 0.003], [0.0, 0.62, 0.45, 0.6])
        if hasattr(env, "target_pos"):
            self._marker(mj.mjtGeom.mjGEOM_SPHERE, [0.03, 0.03, 0.03], np.asarray(env.target_pos[i], float),
                         [0.9, 0.62, 0.0, 0.9])
        img = self.renderer.render().copy()
        w = int(round(img.shape[1] * min(max(progress, 0.0), 1.0)))
        img[-4:, :, :] = 40
        img[-4:, :w, :] = 230
        return img

    def close(self) -> None:
        self.renderer.close()


# ---------------------------------------------------------------------------------------------
# Video files
# ---------------------------------------------------------------------------------------------


def _ffmpeg() -> str | None:
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # noqa: BLE001 - not installed or no bundled binary
        return None


def check_video_path(path: str | Path) -> Path:
    """Fail early (before any simulation) on an unsupported video file name."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".gif", ".mp4"):
        raise CgxError(f"--video {path}: the file must end in .gif or .mp4")
    if ext == ".mp4" and _ffmpeg() is None:
        raise CgxError(f"--video {path}: MP4 needs ffmpeg (apt-get install ffmpeg, or pip install imageio-ffmpeg); "
                       "or write a .gif")
    return path


def write_video(frames: list, path: str | Path, fps: float) -> Path:
    """Frames (H, W, 3) uint8 -> ``.gif`` (Pillow) or ``.mp4`` (ffmpeg, H.264); atomic."""
    import numpy as np

    path = check_video_path(path)
    if not frames:
        raise CgxError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        if path.suffix.lower() == ".gif":
            from PIL import Image

            imgs = [Image.fromarray(np.ascontiguousarray(f)) for f in frames]
            imgs[0].save(tmp, save_all=True, append_images=imgs[1:], duration=int(round(1000 / fps)), loop=0,
                         optimize=False)
        else:
            h, w = frames[0].shape[:2]
            h2, w2 = h - h % 2, w - w % 2  # H.264 with yuv420p needs even sizes
            cmd = [_ffmpeg(), "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w2}x{h2}",
                   "-r", str(fps), "-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p", str(tmp)]
            proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
            for f in frames:
                proc.stdin.write(np.ascontiguousarray(f[:h2, :w2]).tobytes())
            proc.stdin.close()
            if proc.wait() != 0:
                raise CgxError(f"ffmpeg failed writing {path}: {proc.stderr.read().decode(errors='replace').strip()}")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


# ---------------------------------------------------------------------------------------------
# Rollout
# ---------------------------------------------------------------------------------------------


def rollout(env: Any, policy: Any, episodes: int, deterministic: bool = True,
            on_step: Callable[[int, float], None] | None = None, max_steps: int | None = None) -> dict:
    """Step env 0 with ``policy`` until ``episodes`` of its episodes end; ``on_step(step, progress)``
    is called before the first and after every step (progress: time within the episode, 0..1).

    Returns {"steps", "episodes": [per-episode dicts from extras["episodes"]]}.
    """
    import torch


    max_len = int(torch.as_tensor(env.max_episode_length).max())
    max_steps = max_steps or (episodes + 1) * max_len + 10
    obs = env.get_observations()
    if hasattr(policy, "reset"):
        policy.reset()
    done_eps: list[dict] = []
    steps = 0
    if on_step:
        on_step(0, 0.0)
    with torch.inference_mode():
        while len(done_eps) < episodes:
            if steps >= max_steps:
                raise CgxError(f"only {len(done_eps)} of {episodes} episodes ended in {steps} steps")
            actions = policy(obs, stochastic_output=not deterministic)
            obs, _, dones, extras = env.step(actions)
            steps += 1
            if hasattr(policy, "reset"):
                policy.reset(dones)
            eps = extras.get("episodes") or {}
            ids = eps.get("env_ids")
            ended = ids is not None and bool((torch.as_tensor(ids) == 0).any())
            if ended:
                j = int((torch.as_tensor(ids) == 0).nonzero()[0, 0])
                rec = {k: torch.as_tensor(v)[j].item() for k, v in eps.items() if k != "env_ids"}
                if "outcome" in rec:
                    rec["outcome"] = OUTCOMES[int(rec["outcome"])]
                rec["steps"] = steps - sum(e["steps"] for e in done_eps)
                done_eps.append(rec)
            if on_step and len(done_eps) < episodes:
                progress = 0.0 if ended else float(env.episode_length_buf[0]) / max_len
                on_step(steps, progress)
    return {"steps": steps, "episodes": done_eps}


def play(env: Any, policy: Any, *, video: str | Path | None, episodes: int = 1, fps: float = 25.0,
         width: int = 640, height: int = 480, deterministic: bool = True, progress: Any = None) -> dict:
    """Roll out ``episodes`` episodes of env 0; with ``video``, render every k-th control step
    (k = round(control rate / fps)) and write the file. Returns the rollout's summary plus
    "frames", "frame_every" and "video"."""
    control_hz = 1.0 / float(getattr(env, "dt", 0.02))
    every = max(1, int(round(control_hz / fps)))
    frames: list = []
    renderer = SceneRenderer(env, 0, width, height) if video is not None else None

    def on_step(step: int, prog: float) -> None:
        if renderer is not None and step % every == 0:
            frames.append(renderer.frame(prog))
        if progress is not None:
            progress(step)

    try:
        summary = rollout(env, policy, episodes, deterministic, on_step)
    finally:
        if renderer is not None:
            renderer.close()
    summary.update(frames=len(frames), frame_every=every, fps=control_hz / every, video=None)
    if video is not None:
        summary["video"] = str(write_video(frames, video, control_hz / every))
    return summary


def sample_observations(env: Any, policy: Any, steps: int = 50) -> list:
    """A sequence of env-0 observations (batch 1) from the policy's own rollout, to check exports."""
    import torch

    obs = env.get_observations()
    seq = []
    if hasattr(policy, "reset"):
        policy.reset()
    with torch.inference_mode():
        for _ in range(steps):
            seq.append(obs[0:1].clone())
            obs, _, dones, _ = env.step(policy(obs, stochastic_output=False))
            if hasattr(policy, "reset"):
                policy.reset(dones)
    return seq


def expected_frames(steps: int, every: int) -> int:
    """Frames rendered at steps 0, k, 2k, ... < steps (the last step's state is the reset one)."""
    return math.ceil(steps / every)
