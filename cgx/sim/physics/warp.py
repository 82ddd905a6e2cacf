"""Backend ``warp``: N envs stepped by MuJoCo Warp (``mujoco_warp``), on a GPU or Warp's CPU device.

Why MuJoCo Warp: it is the MuJoCo ecosystem's own GPU engine, maintained with MuJoCo and reading
the same compiled ``MjModel``, so the scene cgx builds for ``rollout`` runs unchanged (states agree
with native MuJoCo to ~1e-5 over a control step: Warp computes in float32).

Layout: a run of envs whose object variants differ only in numbers (sizes, positions, masses of
their parts: all procedural chairs) is one Warp model with one world per env, those fields
*batched* (one row per world, filled from each env's variant: MuJoCo Warp's batched model fields).
Mass, inertia and friction are batched in every model: the resets randomise them per env. Variants
that differ in what cannot be batched (a geom's type: an IKEA-style chair with round legs beside
one with square legs) get models of their own; the env's layout (structure groups, then variants,
each contiguous) keeps every such run of envs contiguous.

The interface is :class:`cgx.sim.physics.Physics`: host (numpy, float64) ``state``, ``ctrl``,
``state_out`` and ``sens_out`` buffers. ``step`` copies the start states and controls to the device,
runs the substeps there and copies the states and sensor data back, because the env's terms run on
host numpy rows today; on a GPU those two copies a step are the price of that.

Where the two backends part: a contact at distance exactly 0. Every reset puts the object on
the floor, touching; whether its contacts engage in the first substep depends on rounding (native
MuJoCo's float64 gives distances of +-1e-10 m, Warp's float32 +-1e-8 m), so right after a reset the
object's vertical velocity may differ by ~2e-3 m/s between them for a few steps. From states clear
of that (tests/sim/test_sim_warp.py lowers the object by 1e-5 m) they agree to float32's reach.
"""

from __future__ import annotations

import copy
import dataclasses
import warnings

import mujoco
import numpy as np
import warp as wp

# before mujoco_warp initialises Warp: no banner or module-load lines on stdout (`--json` stays JSON)
wp.config.log_level = wp.LOG_WARNING

import mujoco_warp as mjw  # noqa: E402
from mujoco_warp._src import types as mjw_types  # noqa: E402
from mujoco_warp._src import warp_util as mjw_util  # noqa: E402

from cgx.sim.physics.host_params import HostObjectParams  # noqa: E402
from cgx.sim.scene import STATE_SPEC  # noqa: E402

# randomised by the resets, so batched in every group (one value per world)
RANDOMISED = ("body_mass", "body_inertia", "geom_friction")
# fields that only visual (non-colliding) meshes read: they may differ between the variants of a
# group when every mesh geom is visual (cgx's objects collide through primitives; the mesh is the
# render's)
_VISUAL_MESH = ("mesh_", "nmesh", "bvh_", "nbvh")
# contacts a world has room for: a chair's four legs on the floor and tipping, the hook, the base
# (MuJoCo Warp's own estimate, 48, overflowed on chairs); constraint rows: 4 a contact (condim 3,
# pyramidal cone) and the joint limits
NCONMAX = 64
# the overflow flags that mean dropped physics (contacts, constraint rows, collision buffers), not
# a solver that ran to its iteration limit
_DROPS = int(mjw.OverflowType.ALL & ~(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS))
# fields only a feature the scene leaves off reads: (field, the MuJoCo enable flag of that feature)
_OFF_FEATURE = {"dof_length": "mjENBL_SLEEP"}  # a velocity weight of sleeping islands


def _batchable() -> tuple[str, ...]:
    out = []
    for f in dataclasses.fields(mjw_types.Model):
        if mjw_util.is_array_spec(f.type) and getattr(f.type, "shape", ())[:1] == ("*",):
            out.append(f.name)
    return tuple(out)


BATCHABLE = _batchable()


def _array_fields(wm) -> dict[str, np.ndarray]:
    return {f.name: getattr(wm, f.name).numpy() for f in dataclasses.fields(wm)
            if isinstance(getattr(wm, f.name, None), wp.array)}


def _visual_meshes_only(m: mujoco.MjModel) -> bool:
    mesh = m.geom_type == mujoco.mjtGeom.mjGEOM_MESH
    return not bool(((m.geom_contype[mesh] != 0) | (m.geom_conaffinity[mesh] != 0)).any())


def _batched_difference(ref: dict, other: dict, m: mujoco.MjModel) -> set[str] | None:
    """The batchable fields in which a variant's Warp model fields ``other`` differ from ``ref``'s,
    or None where they differ in a field that cannot be batched (then it needs a model of its own)."""
    diff = set()
    for name, arr in other.items():
        r = ref[name]
        if arr.shape == r.shape and np.array_equal(arr, r):
            continue
        if name in BATCHABLE and arr.shape == r.shape:
            diff.add(name)
        elif name.startswith(_VISUAL_MESH) and _visual_meshes_only(m):
            continue  # read by no collision (all mesh geoms are visual)
        elif name in _OFF_FEATURE and not _enabled(m, _OFF_FEATURE[name]):
            continue
        else:
            return None
    return diff


def _substeps(g: "_Group", substeps: int) -> None:
    """The device work of a control step: the start state in, then each substep's controls, step,
    state and sensor data out (the graph a CUDA device replays)."""
    sig = int(STATE_SPEC)
    mjw.set_state(g.model, g.data, g.state, sig)
    for k in range(substeps):
        wp.copy(g.data.ctrl, g.ctrl[k])
        mjw.step(g.model, g.data)
        mjw.get_state(g.model, g.data, g.state_out[k], sig)
        wp.copy(g.sens_out[k], g.data.sensordata)


def _warm_up(g: "_Group", substeps: int) -> None:
    """One control step from the model's own initial state, then the data reset: Warp loads (and
    on first use compiles) a module when a kernel first runs, which would otherwise land in the
    env's first steps and in whoever times them (and a CUDA graph cannot be recorded over it)."""
    mjw.get_state(g.model, g.data, g.state, int(STATE_SPEC))
    _substeps(g, substeps)
    mjw.reset_data(g.model, g.data)


def _capture(g: "_Group", substeps: int):
    """The control step's launches recorded as one CUDA graph (the kernels loaded by the warm-up),
    or None where the device cannot record one (a CPU device, a driver without graph support):
    then the launches run one by one, slower but the same numbers, and a warning says so."""
    try:
        with wp.ScopedCapture() as capture:
            _substeps(g, substeps)
        return capture.graph
    except Exception as err:  # noqa: BLE001  Warp raises RuntimeError or its own errors here
        warnings.warn(f"warp: no CUDA graph for envs {g.start}-{g.end - 1} ({err}); launching kernels one by one",
                      RuntimeWarning, stacklevel=3)
        return None


def _enabled(m: mujoco.MjModel, flag: str) -> bool:
    return bool(m.opt.enableflags & int(getattr(mujoco.mjtEnableBit, flag)))


@dataclasses.dataclass
class _Group:
    """One structure group: envs ``start:end`` as the worlds of one Warp model."""

    start: int
    end: int
    model: object  # mjw.Model
    data: object  # mjw.Data
    state: wp.array  # (n, nstate) the start state
    ctrl: wp.array  # (substeps, n, nu)
    state_out: wp.array  # (substeps, n, nstate)
    sens_out: wp.array  # (substeps, n, nsens)
    batched: tuple[str, ...]
    graph: object = None  # the substeps as one CUDA graph (cuda devices), else launched one by one


class WarpPhysics(HostObjectParams):
    """The models and device buffers of N envs on MuJoCo Warp; ``step`` runs one control step.

    Arguments as :class:`cgx.sim.physics.RolloutPhysics`'s, plus ``device`` (a Warp device:
    ``"cpu"``, ``"cuda"``, ``"cuda:1"``) and ``nconmax`` / ``njmax`` (contacts and constraint rows
    allocated per world; default :data:`NCONMAX` and 4 rows a contact plus two a dof).
    ``cuda_graph`` (default: on for CUDA devices): the control step's launches (a few hundred a
    substep) recorded once as a CUDA graph and replayed, as MuJoCo Warp's own benchmark does:
    launching them from Python one by one costs more than the GPU's work at these sizes.
    """

    name = "warp"

    def __init__(self, base_models: list[mujoco.MjModel], env_variant: list[int], signatures: list,
                 substeps: int, device: str = "cpu", nconmax: int | None = None, njmax: int | None = None,
                 cuda_graph: bool | None = None):
        self.num_envs = N = len(env_variant)
        self.substeps = int(substeps)
        self.device = wp.get_device(device)
        self.models = [copy.deepcopy(base_models[v]) for v in env_variant]  # host copies (render, params)
        m0 = base_models[0]
        self.nstate = mujoco.mj_stateSize(m0, STATE_SPEC)
        self.nu, self.nsens = m0.nu, m0.nsensordata
        self.state = np.zeros((N, self.nstate))
        self.ctrl = np.zeros((N, self.substeps, self.nu))
        self.state_out = np.zeros((N, self.substeps, self.nstate))
        self.sens_out = np.zeros((N, self.substeps, self.nsens))
        self.groups: list[_Group] = []
        arrays: dict[int, dict] = {}  # each variant's Warp model fields, as numpy

        def fields(v: int) -> dict:
            if v not in arrays:
                arrays[v] = _array_fields(mjw.put_model(base_models[v]))
            return arrays[v]

        with wp.ScopedDevice(self.device):
            start = 0
            while start < N:
                # a run of envs whose variants differ only in batchable fields: one Warp model
                v0 = env_variant[start]
                ref, batched = fields(v0), set(RANDOMISED)
                end = start
                while end < N and signatures[env_variant[end]] == signatures[v0]:
                    diff = _batched_difference(ref, fields(env_variant[end]), base_models[env_variant[end]])
                    if diff is None:
                        break
                    batched |= diff
                    end += 1
                self.groups.append(self._group(base_models[v0], [fields(v) for v in env_variant[start:end]],
                                               start, end, tuple(sorted(batched)), nconmax, njmax))
                start = end
            graph = self.device.is_cuda if cuda_graph is None else bool(cuda_graph)
            for g in self.groups:
                _warm_up(g, self.substeps)
                if graph:
                    g.graph = _capture(g, self.substeps)
            self.cuda_graphs = sum(g.graph is not None for g in self.groups)  # groups replayed as graphs

    def _group(self, mjm: mujoco.MjModel, world_fields: list[dict], start: int, end: int,
               batched: tuple[str, ...], nconmax, njmax) -> _Group:
        n = end - start
        model = mjw.put_model(mjm, batch_sizes={f: n for f in batched})
        model.opt.warn_overflow = 0  # reported by overflowed(), not printed
        for f in batched:
            getattr(model, f).assign(np.stack([wf[f][0] for wf in world_fields]))
        nconmax = nconmax or NCONMAX
        data = mjw.make_data(mjm, nworld=n, nconmax=nconmax, njmax=njmax or 4 * nconmax + 2 * mjm.nv)
        k = self.substeps
        return _Group(start, end, model, data, wp.zeros((n, self.nstate), dtype=float),
                      wp.zeros((k, n, self.nu), dtype=float), wp.zeros((k, n, self.nstate), dtype=float),
                      wp.zeros((k, n, self.nsens), dtype=float), batched)

    def step(self) -> None:
        """Every env through the substeps from ``state`` with ``ctrl``, into ``state_out`` and
        ``sens_out`` (the caller copies the last substep's state back)."""
        with wp.ScopedDevice(self.device):
            for g in self.groups:
                s, e = g.start, g.end
                g.state.assign(self.state[s:e].astype(np.float32))
                g.ctrl.assign(np.ascontiguousarray(self.ctrl[s:e].transpose(1, 0, 2), dtype=np.float32))
                if g.graph is not None:
                    wp.capture_launch(g.graph)
                else:
                    _substeps(g, self.substeps)
                self.state_out[s:e] = g.state_out.numpy().transpose(1, 0, 2)
                self.sens_out[s:e] = g.sens_out.numpy().transpose(1, 0, 2)

    def reset_solver(self, ids: np.ndarray) -> None:
        """Zero the warm start of envs ``ids``: MuJoCo Warp starts its solver from the warm start
        wherever a world has constraints, without native MuJoCo's check against the unconstrained
        acceleration, so a NaN one would fail the env again every step after its reset."""
        for g in self.groups:
            rows = ids[(ids >= g.start) & (ids < g.end)] - g.start
            if rows.size:
                w = g.data.qacc_warmstart.numpy()
                w[rows] = 0.0
                g.data.qacc_warmstart.assign(w)

    def overflowed(self) -> bool:
        """Whether any world has dropped contacts or constraint rows since construction (MuJoCo
        Warp's per-world overflow flags, which stay set; its solver's iteration limits aside):
        raise ``nconmax`` or ``njmax``. Its own printed warnings are off (``opt.warn_overflow``),
        since they would land in the middle of ``--json`` output."""
        return any(bool((g.data.overflow.numpy() & _DROPS).any()) for g in self.groups)

    # ------------------------------------------------------------ randomised object parameters
    # The host models hold them (HostObjectParams); each group's device rows mirror its worlds'.
    def bind_object_params(self, body_index, geom_index: list) -> None:
        super().bind_object_params(body_index, geom_index)
        self._host = [{f: getattr(g.model, f).numpy() for f in RANDOMISED} for g in self.groups]
        self._env_group = np.concatenate([np.full(g.end - g.start, k) for k, g in enumerate(self.groups)])

    def _mirror(self, ids) -> None:
        """The host models' values of envs ``ids`` into their worlds' device rows (one upload a group)."""
        b, touched = self._body_index, set()
        for i in ids:
            fv, mv, iv, g = self._views[i]
            gi = int(self._env_group[i])
            h, w = self._host[gi], i - self.groups[gi].start
            h["geom_friction"][w, g, 0] = fv[g]
            h["body_mass"][w, b] = mv[b]
            h["body_inertia"][w, b] = iv[b]
            touched.add(gi)
        with wp.ScopedDevice(self.device):
            for gi in touched:
                for f in RANDOMISED:
                    getattr(self.groups[gi].model, f).assign(self._host[gi][f])

    def write_object_params(self, ids: np.ndarray, friction: np.ndarray, masses: np.ndarray,
                            inertias: np.ndarray) -> None:
        super().write_object_params(ids, friction, masses, inertias)
        self._mirror(ids.tolist())

    def load_object_params(self, d: dict) -> None:
        super().load_object_params(d)
        self._mirror(range(self.num_envs))

    def close(self) -> None:
        self.groups = []
