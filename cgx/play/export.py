"""Export a trained actor to TorchScript and ONNX, and check that the files act like the checkpoint.

Deployment code (a robot's onboard computer, a C++ controller) runs the policy without cgx or
rsl_rl. The exported networks are rsl_rl's own export modules (``as_jit`` / ``as_onnx``: the
observation normaliser, the recurrent core if any, the MLP and the deterministic (mean) output), so
they take the concatenated actor observation groups and return the mean action. A recurrent
TorchScript policy keeps its hidden state inside (``reset()`` clears it); the ONNX one takes and
returns it (``h_in``/``c_in`` -> ``h_out``/``c_out``), batch size 1.

:func:`roundtrip_error` replays a sequence of observations through the checkpoint's policy and
through both files and returns the largest action difference: the export is right only if that
is at float32 rounding level.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import json
import logging
import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch

from cgx.errors import CgxError


def flat_obs(policy: Any, obs: Any):
    """The actor's input as one tensor: its observation groups concatenated in its own order."""
    return torch.cat([obs[g] for g in policy.obs_groups], dim=-1).float()


def export_policy(policy: Any, out_dir: str | Path, name: str = "policy", obs_history: int = 1) -> dict[str, Path]:
    """Write ``<name>.pt`` (TorchScript), ``<name>.onnx`` (one file, opset 18) and ``<name>.json``
    (inputs, outputs, sizes; ``obs_history``: the frames the input stacks, so a deployment can
    build it). Returns the paths by kind."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"torchscript": out / f"{name}.pt", "onnx": out / f"{name}.onnx", "meta": out / f"{name}.json"}
    jit_model = policy.as_jit()
    jit_model.to("cpu").eval()
    torch.jit.script(jit_model).save(str(paths["torchscript"]))

    # rsl-rl-lib 5.5.0-5.5.1 take as_onnx(verbose), 5.5.2 dropped the argument.
    takes_verbose = "verbose" in inspect.signature(policy.as_onnx).parameters
    onnx_model = policy.as_onnx(verbose=False) if takes_verbose else policy.as_onnx()
    onnx_model.to("cpu").eval()
    quiet = logging.getLogger("torch.onnx")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
            warnings.simplefilter("ignore")
            torch.onnx.export(onnx_model, onnx_model.get_dummy_inputs(), str(paths["onnx"]), export_params=True,
                              opset_version=18, input_names=onnx_model.input_names,
                              output_names=onnx_model.output_names, external_data=False)
    finally:
        quiet.setLevel(level)
    meta = {
        "obs_groups": list(policy.obs_groups),
        "obs_dim": int(policy.obs_dim),
        "recurrent": bool(getattr(onnx_model, "is_recurrent", False)),
        "onnx_inputs": list(onnx_model.input_names),
        "onnx_outputs": list(onnx_model.output_names),
        "output": "mean action (the deterministic policy), before the env's clipping to [-1, 1]",
        "obs_history": int(obs_history),
    }
    if obs_history > 1:
        meta["obs_layout"] = (f"the last {obs_history} policy frames of {int(policy.obs_dim) // obs_history} values, "
                              "newest first; at an episode start every frame is the first observation")
    if meta["recurrent"]:
        meta.update(rnn_type=onnx_model.rnn_type, rnn_hidden=int(onnx_model.hidden_size),
                    rnn_layers=int(onnx_model.num_layers))
    paths["meta"].write_text(json.dumps(meta, indent=2) + "\n")
    return paths


def _onnx_runner(path: Path, meta: dict):
    """A step function over the ONNX file: onnxruntime where installed, else onnx's reference
    evaluator (pure Python, slow, but it needs nothing beyond the ``onnx`` package). Imported here:
    either may be missing."""
    try:
        import onnxruntime as ort

        sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        run = lambda feeds: sess.run(None, feeds)  # noqa: E731
    except ImportError:
        try:
            from onnx.reference import ReferenceEvaluator
        except ImportError:
            raise CgxError("checking the ONNX export needs the onnx package (pip install onnx)") from None
        ref = ReferenceEvaluator(str(path))
        run = lambda feeds: ref.run(None, feeds)  # noqa: E731
    state: dict[str, Any] = {}
    if meta["recurrent"]:
        shape = (meta["rnn_layers"], 1, meta["rnn_hidden"])
        state = {k: np.zeros(shape, np.float32) for k in meta["onnx_inputs"][1:]}

    def step(x: np.ndarray) -> np.ndarray:
        outs = run({"obs": x.astype(np.float32), **state})
        for k, v in zip(meta["onnx_inputs"][1:], outs[1:]):
            state[k] = np.asarray(v, np.float32)
        return np.asarray(outs[0])

    return step


def roundtrip_error(policy: Any, paths: dict[str, Path], observations: Sequence[Any]) -> dict[str, float]:
    """Largest |action difference| of the TorchScript and ONNX files against ``policy`` (mean
    action) over a sequence of single-env observations (TensorDicts of batch size 1), replayed in
    order so that a recurrent state is carried the same way by all three."""
    meta = json.loads(Path(paths["meta"]).read_text())
    jit = torch.jit.load(str(paths["torchscript"]))
    jit.reset()
    onnx_step = _onnx_runner(Path(paths["onnx"]), meta)
    if hasattr(policy, "reset"):
        policy.reset()
    err = {"torchscript": 0.0, "onnx": 0.0}
    with torch.inference_mode():
        for obs in observations:
            ref = policy(obs, stochastic_output=False).float().cpu().numpy()
            x = flat_obs(policy, obs).cpu()  # the exported files run on the CPU, the policy where it was trained
            a_jit = jit(x).numpy()
            a_onnx = onnx_step(x.numpy())
            err["torchscript"] = max(err["torchscript"], float(np.abs(a_jit - ref).max()))
            err["onnx"] = max(err["onnx"], float(np.abs(a_onnx - ref).max()))
    return err
