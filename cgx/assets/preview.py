"""Headless preview images: the object's visual mesh with its contact candidates as red markers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

# matplotlib (about 1 s to import) only when a preview is drawn.

MAX_FACES = 20000  # draw at most this many triangles (imported meshes can be huge)


def write_preview(path: Path, vertices: np.ndarray, faces: np.ndarray, points: np.ndarray,
                  normals: np.ndarray, title: str) -> None:
    """Two views (front-left, back-right) with normals as short red strokes. Deterministic bytes:
    no timestamps in the PNG metadata."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    faces = np.asarray(faces)
    if len(faces) > MAX_FACES:
        faces = faces[np.linspace(0, len(faces) - 1, MAX_FACES).astype(int)]
    tri = np.asarray(vertices)[faces]
    lo, hi = np.asarray(vertices).min(0), np.asarray(vertices).max(0)
    centre, half = (lo + hi) / 2, max((hi - lo).max() / 2, 1e-3)
    # simple Lambert shading from a fixed light so shapes read without a renderer
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    light = np.array([0.4, 0.3, 0.85]) / np.linalg.norm([0.4, 0.3, 0.85])
    shade = 0.55 + 0.45 * np.abs(n @ light)
    base = np.array([0.72, 0.62, 0.50])
    colors = np.clip(shade[:, None] * base, 0, 1)

    fig = plt.figure(figsize=(8, 4), dpi=80)
    for k, (elev, azim) in enumerate([(20, -60), (25, 120)]):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d", computed_zorder=False)
        ax.add_collection3d(Poly3DCollection(tri, facecolors=colors, edgecolors="none", alpha=0.6, zorder=1))
        p = np.asarray(points)
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], c="red", s=14, depthshade=False, zorder=3)
        e = p + 0.05 * np.asarray(normals)
        for a, b in zip(p, e):
            ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color="red", lw=0.8, zorder=3)
        for setlim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
            setlim(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
        ax.tick_params(labelsize=6)
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
