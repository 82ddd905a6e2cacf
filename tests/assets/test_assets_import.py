"""`cgx assets import` on meshes the tests generate, and every kind of bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from cgx.assets.checks import candidate_stats, settle
from cgx.assets.library import load_set
from cgx.cli import app

runner = CliRunner()


def _chair_mesh(unit: float = 1.0):
    """A non-convex union of boxes (seat, four legs, backrest) in y-up coordinates, one watertight mesh."""
    import manifold3d as m3

    from cgx.assets.geometry import manifold_to_trimesh

    C = m3.Manifold.cube
    parts = [C((0.40, 0.04, 0.40), True).translate((0, 0.45, 0))]
    parts += [C((0.04, 0.45, 0.04), True).translate((x, 0.225, z)) for x in (-0.18, 0.18) for z in (-0.18, 0.18)]
    parts += [C((0.40, 0.35, 0.03), True).translate((0, 0.645, -0.185))]
    m = manifold_to_trimesh(m3.Manifold.batch_boolean(parts, m3.OpType.Add))
    m.apply_scale(unit)
    return m


def _import(args, out: Path):
    return runner.invoke(app, ["assets", "import", *map(str, args), "--out", str(out)])


def _one_line_error(res, needle: str):
    assert res.exit_code == 2, res.output
    text = (res.stderr if hasattr(res, "stderr") else res.output).strip()
    assert len(text.splitlines()) == 1, text
    assert "error:" in text and needle in text, text


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """OBJ (in mm, y up) and STL (metres, y up) of the non-convex chair, and a 2-part GLB scene."""
    import trimesh

    d = tmp_path_factory.mktemp("meshes")
    _chair_mesh(1000.0).export(d / "chair_mm.obj")
    _chair_mesh(1.0).export(d / "chair_m.stl")
    scene = trimesh.Scene()
    seat = trimesh.creation.box((0.5, 0.5, 0.04))
    seat.apply_translation((0, 0, 0.46))
    scene.add_geometry(seat, geom_name="top")
    for i, (x, y) in enumerate([(-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2)]):
        leg = trimesh.creation.cylinder(radius=0.02, height=0.44, sections=24)
        leg.apply_translation((x, y, 0.22))
        scene.add_geometry(leg, geom_name=f"leg{i}")
    scene.export(d / "stool.glb")
    out = tmp_path_factory.mktemp("assets")
    res = _import([d / "chair_mm.obj", "--set", "mine", "--scale", "0.001", "--up", "y", "--mass", "2.5"], out)
    assert res.exit_code == 0, res.output
    res = _import([d / "chair_m.stl", "--set", "mine", "--height", "0.9", "--up", "y"], out)
    assert res.exit_code == 0, res.output
    res = _import([d / "stool.glb", "--set", "mine", "--name", "stool"], out)
    assert res.exit_code == 0, res.output
    return d, out


def test_imports_are_valid_objects(imported):
    _, out = imported
    objs = {o.name: o for o in load_set(out, "mine")}
    assert set(objs) == {"chair_mm", "chair_m", "stool"}
    # scaling, up axis and placement
    lo, hi = np.asarray(objs["chair_mm"].meta["bbox"])
    assert np.isclose(hi[2] - lo[2], 0.82, atol=1e-4) and np.isclose(lo[2], 0.0)  # mm -> m, y up -> z up
    assert np.allclose((lo[:2] + hi[:2]) / 2, 0.0, atol=1e-6)
    lo, hi = np.asarray(objs["chair_m"].meta["bbox"])
    assert np.isclose(hi[2] - lo[2], 0.9, atol=1e-4)
    assert objs["chair_mm"].mass == 2.5 and objs["chair_m"].mass == 3.0
    assert objs["stool"].meta["params"]["parts"] == 5
    for o in objs.values():
        assert o.meta["params"]["hulls"] >= 5  # non-convex chair: decomposed, not one hull
        r = settle(o, 2.0)
        assert r["tilt_deg"] < 1.0 and r["drift_m"] < 0.01, (o.name, r)
        s = candidate_stats(o, (0.05, 1.0))
        assert s["count"] == 25 and s["max_surface_dist"] < 0.002 and s["in_band"] == 25, (o.name, s)
        assert s["outward"] == 25 and s["spread"] >= 20, (o.name, s)


def test_folder_is_one_multi_part_object(imported, tmp_path):
    import trimesh

    folder = tmp_path / "side_table"
    folder.mkdir()
    top = trimesh.creation.box((0.6, 0.4, 0.03))
    top.apply_translation((0, 0, 0.5))
    top.export(folder / "top.stl")
    for i, (x, y) in enumerate([(-0.25, 0.0), (0.2, -0.15), (0.2, 0.15)]):
        leg = trimesh.creation.box((0.04, 0.04, 0.5))
        leg.apply_translation((x, y, 0.25))
        leg.export(folder / f"leg{i}.ply")
    res = _import([folder, "--set", "tables"], tmp_path / "assets")
    assert res.exit_code == 0, res.output
    (o,) = load_set(tmp_path / "assets", "tables")
    assert o.name == "side_table" and o.meta["params"]["parts"] == 4
    assert sorted(o.meta["params"]["source"]) == ["leg0.ply", "leg1.ply", "leg2.ply", "top.stl"]
    r = settle(o, 2.0)
    assert r["tilt_deg"] < 1.0 and r["drift_m"] < 0.01, r


def test_bad_inputs_fail_in_one_line_and_leave_the_set(imported, tmp_path):
    d, out = imported
    manifest = (out / "mine" / "manifest.json").read_bytes()
    listing = sorted(p.name for p in (out / "mine").iterdir())
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "garbage.stl").write_bytes(bytes(range(256)) * 3)
    (bad / "notes.txt").write_text("hello")
    (bad / "empty.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    (bad / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    dusty = bad / "dusty"
    dusty.mkdir()
    import trimesh

    trimesh.creation.box((0.4, 0.4, 0.8)).export(dusty / "body.stl")
    speck = trimesh.creation.box((1e-6, 1e-6, 1e-6))
    speck.apply_translation((0.1, 0.1, 0.2))
    speck.export(dusty / "speck.obj")
    cases = [
        (bad / "missing.obj", "no such file"),
        (bad / "garbage.stl", "not a mesh"),
        (bad / "notes.txt", "not a mesh file"),
        (bad / "empty.obj", "empty mesh"),
        (bad / "flat.obj", "degenerate mesh"),
        (dusty, "MuJoCo rejects"),
    ]
    for path, needle in cases:
        args = [d / "chair_m.stl", path, "--set", "mine"]  # a good object first: all or nothing
        if path == dusty:
            args += ["--scale", "0.001"]
        res = _import(args, out)
        _one_line_error(res, needle)
        assert path.name in (res.stderr if hasattr(res, "stderr") else res.output)
        assert (out / "mine" / "manifest.json").read_bytes() == manifest
        assert sorted(p.name for p in (out / "mine").iterdir()) == listing
        assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_bad_options(imported):
    d, out = imported
    _one_line_error(_import([d / "chair_m.stl", "--set", "boxes"], out), "generated set")
    _one_line_error(_import([d / "chair_m.stl", "--set", "x", "--height", "1", "--scale", "2"], out), "not both")
    _one_line_error(_import([d / "chair_m.stl", "--set", "x", "--up", "q"], out), "--up")
    _one_line_error(_import([d / "chair_m.stl", "--set", "x", "--mass", "-1"], out), "--mass")
    assert not (out / "x").exists()


def test_list_and_show(imported, small_assets):
    _, out = imported
    res = runner.invoke(app, ["assets", "list", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert [s["set"] for s in data["sets"]] == ["mine"] and data["sets"][0]["objects"] == 3
    res = runner.invoke(app, ["assets", "show", "mine/stool", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["candidates"]["count"] == 25 and Path(info["files"]["preview"]).exists()
    res = runner.invoke(app, ["assets", "show", "mine/stool", "--out", str(out)])
    assert res.exit_code == 0 and "candidates: 25" in res.stdout
    _one_line_error(runner.invoke(app, ["assets", "show", "mine/nope", "--out", str(out)]), "no such object")
    _one_line_error(runner.invoke(app, ["assets", "show", "nothing", "--out", str(out)]), "SET/OBJECT")
    # generated sets report whether they match the config
    cfg, root = small_assets
    res = runner.invoke(app, ["assets", "list", "--out", str(root), "--json"])
    rows = {s["set"]: s for s in json.loads(res.stdout)["sets"]}
    assert rows["boxes"]["kind"] == "generated" and rows["boxes"]["objects"] == 3
    assert rows["boxes"]["up_to_date"] is False  # built with a small count, not the shipped config


def test_build_cli_says_up_to_date(tmp_path):
    args = ["--set", "assets.sets.boxes.count=2", "assets", "build", "--out", str(tmp_path), "--only", "boxes"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0 and "boxes: built" in res.stdout, res.output
    res = runner.invoke(app, args)
    assert res.exit_code == 0 and "up to date" in res.stdout and "nothing to do" in res.stdout, res.output
    res = runner.invoke(app, args + ["--force", "--json"])
    assert json.loads(res.stdout)["sets"] == {"boxes": "built"}
    _one_line_error(runner.invoke(app, ["assets", "build", "--out", str(tmp_path), "--only", "sofas"]), "sofas")
