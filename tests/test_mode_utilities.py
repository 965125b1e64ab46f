"""The one home of mode labels, shape normalisation and degenerate-pair alignment (vp_model.results)."""

from __future__ import annotations

import numpy as np
import pytest

from vp_model.results import (
    LABEL_THRESHOLD,
    InputError,
    align_degenerate_modes,
    degenerate_clusters,
    label_mode,
    mode_labels,
    normalise_shape,
)


def _shape(x=0.0, y=0.0, z=0.0, n=4):
    return np.tile([x, y, z], (n, 1)) * np.arange(1, n + 1)[:, None]


def test_label_is_the_component_with_at_least_the_threshold_share():
    assert LABEL_THRESHOLD == 0.6
    assert label_mode(_shape(x=1.0)) == "bending-x"
    assert label_mode(_shape(y=-2.0)) == "bending-y"
    assert label_mode(_shape(z=1e-3)) == "axial"
    assert label_mode(_shape(x=0.78, y=0.62)) == "bending-x"  # x share 0.61
    assert label_mode(_shape(x=0.7, y=0.7)) == "mixed"
    assert label_mode(_shape(x=0.78, y=0.62), threshold=0.9) == "mixed"
    assert label_mode(np.zeros((3, 3))) == "mixed"
    # torsion: rotation about z weighted by a radius, only when rotations are given
    rot = np.zeros((4, 3))
    rot[:, 2] = 1.0
    tiny = _shape(x=1e-6)
    assert label_mode(tiny, rot, radius_m=0.01) == "torsion"
    assert label_mode(tiny) == "bending-x"
    assert mode_labels(np.array([_shape(x=1.0), _shape(y=1.0)])) == ("bending-x", "bending-y")
    assert mode_labels([tiny], [rot], radius_m=0.01) == ("torsion",)


def test_normalise_by_displacement_or_by_component():
    s = np.array([[0.0, 0.0, 0.0], [-3.0, 4.0, 0.0], [-1.0, 1.0, 0.0]])
    d = normalise_shape(s)
    assert np.max(np.linalg.norm(d, axis=1)) == pytest.approx(1.0)
    assert d[1, 1] == pytest.approx(0.8)  # largest component of the largest point positive
    c = normalise_shape(s, by="component")
    assert np.max(np.abs(c)) == pytest.approx(1.0) and c[1, 1] == pytest.approx(1.0)
    assert np.array_equal(normalise_shape(np.zeros((2, 3))), np.zeros((2, 3)))
    with pytest.raises(InputError) as exc:
        normalise_shape(s, by="rms")
    assert exc.value.field == "by" and isinstance(exc.value, ValueError)


def test_clusters_and_alignment_to_a_canonical_basis():
    f = np.array([1.0, 1.0 + 1e-9, 2.0, 2.0005, 2.0008, 3.0])
    assert degenerate_clusters(f) == [(0, 2)]
    assert degenerate_clusters(f, rtol=1e-3) == [(0, 2), (2, 5)]
    assert degenerate_clusters(f, rtol=1e-3, max_size=2) == [(0, 2), (2, 4)]
    # a pair at a random angle: after alignment the first vector has all the x content
    ex, ey = np.eye(4)[:, 0], np.eye(4)[:, 1]
    a = 0.7
    V = np.column_stack(
        [np.cos(a) * ex + np.sin(a) * ey, -np.sin(a) * ex + np.cos(a) * ey, np.eye(4)[:, 2], np.eye(4)[:, 3]]
    )
    S = np.array([[1.0, 0.0, 0.0, 0.0]])
    W = align_degenerate_modes(np.array([1.0, 1.0, 2.0, 3.0]), V, S)
    assert abs(W[0, 0]) == pytest.approx(1.0) and abs(W[0, 1]) < 1e-14
    assert np.allclose(W.T @ W, np.eye(4))
    assert np.array_equal(W[:, 2:], V[:, 2:]) and not np.shares_memory(W, V)
    # a cluster the selector does not see is left alone
    Z = align_degenerate_modes(np.array([1.0, 1.0, 2.0, 3.0]), V, np.array([[0.0, 0.0, 0.0, 1.0]]))
    assert np.array_equal(Z, V)
