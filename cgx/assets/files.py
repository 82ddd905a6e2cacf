"""Deterministic writers: the same object gives the same bytes, so content hashes mean something.

``np.savez`` stamps the current time into its zip entries and trimesh's OBJ export may change its
header between versions; these writers fix both so that "same seed -> byte-identical outputs" holds.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def obj_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    """Wavefront OBJ (1-based faces), 7 decimals: 0.1 um, below anything physics cares about."""
    verts = np.round(np.asarray(vertices, dtype=np.float64), 7) + 0.0  # no "-0.0000000"
    lines = [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces, dtype=np.int64)]
    return "# cgx\n" + "\n".join(lines) + "\n"


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    Path(path).write_text(obj_text(vertices, faces))


def write_npz(path: Path, **arrays: np.ndarray) -> None:
    """Like ``np.savez`` but with fixed zip timestamps (byte-identical for equal arrays)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name in sorted(arrays):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_TIME)
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())


def write_json(path: Path, data: Any) -> None:
    Path(path).write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def files_hash(folder: Path, names: list[str]) -> str:
    """sha256 over (name, content) of the given files, in sorted name order."""
    h = hashlib.sha256()
    for name in sorted(names):
        h.update(name.encode() + b"\0")
        h.update((Path(folder) / name).read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def text_hash(data: Any) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()
