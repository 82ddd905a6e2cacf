"""Can the robot as modelled open the dishwasher door with its hook, with no training, and how?

A scripted controller (no policy) on the dishwasher_open task as experiments.yaml declares it
(``--set`` changes it), every env from the task's own sampled start (distance, yaw and arm noise,
friction; the same starts for every variant). The base drives to a reach pose in front of the
door, facing it; the arm (closed-form planar IK of robot.py's chain, joint targets through the
env's action scaling, so only the default pose +- 1 rad per joint is reachable) brings the hook
above the handle (approach, 1.2 s), lowers it along the door face behind the bar (insert, 0.8 s),
pulls the finger/tip corner along the handle's arc (pull, until the door passes 86 deg or 3 s),
then either keeps pulling towards 90 deg or holds the door at ``--hold-deg``. Everything goes
through ``env.step`` (10-D actions in [-1, 1]); the outcome is the env's own at the episode's end.

Why a tilted hook (the numbers are read from the compiled model and printed first): the J's tip
reaches 5 cm from the finger's axis (4 cm + its 1 cm cap) and the finger is 1.2 cm thick, so a
level J (shaft horizontal, finger down, tip pointing back at the robot) needs ~6.2 cm between the
door face and the bar, which leaves 4-5 cm: its tip lands on top of the bar. Pitched shaft-up by
45-65 deg the tip points down-back, the corner slides down the face behind the bar, and the bar
sits in the J's inner corner when pulled; near the open end the bar ends up inside the J, under
the shaft, which is what holds the door.

Variants (``--variants``): ``straight`` (the level J), ``tilt65`` (pitch -65 deg, the corner
dragged 0.15 rad ahead of the door; the base backs away as the plan of reachable poses says),
``slow`` (0.05 rad ahead), ``tilt45`` (pitch -45 deg), ``base`` (tilt65's insertion, then the arm
frozen and the base alone backs away), ``hold`` (tilt65, then the door held at ``--hold-deg``, where
the hook can stay above the hook-height limit). Per variant, env and phase: the door angle (deg),
the handle's distance to its open position, whether the episode would count as a success at that
moment, base-object contact, the arm joints' fraction within 10 % of a limit, the hook height (end,
minimum, fraction of steps below the hook-height limit) and the corner's height above the bar's
axis (insertion depth). Then the env's outcome, the reward groups' episode sums and the
hook-height term's share, and the force the arm's torque limits allow along the door's arc against
the force the door's spring needs.

    python reports/diagnostics/dishwasher_pull.py [--envs 4] [--seed 0] [--steps 500] [--json]
        [--variants straight tilt65 slow tilt45 base hold] [--hold-deg 79] [--trace 10]
        [--assets DIR] [--config experiments.yaml] [--set PATH=VALUE ...]
"""
import argparse
import json
import math

import mujoco
import numpy as np
import torch

from cgx.config import from_raw, resolve_raw
from cgx.sim import robot as R
from cgx.sim.tasks import OUTCOMES, make_env

VARIANTS = {
    # A: hook pitch at insertion (deg, + = shaft down); xoff: finger/tip corner's axis from the door
    # face (m; None: the gap's middle); dz: the corner's height relative to the bar axis at the end of
    # the insertion (m); lead: how far ahead of the door (rad) the arm drags the corner along its arc;
    # pull: "arm" (IK along the arc, the base where the plan puts it) or "base" (arm frozen, the base
    # backs away and crouches); hold: "arg" to settle at --hold-deg after the pull (None: keep pulling
    # towards 90 deg)
    "straight": dict(A=0.0, xoff=None, dz=-0.03, lead=0.15, pull="arm", hold=None),
    "tilt65": dict(A=-65.0, xoff=0.016, dz=-0.005, lead=0.15, pull="arm", hold=None),
    "slow": dict(A=-65.0, xoff=0.016, dz=-0.005, lead=0.05, pull="arm", hold=None),
    "tilt45": dict(A=-45.0, xoff=0.016, dz=-0.005, lead=0.15, pull="arm", hold=None),
    "base": dict(A=-65.0, xoff=0.016, dz=-0.005, lead=0.0, pull="base", hold=None),
    "hold": dict(A=-65.0, xoff=0.016, dz=-0.005, lead=0.15, pull="arm", hold="arg"),
}
PHASES = ("approach", "insert", "pull", "hold")
T_APPROACH, T_INSERT, T_PULL_MAX = 60, 40, 150  # control steps (0.02 s)

ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
ap.add_argument("--envs", type=int, default=4)
ap.add_argument("--seed", type=int, default=0)
ap.add_argument("--steps", type=int, default=500, help="control steps per episode (the task's 10 s: 500)")
ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
ap.add_argument("--hold-deg", type=float, default=79.0, help="door angle the 'hold' variant settles at")
ap.add_argument("--assets", default=None, help="built assets root (default: the config's assets.out)")
ap.add_argument("--config", default="experiments.yaml")
ap.add_argument("--set", nargs="*", default=[], metavar="PATH=VALUE",
                help="config overrides, as cgx's --set (e.g. tasks.dishwasher_open.outcomes.success_radius=0.25)")
ap.add_argument("--json", action="store_true", help="one JSON document instead of the tables")
ap.add_argument("--trace", type=int, default=0, help="print env 0's state every this many steps (0: never)")
args = ap.parse_args()
torch.set_num_threads(1)
cfg = from_raw(*resolve_raw(args.config, args.set))
P = R.DEFAULT_PARAMS
DT = 0.02

# ---------------------------------------------------------------- the arm's planar chain (robot.py)
L1, LF, L5 = P.upper_arm, P.forearm, 0.05
SHAFT, FINGER, TIP = P.hook_shaft, P.hook_finger, P.hook_tip
MOUNT_X, SHOULDER_Z = P.mount[0], P.mount[2] + P.shoulder_height
_, _UP, _DOWN = (c.numpy() for c in R.scale_constants(P))
Q_LO, Q_HI = np.asarray(P.default_arm) - _DOWN[4:], np.asarray(P.default_arm) + _UP[4:]  # reachable targets
CORNER = np.array([SHAFT, -FINGER])  # finger/tip junction, hook frame (x along the shaft, z up)


def rot(a):
    """Hook-frame (x, z) -> arm plane (forward, up) for hook pitch a (+ = down, robot.py's sign)."""
    return np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])


def ik(target_fz, a, shoulder_z):
    """(q2, q3, q5) putting the hook corner at (forward, z) of the arm plane with pitch a (elbow
    bent down, as q3 >= 0.4 forces); a may be an array (one solution per pitch)."""
    a = np.atleast_1d(a)
    c, s = np.cos(a), np.sin(a)
    h = np.stack([target_fz[0] - (CORNER[0] * c + CORNER[1] * s), target_fz[1] - (-CORNER[0] * s + CORNER[1] * c)])
    w = h - L5 * np.stack([c, -s])
    dx, dz = w[0], w[1] - shoulder_z
    c3 = (dx * dx + dz * dz - L1 * L1 - LF * LF) / (2 * L1 * LF)
    q3 = np.arccos(np.clip(c3, -1, 1))
    q2 = -np.arctan2(dz, dx) - np.arctan2(LF * np.sin(q3), L1 + LF * np.cos(q3))
    q = np.stack([q2, q3, a - q2 - q3], 1)
    return q, np.abs(c3) <= 1


def margin(q):
    lo, hi = Q_LO[[1, 2, 4]], Q_HI[[1, 2, 4]]
    return np.min(np.minimum(q - lo, hi - q), axis=-1)


_H_GRID = np.linspace(*P.height_range, 11)
_D_GRID = np.linspace(0.45, 1.0, 56)


def reach_pose(corner_xz, a):
    """(margin, base x, base height): the base pose (robot facing -x) whose IK puts the corner at
    world (x, z) with pitch a with the largest joint margin (-inf: out of reach)."""
    hh, dd = np.meshgrid(_H_GRID, _D_GRID, indexing="ij")
    hh, dd = hh.ravel(), dd.ravel()
    q, ok = ik(np.stack([dd, corner_xz[1] - hh]), np.full(dd.size, a), SHOULDER_Z)
    m = np.where(ok, margin(q), -np.inf)
    k = int(np.argmax(m))
    return float(m[k]), float(corner_xz[0] + dd[k] + MOUNT_X), float(hh[k])


def pull_plan(arc_point, a_start, a_cap=math.radians(-10), min_margin=0.1, step_deg=5.0):
    """Per door angle (deg grid): the hook pitch to pull with (the most negative one from a_start
    up to a_cap with min_margin rad of joint range to spare at the corner's arc point) and the base
    pose for it. arc_point(q) -> world (x, z) of the corner with the door at q."""
    qs = np.radians(np.arange(0.0, 90.0 + step_deg, step_deg))
    rows = []
    for q in qs:
        c = arc_point(q)
        pick = None
        for a in np.arange(a_start, a_cap + 1e-9, math.radians(5.0)):
            m, bx, h = reach_pose(c, a)
            if m >= min_margin:
                pick = (a, bx, h)
                break
        if pick is None:
            m, bx, h = reach_pose(c, a_cap)
            pick = (a_cap, bx, h)
        rows.append(pick)
    return qs, np.array(rows)


def plan_at(plan, q):
    qs, rows = plan
    return [float(np.interp(q, qs, rows[:, k])) for k in range(3)]


# ---------------------------------------------------------------- the env and the door's numbers
T = int(args.steps)
env = make_env("dishwasher_open", cfg, args.envs, args.seed, assets_root=args.assets or cfg.assets.out, sim_threads=1,
               episode_length_s=T * DT)
N = env.num_envs
assert env.kind == "door"
m0 = env.models[0]
hinge_xz = env.door_anchor[:, [0, 2]].numpy()  # (N, 2); the door turns in the x-z plane (axis +y)
handle0 = env.door_handle0.numpy()
face_x = hinge_xz[:, 0]  # the closed door's outer face is the hinge line's x (articulated.py)
hook_r = {n: float(m0.geom_size[m0.geom(n).id][0]) for n in ("hook_shaft", "hook_finger", "hook_tip")}
bar_r = float(m0.geom_size[m0.geom("handle").id][0])
bar_gap = float(m0.geom_pos[m0.geom("handle").id][0]) - bar_r  # door face to the bar's near surface
jnt = m0.joint("door_hinge").id
k_door, pre = float(m0.jnt_stiffness[jnt]), -float(m0.qpos_spring[m0.jnt_qposadr[jnt]])
door_body = m0.body("door").id
d0 = mujoco.MjData(m0)
mujoco.mj_forward(m0, d0)
com_r = float(np.linalg.norm((d0.xipos[door_body] - d0.xanchor[jnt])[[0, 2]]))
door_m = float(m0.body_mass[door_body])
lever = float(np.linalg.norm((handle0[0] - env.door_anchor[0].numpy())[[0, 2]]))
_hook_term = next((t for t in env.reward_terms if t.name == "hook_height"), None)
HOOK_W = float(_hook_term.weight) if _hook_term is not None else 0.0
HOOK_MIN = float(_hook_term.params.get("min_height", 0.15)) if _hook_term is not None else 0.15


def closing_torque(q):
    """Spring minus gravity (N m) that the hook must beat to hold the door at angle q."""
    return k_door * (q + pre) - door_m * 9.81 * com_r * np.sin(q)


geom = {
    "dishwasher": env.objects[int(env.env_variant[0])].name,  # env 0's (the numbers below are its)
    "hook_tip_reach_m": TIP + hook_r["hook_tip"], "finger_radius_m": hook_r["hook_finger"],
    "level_j_needs_m": TIP + hook_r["hook_tip"] + hook_r["hook_finger"], "bar_gap_m": bar_gap,
    "bar_radius_m": bar_r, "door_stiffness": k_door, "preload_rad": pre, "door_mass_kg": door_m,
    "handle_lever_m": lever,
    "closing_torque_Nm": {f"{d}": round(float(closing_torque(math.radians(d))), 2) for d in (0, 45, 77, 90)},
    "handle_force_N": {f"{d}": round(float(closing_torque(math.radians(d)) / lever), 1) for d in (0, 45, 77, 90)},
    "arm_torque_limits_Nm": list(P.torque_limits), "arm_kp": list(P.kp_arm), "base_force_N": P.force_lin,
    "success_angle_deg": round(90 - math.degrees(2 * math.asin(env.success_radius / (2 * lever))), 1),
}


def door_point(p0_xz, q, i):
    """World (x, z) of a door-fixed point given at q = 0, with the door at angle q (env i)."""
    v = p0_xz - hinge_xz[i]
    c, s = math.cos(q), math.sin(q)
    return hinge_xz[i] + np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def grip_offset(a):
    """World (x, z) of the hook corner minus the bar's axis when the bar sits in the J under the
    shaft, against the finger, hook pitch a (robot facing -x)."""
    bar_in_hook = np.array([SHAFT - hook_r["hook_finger"] - bar_r - 0.003, -hook_r["hook_shaft"] - bar_r - 0.002])
    fz = rot(a) @ (CORNER - bar_in_hook)
    return np.array([-fz[0], fz[1]])


def arm_state(i):
    """Shoulder (x, y), heading and shoulder pitch-axis height of env i."""
    bx, by, bz = env.base_pos[i].tolist()
    yaw = float(env.base_yaw[i])
    return bx + MOUNT_X * math.cos(yaw), by + MOUNT_X * math.sin(yaw), yaw, bz + SHOULDER_Z


def hook_pitch(i):
    q = env.arm_q[i].numpy()
    return q[1] + q[2] + q[4]


def corner_world(i):
    sx, sy, yaw, sz = arm_state(i)
    q = env.arm_q[i].numpy()
    psi = yaw + q[0]
    b, a = q[1] + q[2], q[1] + q[2] + q[4]
    f = L1 * math.cos(q[1]) + LF * math.cos(b) + L5 * math.cos(a)
    z = sz - L1 * math.sin(q[1]) - LF * math.sin(b) - L5 * math.sin(a)
    cf = rot(a) @ CORNER
    f, z = f + cf[0], z + cf[1]
    return np.array([sx + f * math.cos(psi), z]), sy + f * math.sin(psi)


A_GRID = np.radians(np.arange(-90.0, 0.1, 2.5))  # pitches the pull may fall back to (shaft level or up)


def arm_action(i, corner_xz, a_want, a_free=True):
    """Arm actions putting env i's hook corner at world (x, y=0, z), pitch a_want or, if that is out
    of the reachable joint targets, the reachable pitch nearest to it (a_free)."""
    sx, sy, yaw, sz = arm_state(i)
    dx, dy = corner_xz[0] - sx, -sy
    q1 = math.atan2(dy, dx) - yaw
    q1 = math.atan2(math.sin(q1), math.cos(q1))
    fz = np.array([math.hypot(dx, dy), corner_xz[1] - sz + SHOULDER_Z])
    if a_free:
        q, ok = ik(fz, A_GRID, SHOULDER_Z)
        good = ok & (margin(q) > 0.02)
        if good.any():
            k = np.flatnonzero(good)[np.argmin(np.abs(A_GRID[good] - a_want))]
            qa = q[k]
        else:
            qa = ik(fz, a_want, SHOULDER_Z)[0][0]
    else:
        qa = ik(fz, a_want, SHOULDER_Z)[0][0]
    qfull = np.array([q1, qa[0], qa[1], 0.0, qa[2], 0.0])
    return np.clip(R.arm_to_action(qfull), -1, 1)


def base_action(i, x_des, h_des, kx=2.0):
    bx, by, _ = env.base_pos[i].tolist()
    yaw = float(env.base_yaw[i])
    vw = np.clip(kx * np.array([x_des - bx, 0.0 - by]), -0.6, 0.6)
    c, s = math.cos(yaw), math.sin(yaw)
    vb = np.array([c * vw[0] + s * vw[1], -s * vw[0] + c * vw[1]])
    yerr = math.atan2(math.sin(math.pi - yaw), math.cos(math.pi - yaw))
    return np.array([vb[0] / P.vx_max, vb[1] / P.vy_max, np.clip(2.0 * yerr, -1, 1),
                     R.height_to_action(float(np.clip(h_des, *P.height_range)))]).clip(-1, 1)


def contacts(i):
    """Names of the geom pairs in contact in env i (not the floor's with the object)."""
    m = env.models[i]
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, env.state[i], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(m, d)
    out = []
    for c in d.contact[: d.ncon]:
        pair = (m.geom(c.geom1).name, m.geom(c.geom2).name)
        if "object_casing_0" not in pair and pair not in out:
            out.append(pair)
    return out


env.reset_with(None)  # the task's own start distribution: distance, yaw and arm noise, friction, mass
START = dict(robot_pose=torch.cat([env.base_pos[:, :2], env.base_yaw[:, None]], 1).clone(), arm_q=env.arm_q.clone(),
             friction=env.obj_friction.clone(), mass=env.obj_mass.clone(), contact_index=env.target_idx.clone())


def arm_force_limit(i):
    """Largest force (N) the arm's joint torque limits allow at env i's hook corner along the
    handle's opening direction (the door's arc tangent at its current angle), gravity being
    compensated; and the force the door needs there (closing torque / handle lever)."""
    m = env.models[i]
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, env.state[i], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(m, d)
    c, cy = corner_world(i)
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, None, np.array([c[0], cy, c[1]]), m.body("ee").id)
    q = float(env.door_angle[i])
    v = handle0[i, [0, 2]] - hinge_xz[i]
    t = np.array([-v[0] * math.sin(q) + v[1] * math.cos(q), -v[0] * math.cos(q) - v[1] * math.sin(q)])
    t /= np.linalg.norm(t)
    tau = jacp[:, env.info.arm_dof].T @ np.array([t[0], 0.0, t[1]])  # joint torques per newton
    with np.errstate(divide="ignore"):
        fmax = float(np.min(np.asarray(P.torque_limits) / np.abs(tau)))
    return fmax, float(closing_torque(q) / lever)


def _num(x):
    return None if x is None or math.isnan(x) else x


def run_variant(name, v):
    A = math.radians(v["A"])
    hold = math.radians(args.hold_deg) if v["hold"] == "arg" else None
    env.reset_with(None, **START)  # the same sampled start for every variant
    zb = handle0[:, 2]
    xoff = v["xoff"] if v["xoff"] is not None else bar_gap / 2  # level J: the finger in the gap's middle
    p_ins = np.stack([face_x + xoff, zb + v["dz"]], 1)  # corner at the end of the insertion
    p_pre = np.stack([face_x + xoff, zb + 0.12], 1)
    p_up = np.stack([face_x + 0.20, zb + 0.20], 1)
    reach = [reach_pose(p_ins[i], A) for i in range(N)]
    bx_reach = np.array([r[1] for r in reach])
    h_reach = np.array([r[2] for r in reach])
    plans = [pull_plan(lambda q, i=i: door_point(p_ins[i], q, i), A) for i in range(N)]
    if args.trace:
        qs, rows = plans[0]
        print(f"  [{name} plan] " + " ".join(f"{math.degrees(q):.0f}:{math.degrees(r[0]):.0f}/{r[1]:.2f}/{r[2]:.2f}"
                                           for q, r in zip(qs, rows)))
    start = [corner_world(i)[0] for i in range(N)]
    a0 = np.array([hook_pitch(i) for i in range(N)])
    phase = np.zeros(N, dtype=int)
    t_phase = np.zeros(N, dtype=int)
    frozen = np.zeros((N, 6))
    trim, hold_base = np.zeros(N), np.zeros((N, 2))
    forces = [{} for _ in range(N)]
    targets = np.zeros((N, 2))
    stats = {p: dict(steps=np.zeros(N), lim=np.zeros(N), low=np.zeros(N), ezmin=np.full(N, np.inf),
                     end=[None] * N) for p in PHASES}
    collided = np.zeros(N, dtype=bool)
    qmax = np.zeros(N)
    groups = np.zeros((N, 3))
    hook_pen = np.zeros(N)
    record = [None] * N  # each env's first finished episode (the env resets it at once)
    live = np.ones(N, dtype=bool)

    def snapshot(i):
        q = float(env.door_angle[i])
        dist = float(env.goal_err[i].norm())
        bar = door_point(handle0[i, [0, 2]], q, i)
        return dict(door_deg=math.degrees(q), handle_dist=dist, success=bool(dist < env.success_radius and not collided[i]),
                    collision=bool(collided[i]), ee_z=float(env.ee_pos[i, 2]), corner_above_bar=float(corner_world(i)[0][1] - bar[1]))

    for t in range(T):
        act = np.zeros((N, 10))
        for i in np.flatnonzero(live):
            q = float(env.door_angle[i])
            ph, tp = PHASES[phase[i]], t_phase[i]
            if ph == "approach":  # up and in front of the handle, then above it, tilting on the way
                s = min(1.0, tp / (T_APPROACH / 2))
                s2 = min(1.0, max(0.0, tp - T_APPROACH / 2) / (T_APPROACH / 2))
                tgt = start[i] + s * (p_up[i] - start[i]) + s2 * (p_pre[i] - p_up[i])
                a = a0[i] + s * (A - a0[i])
                arm = arm_action(i, tgt, a)
                base = base_action(i, bx_reach[i], h_reach[i])
            elif ph == "insert":  # straight down along the door face
                s = min(1.0, tp / (T_INSERT * 0.75))
                tgt = p_pre[i] + s * (p_ins[i] - p_pre[i])
                arm = arm_action(i, tgt, A, a_free=False)
                frozen[i] = arm
                base = base_action(i, bx_reach[i], h_reach[i])
            elif ph == "pull":
                if v["pull"] == "base":  # arm frozen, the base backs off and crouches
                    arm, tgt = frozen[i], corner_world(i)[0]
                    base = base_action(i, bx_reach[i] + 0.01 * tp, P.height_range[0])
                    base[0] = np.clip(base[0], -1, 1)
                else:  # the corner dragged along the handle's arc, `lead` ahead of the door
                    qc = min(q + v["lead"], math.pi / 2 + 0.1 if hold is None else hold)
                    tgt = door_point(p_ins[i], qc, i)
                    a, bx, h = plan_at(plans[i], qc)
                    arm = arm_action(i, tgt, a)
                    base = base_action(i, bx, h)
            elif hold is None:  # keep pulling: the corner at its arc point past 90 deg
                qh = math.pi / 2 + 0.1
                tgt = door_point(p_ins[i], qh, i)
                a, bx, h = plan_at(plans[i], qh)
                arm = arm_action(i, tgt, a)
                base = base_action(i, bx, h)
            else:  # hold: the bar in the J under the shaft, the shaft parallel to the door's face
                a = math.pi / 2 - hold  # level with the (nearly horizontal) door
                if tp == 0:
                    trim[i] = 0.0
                    c0 = door_point(handle0[i, [0, 2]], hold, i) + grip_offset(a)
                    hold_base[i] = reach_pose(c0, a)[1:]
                trim[i] = float(np.clip(trim[i] + 0.01 * (hold - q), -0.2, 0.2))  # integral: door low -> lower the hook
                tgt = door_point(handle0[i, [0, 2]], hold + trim[i], i) + grip_offset(a)
                arm = arm_action(i, tgt, a)
                base = base_action(i, *hold_base[i])
            act[i, :4], act[i, 4:] = base, arm
            targets[i] = tgt
        _, _, _, ex = env.step(torch.tensor(act, dtype=torch.float32))
        if args.trace and t % args.trace == 0 and live[0]:
            c, cy = corner_world(0)
            print(f"  [{name} t={t} {PHASES[phase[0]]}] door {math.degrees(float(env.door_angle[0])):5.1f} "
                  f"corner ({c[0]:.3f}, {cy:.3f}, {c[1]:.3f}) target ({targets[0, 0]:.3f}, {targets[0, 1]:.3f}) "
                  f"pitch {math.degrees(hook_pitch(0)):5.0f} base {np.round(env.base_pos[0].numpy(), 3)} "
                  f"yaw {float(env.base_yaw[0]):.2f} ee_z {float(env.ee_pos[0, 2]):.2f} contacts {contacts(0)}")
        ended = np.zeros(N, dtype=bool)
        for k, i in enumerate(ex["episodes"]["env_ids"].tolist()):
            if live[i]:
                ep = ex["episodes"]
                record[i] = {"outcome": OUTCOMES[int(ep["outcome"][k])], "step": t,
                             "final_distance": float(ep["final_distance"][k]),
                             "joint_limit_fraction": float(ep["joint_limit_fraction"][k]),
                             "completion_time": _num(float(ep["completion_time"][k]))}
                ended[i] = True
        collided[live] |= env.contact.numpy()[live]
        groups[live] += ex["reward_groups"].double().numpy()[live]
        ok = live & ~ended  # envs whose state is still this episode's (an ended one was reset)
        ee_z = env.ee_pos[:, 2].numpy()
        hook_pen[ok] += HOOK_W * DT * (np.exp(np.clip(HOOK_MIN - ee_z[ok], 0, None)) - 1)  # rewards.hook_height
        lim = env.joint_limit_fraction().numpy()
        qmax[ok] = np.maximum(qmax[ok], env.door_angle.numpy()[ok])
        for i in np.flatnonzero(live):
            st = stats[PHASES[phase[i]]]
            if ok[i] and t == T - 2:  # the last state of the episode (the last step resets it)
                forces[i]["end"] = arm_force_limit(i)
            if ok[i]:
                st["steps"][i] += 1
                st["lim"][i] += lim[i]
                st["low"][i] += ee_z[i] < HOOK_MIN
                st["ezmin"][i] = min(st["ezmin"][i], ee_z[i])
                st["end"][i] = snapshot(i)
            t_phase[i] += 1
            q = float(env.door_angle[i])
            nxt = None
            if PHASES[phase[i]] == "approach" and t_phase[i] >= T_APPROACH:
                nxt = 1
            elif PHASES[phase[i]] == "insert" and t_phase[i] >= T_INSERT:
                nxt = 2
            elif PHASES[phase[i]] == "pull" and (t_phase[i] >= T_PULL_MAX or q > (math.radians(86) if hold is None else hold - 0.01)):
                nxt = 3
            if nxt is not None:
                if nxt in (2, 3):  # the arm's force limit along the door's arc, at insertion and at the hold
                    forces[i][PHASES[nxt - 1]] = arm_force_limit(i)
                phase[i], t_phase[i] = nxt, 0
        live &= ~ended
        if not live.any():
            break
    rows = []
    for i in range(N):
        ep_i = record[i]
        phases = {}
        for p in PHASES:
            st = stats[p]
            n = st["steps"][i]
            if n == 0:
                continue
            phases[p] = dict(st["end"][i], steps=int(n), joint_limit_fraction=float(st["lim"][i] / n),
                             hook_low_fraction=float(st["low"][i] / n), ee_z_min=float(st["ezmin"][i]))
        rows.append({"env": i, "friction": float(START["friction"][i]), "phases": phases, "max_door_deg": math.degrees(qmax[i]),
                     "episode": ep_i, "arm_force_N": {p: {"max": round(f[0], 1), "needed": round(f[1], 1)} for p, f in forces[i].items()},
                     "reward_groups": dict(zip(env.group_names, groups[i].round(2).tolist())),
                     "hook_height_penalty": float(hook_pen[i])})
    return rows


results = {"geometry": geom, "steps": T, "envs": N, "seed": args.seed, "variants": {}}
for name in args.variants:
    results["variants"][name] = dict(VARIANTS[name], rows=run_variant(name, VARIANTS[name]))
env.close()

if args.json:
    print(json.dumps(results, indent=1))
else:
    g = geom
    print(f"{g['dishwasher']} (env 0) -- hook: tip reaches {100 * g['hook_tip_reach_m']:.1f} cm from the finger axis, finger radius "
          f"{100 * g['finger_radius_m']:.1f} cm -> a level J needs {100 * g['level_j_needs_m']:.1f} cm behind the bar; "
          f"gap door face-bar {100 * g['bar_gap_m']:.1f} cm (bar radius {100 * g['bar_radius_m']:.1f} cm)")
    print(f"door: spring {g['door_stiffness']:.1f} N m/rad, preload {g['preload_rad']:.2f} rad, {g['door_mass_kg']:.1f} kg; "
          "closing torque (N m) / handle force (N) at " + ", ".join(
              f"{d} deg {g['closing_torque_Nm'][d]:.1f}/{g['handle_force_N'][d]:.0f}" for d in g["closing_torque_Nm"])
          + f"; success needs the door >= {g['success_angle_deg']} deg")
    print(f"arm torque limits {g['arm_torque_limits_Nm']} N m, base force {g['base_force_N']:.0f} N")
    hdr = (f"{'variant':9s} {'env':>3s} {'phase':9s} {'steps':>5s} {'door':>6s} {'dist':>5s} {'succ':>4s} {'coll':>4s} "
           f"{'jlim':>5s} {'low':>5s} {'ee_z':>6s} {'ee_min':>6s} {'c-bar':>6s}")
    print(hdr)
    for name, res in results["variants"].items():
        for r in res["rows"]:
            for p, s in r["phases"].items():
                print(f"{name:9s} {r['env']:3d} {p:9s} {s['steps']:5d} {s['door_deg']:6.1f} {s['handle_dist']:5.2f} "
                      f"{'yes' if s['success'] else 'no':>4s} {'yes' if s['collision'] else 'no':>4s} "
                      f"{s['joint_limit_fraction']:5.2f} {s['hook_low_fraction']:5.2f} {s['ee_z']:6.3f} {s['ee_z_min']:6.3f} "
                      f"{s['corner_above_bar']:6.3f}")
    print("end of episode:")
    for name, res in results["variants"].items():
        for r in res["rows"]:
            ep = r["episode"] or {}
            rg = r["reward_groups"]
            print(f"{name:9s} env {r['env']} friction {r['friction']:.2f}: outcome {ep.get('outcome', 'none')} "
                  f"max_door {r['max_door_deg']:.1f} deg final_distance {ep.get('final_distance', float('nan')):.3f} "
                  f"joint_limit_fraction {ep.get('joint_limit_fraction', float('nan')):.3f} "
                  f"completion_time {ep.get('completion_time') if ep.get('completion_time') is not None else float('nan'):.2f} s | "
                  f"task {rg['task']:.1f} exploration {rg['exploration']:.1f} regularisation {rg['regularisation']:.1f} "
                  f"(hook height {r['hook_height_penalty']:.1f})")
    print("arm force limit along the door's arc at the hook corner (joint torque limits) vs the force the door needs:")
    for name, res in results["variants"].items():
        r = res["rows"][0]
        print(f"{name:9s} env 0: " + ", ".join(f"{'end of ' + p if p != 'end' else 'episode end'} {f['max']:.0f} N vs {f['needed']:.0f} N"
                                               for p, f in r["arm_force_N"].items()))
    print("summary:")
    for name, res in results["variants"].items():
        rows = res["rows"]
        succ = sum(1 for r in rows if (r["episode"] or {}).get("outcome") == "success")
        last = [list(r["phases"].values())[-1] for r in rows]
        print(f"{name:9s} success {succ}/{len(rows)} max_door_deg {np.mean([r['max_door_deg'] for r in rows]):.1f} "
              f"final_door_deg {np.mean([s['door_deg'] for s in last]):.1f} final_ee_z {np.mean([s['ee_z'] for s in last]):.3f} "
              f"hook_height_penalty {np.mean([r['hook_height_penalty'] for r in rows]):.1f} "
              f"task_reward {np.mean([r['reward_groups']['task'] for r in rows]):.1f}")
