"""Segment angles from markers (docs/conventions.md section 1; sagittal plane, deg, forward +).

* legs  ``a_LS``: the line from the ankle axis (the lab origin, on the platform's
  rotation axis) to the hip marker (7);
* trunk ``a_TS``: the line from the hip marker to the upper-chest markers' centroid (4-6);
* head  ``a_HS``: pitch of the rigid body of the head markers (1-3), by the least-squares
  rotation (Kabsch / Soederkvist-Wedin) onto the subject's own quiet-stance posture;
* head-to-trunk ``a_HT = a_HS - a_TS``.

A forward (anterior) rotation of a segment's upper end is a rotation about the lab's
+y axis (y left): ``R_y(a)`` takes ``(0, 0, 1)`` to ``(sin a, 0, cos a)``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["head_pitch_deg", "kabsch", "legs_deg", "legs_frontal_deg", "trunk_deg"]


def legs_deg(hip_mm: np.ndarray) -> np.ndarray:
    """Legs angle (deg) of hip-marker positions, shape (n, 3)."""
    return np.degrees(np.arctan2(hip_mm[:, 0], hip_mm[:, 2]))


def legs_frontal_deg(hip_mm: np.ndarray) -> np.ndarray:
    """Sideways lean of the legs (deg, to the left +), the frontal-plane counterpart of
    :func:`legs_deg`: ``atan2(y_hip, z_hip)``.  Not a model angle; the angles stage
    checks with it that the sway answers the tilt forward, not sideways."""
    return np.degrees(np.arctan2(hip_mm[:, 1], hip_mm[:, 2]))


def trunk_deg(hip_mm: np.ndarray, chest_mm: np.ndarray) -> np.ndarray:
    """Trunk angle (deg): hip marker (n, 3) to the chest markers' centroid (n, k, 3)."""
    d = chest_mm.mean(axis=1) - hip_mm
    return np.degrees(np.arctan2(d[:, 0], d[:, 2]))


def kabsch(ref: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Rotations (n, 3, 3) minimising ``sum |(p - p_c) - R (r - r_c)|^2`` per sample.

    Parameters
    ----------
    ref
        Reference marker positions, shape (k, 3), k >= 3 not collinear.
    pts
        Marker positions per sample, shape (n, k, 3).
    """
    r = ref - ref.mean(axis=0)
    p = pts - pts.mean(axis=1, keepdims=True)
    H = r.T @ p  # cross-covariance ref -> sample, (n, 3, 3)
    U, _, Vt = np.linalg.svd(H)
    # R = V D U^T with D = diag(1, 1, sign det(U V^T)): a rotation, never a reflection
    V = Vt.transpose(0, 2, 1).copy()
    V[:, :, 2] *= np.sign(np.linalg.det(U) * np.linalg.det(Vt))[:, None]
    return V @ U.transpose(0, 2, 1)


def head_pitch_deg(head_mm: np.ndarray, quiet: slice | np.ndarray) -> np.ndarray:
    """Head-in-space pitch (deg) relative to the mean quiet-stance posture.

    Parameters
    ----------
    head_mm
        Head marker positions, shape (n, 3, 3).
    quiet
        Samples of quiet stance (before the stimulus) defining the reference posture.
    """
    ref = head_mm[quiet].mean(axis=0)
    if np.linalg.matrix_rank(ref - ref.mean(axis=0), tol=1.0) < 2:
        raise ValueError("the head markers are (nearly) collinear: no rigid-body pitch")
    R = kabsch(ref, head_mm)
    return np.degrees(np.arctan2(R[:, 0, 2], R[:, 2, 2]))
