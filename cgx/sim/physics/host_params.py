"""The randomised object parameters of per-env host MuJoCo models: what every backend keeps, since
the resets write each env's friction and masses into its own model copy (a render and a
checkpoint read them there)."""

from __future__ import annotations

import numpy as np


class HostObjectParams:
    """Mixin over ``self.models`` (one MjModel per env): the randomisation's writes and a
    checkpoint's copies of them."""

    models: list

    def bind_object_params(self, body_index, geom_index: list) -> None:
        """Which entries :meth:`write_object_params` writes: ``body_index`` into body_mass and
        body_inertia (the same bodies in every env), ``geom_index[i]`` into env i's sliding friction.
        Numpy views of each model's arrays are made once here: an MjModel attribute access builds a
        new array object each time."""
        self._body_index = body_index
        self._views = [(m.geom_friction[:, 0], m.body_mass, m.body_inertia, g) for m, g in zip(self.models, geom_index)]

    def write_object_params(self, ids: np.ndarray, friction: np.ndarray, masses: np.ndarray,
                            inertias: np.ndarray) -> None:
        """Env ``ids[k]`` gets ``friction[k]`` on its object geoms and ``masses[k]``,
        ``inertias[k]`` on the bound bodies. The one per-env loop outside MuJoCo: each env's MjModel
        is a separate C struct, so the writes cannot be batched; one write each per env."""
        b = self._body_index
        for k, i in enumerate(ids.tolist()):
            fv, mv, iv, g = self._views[i]
            fv[g] = friction[k]
            mv[b] = masses[k]
            iv[b] = inertias[k]

    def object_params(self) -> dict:
        """Copies of every env's randomised values (a checkpoint carries them)."""
        b = self._body_index
        return {"friction": [fv[g].copy() for fv, _, _, g in self._views],
                "mass": np.stack([mv[b] for _, mv, _, _ in self._views]),
                "inertia": np.stack([iv[b] for _, _, iv, _ in self._views])}

    def load_object_params(self, d: dict) -> None:
        b = self._body_index
        for (fv, mv, iv, g), f, m, i in zip(self._views, d["friction"], d["mass"], d["inertia"]):
            fv[g], mv[b], iv[b] = f, m, i
