"""ObjectSpec -> standalone MJCF text (each object's ``object.xml``, which the sim loads).

The file loads with ``mujoco.MjModel.from_xml_path`` as is: a floor named ``floor``, the object's
root body ``object`` (free joint ``object_free`` for free objects), collision geoms with explicit
masses (so the total is exactly the sampled mass and inertia follows the geoms), and the visual mesh
as a non-colliding geom in group 2. Mesh files are referenced relative to the XML so the folder can
move.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np

from cgx.assets.geometry import ObjectSpec, Part

TIMESTEP = 0.005  # the design's physics dt


def fmt(values) -> str:
    return " ".join(f"{float(v) + 0.0:.9g}" for v in np.atleast_1d(values))


def mat2quat(r: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (w, x, y, z), w >= 0 (MuJoCo's convention)."""
    r = np.asarray(r, dtype=float)
    t = np.trace(r)
    if t > 0:
        s = np.sqrt(t + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def part_files(spec: ObjectSpec) -> dict[str, Part]:
    """File names of the convex mesh parts: ``part_<body>_<i>.obj`` -> Part."""
    out = {}
    for b in spec.bodies:
        for i, p in enumerate(b.parts):
            if p.kind == "mesh":
                out[f"part_{b.name}_{i:02d}.obj"] = p
    return out


def body_masses(spec: ObjectSpec) -> dict[str, float]:
    """The root body carries ``spec.mass`` unless a body states its own mass."""
    return {b.name: float(b.mass if b.mass is not None else spec.mass) for b in spec.bodies}


def _geom_xml(name: str, p: Part, mass: float, mesh_name: str | None, rgba: str) -> str:
    attrs = [f'name="{name}"', f'mass="{fmt(mass)}"', f'rgba="{rgba}"', 'group="3"']
    if p.kind == "mesh":
        attrs.insert(1, f'type="mesh" mesh="{mesh_name}"')
    else:
        size = p.size if p.kind == "box" else p.size[:2]
        attrs.insert(1, f'type="{p.kind}" size="{fmt(size)}" pos="{fmt(p.pos)}" quat="{fmt(mat2quat(p.rot))}"')
    return "<geom " + " ".join(attrs) + "/>"


def object_xml(spec: ObjectSpec, visual_files: dict[str, str] | None = None) -> str:
    """The MJCF text. Geom names: ``<body>_<role>_<i>`` (a single ``handle`` is named ``handle``).

    ``visual_files`` maps body name -> its visual mesh file (in that body's frame); default: the root
    body ``object`` shows ``mesh.obj``. Articulated objects give each moving body its own mesh.
    """
    visual_files = visual_files or {"object": "mesh.obj"}
    files = {id(p): f for f, p in part_files(spec).items()}
    masses = body_masses(spec)
    fr = f"{fmt(spec.friction)} 0.005 0.0001"
    lines = [
        f"<mujoco model={quoteattr(f'{spec.set}/{spec.name}')}>",
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{TIMESTEP}"/>',
        "  <default>",
        f'    <geom friction="{fr}" condim="3"/>',
        "  </default>",
        "  <asset>",
    ]
    for body, vf in sorted(visual_files.items()):
        vname = "visual" if body == "object" else f"visual_{body}"
        lines.append(f'    <mesh name="{vname}" file="{vf}" inertia="shell"/>')
    for f in sorted(files.values()):
        lines.append(f'    <mesh name="{f[:-4]}" file="{f}"/>')
    lines += [
        "  </asset>",
        "  <worldbody>",
        '    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>',
        f'    <geom name="floor" type="plane" size="0 0 0.05" friction="{fr}" rgba="0.8 0.8 0.8 1"/>',
    ]

    children: dict[str | None, list] = {}
    for b in spec.bodies:
        children.setdefault(b.parent, []).append(b)

    def emit(b, depth: int) -> None:
        ind = "  " * depth
        lines.append(f'{ind}<body name="{b.name}" pos="{fmt(b.pos)}">')
        j = b.joint
        if j is not None and j["type"] == "free":
            lines.append(f'{ind}  <freejoint name="{j["name"]}"/>')
        elif j is not None:
            lines.append(
                f'{ind}  <joint name="{j["name"]}" type="hinge" axis="{fmt(j["axis"])}" range="{fmt(j["range"])}" '
                f'limited="true" stiffness="{fmt(j["stiffness"])}" springref="{fmt(j.get("springref", 0.0))}" '
                f'damping="{fmt(j["damping"])}"/>'
            )
        vols = np.array([p.volume() for p in b.parts])
        counts: dict[str, int] = {}
        for p, v in zip(b.parts, vols):
            k = counts.get(p.role, 0)
            counts[p.role] = k + 1
            name = p.role if p.role == "handle" and k == 0 else f"{p.role}_{k}"
            mesh = files[id(p)][:-4] if p.kind == "mesh" else None
            lines.append(f"{ind}  " + _geom_xml(f"{b.name}_{name}" if name != "handle" else name, p,
                                                masses[b.name] * v / vols.sum(), mesh, "0.55 0.45 0.35 1"))
        if b.name in visual_files:
            vname = "visual" if b.name == "object" else f"visual_{b.name}"
            lines.append(f'{ind}  <geom name="{vname}" type="mesh" mesh="{vname}" contype="0" conaffinity="0" '
                         f'group="2" mass="0" rgba="0.7 0.6 0.5 1"/>')
        for c in children.get(b.name, []):
            emit(c, depth + 1)
        lines.append(f"{ind}</body>")

    for root in children[None]:
        emit(root, 2)
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)
