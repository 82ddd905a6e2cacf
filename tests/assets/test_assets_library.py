"""Building, caching and loading asset sets."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cgx.assets.library import build_sets, load_set, object_hash, read_manifest
from cgx.errors import CgxError

from assets_helpers import small_config


def test_second_build_does_nothing_and_force_rebuilds(tmp_path):
    cfg = small_config(boxes=2)
    assert build_sets(cfg, tmp_path, only=["boxes"], progress=False) == {"boxes": "built"}
    stamp = (tmp_path / "boxes" / "manifest.json").stat().st_mtime_ns
    assert build_sets(cfg, tmp_path, only=["boxes"], progress=False) == {"boxes": "up to date"}
    assert (tmp_path / "boxes" / "manifest.json").stat().st_mtime_ns == stamp
    assert build_sets(cfg, tmp_path, only=["boxes"], progress=False, force=True) == {"boxes": "built"}
    # a config change makes the set stale
    cfg.sets.boxes.count = 3
    assert build_sets(cfg, tmp_path, only=["boxes"], progress=False) == {"boxes": "built"}
    assert len(load_set(tmp_path, "boxes")) == 3
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp folders left


def test_tampered_object_is_rebuilt(tmp_path):
    cfg = small_config(boxes=2)
    build_sets(cfg, tmp_path, only=["boxes"], progress=False)
    xml = tmp_path / "boxes" / "box_000" / "object.xml"
    xml.write_text(xml.read_text().replace("0.8 0.005", "0.1 0.005"))
    assert object_hash(xml.parent) is None
    assert build_sets(cfg, tmp_path, only=["boxes"], progress=False) == {"boxes": "built"}
    assert object_hash(xml.parent) is not None


def test_same_seed_gives_identical_bytes(tmp_path):
    cfg = small_config(boxes=2, chairs_procedural=2, chairs_ikea_style=4, dishwasher=1)
    a, b = tmp_path / "a", tmp_path / "b"
    build_sets(cfg, a, progress=False)
    build_sets(cfg, b, progress=False, jobs=2)
    for set_name in ("boxes", "chairs-procedural", "chairs-ikea-style", "dishwasher"):
        for obj in (a / set_name).iterdir():
            if obj.is_dir():
                for f in obj.iterdir():
                    assert f.read_bytes() == (b / set_name / obj.name / f.name).read_bytes(), f
    # and a different seed differs
    cfg.sets.boxes.seed = 99
    build_sets(cfg, tmp_path / "c", only=["boxes"], progress=False)
    assert (a / "boxes/box_000/mesh.obj").read_bytes() != (tmp_path / "c/boxes/box_000/mesh.obj").read_bytes()


def test_load_set_contract(small_assets, available_sets):
    cfg, root = small_assets
    for set_name in available_sets:
        objs = load_set(root, set_name)
        assert len(objs) == getattr(cfg.sets, set_name.replace("-", "_")).count
        man = read_manifest(root / set_name)
        assert man["set"] == set_name and [o["name"] for o in man["objects"]] == [o.name for o in objs]
        for o in objs:
            assert o.points.shape == (25, 3) and o.normals.shape == (25, 3) and o.bodies.shape == (25,)
            assert o.points.dtype == np.float64 and o.normals.dtype == np.float64
            assert o.xml_path.exists() and o.mesh_path.exists() and (o.dir / "preview.png").exists()
            meta = json.loads((o.dir / "meta.json").read_text())
            assert meta["set"] == set_name and meta["kind"] in ("box", "chair", "dishwasher")
            assert np.asarray(meta["bbox"]).shape == (2, 3)
            assert meta["hash"] == object_hash(o.dir)
            if o.kind != "dishwasher":
                assert 2.0 <= o.mass <= 4.0


def test_load_set_not_built(tmp_path):
    with pytest.raises(CgxError, match="not built"):
        load_set(tmp_path, "boxes")


def test_failed_build_leaves_set_untouched(tmp_path, monkeypatch):
    cfg = small_config(boxes=2)
    build_sets(cfg, tmp_path, only=["boxes"], progress=False)
    before = (tmp_path / "boxes" / "manifest.json").read_bytes()
    import cgx.assets.library as lib

    real = lib.write_object

    def broken(spec, folder, ccfg, check=True):
        if spec.name == "box_002":
            raise ValueError("synthetic failure")
        return real(spec, folder, ccfg, check)

    monkeypatch.setattr(lib, "write_object", broken)
    cfg.sets.boxes.count = 3
    with pytest.raises(CgxError, match="box_002: synthetic failure"):
        build_sets(cfg, tmp_path, only=["boxes"], progress=False)
    assert (tmp_path / "boxes" / "manifest.json").read_bytes() == before
    assert len(load_set(tmp_path, "boxes")) == 2
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_ensure_built_builds_only_what_is_missing(tmp_path):
    from cgx.assets.library import ensure_built

    cfg = small_config(boxes=2, dishwasher=1)
    ensure_built(cfg, tmp_path, ["boxes"])
    assert len(load_set(tmp_path, "boxes")) == 2 and not (tmp_path / "dishwasher").exists()
    stamp = (tmp_path / "boxes" / "manifest.json").stat().st_mtime_ns
    ensure_built(cfg, tmp_path, ["boxes", "dishwasher"])
    assert (tmp_path / "boxes" / "manifest.json").stat().st_mtime_ns == stamp
    assert len(load_set(tmp_path, "dishwasher")) == 1


def test_a_sets_own_contact_height_band_replaces_the_shared_one(tmp_path):
    from cgx.assets.library import config_hash

    cfg = small_config(boxes=2)
    shared = config_hash(cfg, "boxes")
    build_sets(cfg, tmp_path / "a", only=["boxes"], progress=False)
    # (a box is one body with its origin on the floor: candidate z is height above the floor)
    z = np.concatenate([o.points[:, 2] for o in load_set(tmp_path / "a", "boxes")])
    assert z.max() > 0.27  # the shared band reaches the boxes' tops
    cfg.sets.boxes.contact_height_band = (0.15, 0.25)
    assert config_hash(cfg, "boxes") != shared
    build_sets(cfg, tmp_path / "b", only=["boxes"], progress=False)
    for o in load_set(tmp_path / "b", "boxes"):
        z = o.points[:, 2]
        assert len(z) == cfg.contacts.count and z.min() >= 0.15 - 1e-9 and z.max() <= 0.25 + 1e-9
    cfg.sets.boxes.contact_height_band = None
    assert config_hash(cfg, "boxes") == shared  # unset: hashes as before the key existed
