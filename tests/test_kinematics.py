"""Rigid-body angles against rotations built by hand (their independent truth)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from headsway.data.kinematics import head_pitch_deg, kabsch


def _rotations(rng, n):
    """n random proper rotations (QR of Gaussian matrices, det fixed to +1)."""
    q, r = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    q *= np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]
    q[np.linalg.det(q) < 0, :, 0] *= -1
    return q


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 6), st.integers(1, 40))
def test_kabsch_recovers_a_known_rotation(seed, k, n):
    rng = np.random.default_rng(seed)
    ref = rng.normal(scale=50.0, size=(k, 3))
    R = _rotations(rng, n)
    shift = rng.normal(scale=500.0, size=(n, 1, 3))
    pts = np.einsum("nij,kj->nki", R, ref) + shift
    got = kabsch(ref, pts)
    np.testing.assert_allclose(got, R, atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)


def test_kabsch_never_returns_a_reflection():
    # markers mirrored through a plane: the best proper rotation, det +1
    rng = np.random.default_rng(1)
    ref = rng.normal(size=(4, 3))
    mirrored = ref * np.array([1.0, 1.0, -1.0])
    R = kabsch(ref, mirrored[None])
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_allclose(R[0] @ R[0].T, np.eye(3), atol=1e-12)


def test_head_pitch_of_a_head_tilted_about_the_lab_y_axis():
    rng = np.random.default_rng(2)
    ref = np.array([[60.0, 0.0, 0.0], [-40.0, 50.0, 10.0], [-40.0, -50.0, 10.0]])
    pitch = np.concatenate([np.zeros(50), 2.0 * np.sin(np.linspace(0, 6, 200))])
    c, s = np.cos(np.radians(pitch)), np.sin(np.radians(pitch))
    Ry = np.zeros((pitch.size, 3, 3))
    Ry[:, 0, 0], Ry[:, 0, 2], Ry[:, 1, 1], Ry[:, 2, 0], Ry[:, 2, 2] = c, s, 1.0, -s, c
    head = np.einsum("nij,kj->nki", Ry, ref) + rng.normal(scale=200.0, size=(1, 1, 3))
    np.testing.assert_allclose(head_pitch_deg(head, slice(0, 50)), pitch, atol=1e-9)
