"""Offscreen rendering of a cgx env (one frame, or the frames of a rollout) and video files.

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

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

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
# Rendering
# ---------------------------------------------------------------------------------------------


class SceneRenderer:
    """Renders env ``index`` of a :class:`cgx.sim.vec_env.CgxVecEnv` from its state buffer, with
    the goal (a green disc of the success radius) and the sampled contact target (an orange ball)."""

    def __init__(self, env: Any, index: int = 0, width: int = 640, height: int = 480):
        # Here, not at the top: mujoco reads MUJOCO_GL when it is imported, so select_gl_backend must
        # run first (cgx.sim.scene imports mujoco too).
        import mujoco

        from cgx.sim import scene

        for attr in ("models", "state"):
            if not hasattr(env, attr):
                raise CgxError(f"task {getattr(env, 'cfg', {}).get('task', '?')}: its env has no MuJoCo scene to render")
        self.mj, self.env, self.index = mujoco, env, index
        self.model = env.models[index]
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
        self.data = mujoco.MjData(self.model)
        self.spec = scene.STATE_SPEC
        self.renderer = mujoco.Renderer(self.model, height, width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 4.5, -35.0, 135.0

    def _marker(self, kind, size, pos, rgba) -> None:
        scn = self.renderer.scene
        if scn.ngeom >= scn.maxgeom:
            return
        self.mj.mjv_initGeom(scn.geoms[scn.ngeom], kind, np.asarray(size, float), np.asarray(pos, float),
                             np.eye(3).ravel(), np.asarray(rgba, np.float32))
        scn.ngeom += 1

    def frame(self, progress: float = 0.0):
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
    path = check_video_path(path)
    if not frames:
        raise CgxError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        if path.suffix.lower() == ".gif":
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



def expected_frames(steps: int, every: int) -> int:
    """Frames rendered at steps 0, k, 2k, ... < steps (the last step's state is the reset one)."""
    return math.ceil(steps / every)
