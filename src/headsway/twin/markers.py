"""A synthetic trial's markers: the nine labelled points of the lab's marker set placed
on the body's segments from their angles (the inverse of the data layer's
kinematics)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Geometry", "markers_from_angles"]


@dataclass(frozen=True)
class Geometry:
    """A subject's body and marker geometry (m, lab frame at upright posture)."""

    leg_m: float
    trunk_m: float
    chest_offsets: np.ndarray  # (3, 3) in the trunk frame, from the hip
    head_offsets: np.ndarray  # (3, 3) in the head frame, from the neck pivot
    knee_offsets: np.ndarray  # (2, 3) in the leg frame, from the ankle
    posture_deg: tuple[float, float, float]  # legs, trunk, head mean angles

    @classmethod
    def draw(cls, rng: np.random.Generator) -> Geometry:
        leg = 0.8543 * (1 + 0.05 * rng.standard_normal())
        trunk = 0.5011 * (1 + 0.06 * rng.standard_normal())
        chest = np.array([[0.12, 0.0, 0.70], [0.10, 0.09, 0.62], [0.10, -0.09, 0.62]])
        chest[:, 2] *= trunk
        chest += 0.01 * rng.standard_normal((3, 3))
        # a headband: forehead and the two sides of the back of the head (~20 cm apart)
        head = np.array([[0.10, 0.0, 0.15], [-0.10, 0.07, 0.15], [-0.10, -0.07, 0.15]])
        head += 0.01 * rng.standard_normal((3, 3))
        knee = np.array([[0.05, 0.05, 0.55], [0.05, -0.05, 0.55]])
        knee[:, 2] *= leg
        posture = (
            2.0 + rng.standard_normal(),
            -3.0 + 2 * rng.standard_normal(),
            8.0 + 3 * rng.standard_normal(),
        )
        return cls(leg, trunk, chest, head, knee, posture)


def _ry(a: np.ndarray) -> np.ndarray:
    """Rotations about +y by angles a (rad): (n, 3, 3)."""
    c, s = np.cos(a), np.sin(a)
    R = np.zeros((a.size, 3, 3))
    R[:, 0, 0] = c
    R[:, 0, 2] = s
    R[:, 1, 1] = 1.0
    R[:, 2, 0] = -s
    R[:, 2, 2] = c
    return R


def markers_from_angles(geo: Geometry, legs_deg, trunk_deg, head_deg) -> np.ndarray:
    """Marker positions (n, 9, 3) in mm from absolute segment angles (deg)."""
    aL, aT, aH = (np.radians(np.asarray(x)) for x in (legs_deg, trunk_deg, head_deg))
    RL, RT, RH = _ry(aL), _ry(aT), _ry(aH)
    hip = geo.leg_m * np.stack([np.sin(aL), np.zeros_like(aL), np.cos(aL)], axis=1)
    neck = hip + geo.trunk_m * np.stack([np.sin(aT), np.zeros_like(aT), np.cos(aT)], axis=1)
    out = np.empty((aL.size, 9, 3))
    out[:, 0:3] = neck[:, None, :] + np.einsum("nij,kj->nki", RH, geo.head_offsets)
    out[:, 3:6] = hip[:, None, :] + np.einsum("nij,kj->nki", RT, geo.chest_offsets)
    out[:, 6] = hip
    out[:, 7:9] = np.einsum("nij,kj->nki", RL, geo.knee_offsets)
    return out * 1000.0
