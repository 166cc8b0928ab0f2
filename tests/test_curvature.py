"""Principal curvatures on shapes of known curvature; convex positive with outward normals."""

import numpy as np
import pytest

from dscarver_wb.core.geometry.curvature import principal_curvatures
from dscarver_wb.core.samples.models import cylinder, icosphere, torus


def test_sphere_is_convex_with_curvature_one_over_radius():
    sphere = icosphere(10.0, 5)
    c = principal_curvatures(sphere.vertices, sphere.faces)
    assert np.allclose(c.k1, 0.1, rtol=0.05) and np.allclose(c.k2, 0.1, rtol=0.05)
    assert c.mean.mean() == pytest.approx(0.1, rel=0.01)


def test_inward_normals_flip_the_sign():
    sphere = icosphere(10.0, 4)
    c = principal_curvatures(sphere.vertices, sphere.faces[:, ::-1])
    assert np.allclose(c.k1, -0.1, rtol=0.05) and np.allclose(c.k2, -0.1, rtol=0.05)


def test_cylinder_directions_and_euler_formula():
    tube = cylinder(radius=5.0, length=20.0, segments=128, rings=64)
    c = principal_curvatures(tube.vertices, tube.faces)
    inner = np.abs(tube.vertices[:, 2]) < 8.0   # away from the open ends
    assert np.allclose(c.k1[inner], 0.2, rtol=0.01)
    assert np.allclose(c.k2[inner], 0.0, atol=2e-3)
    # The zero curvature runs along the axis; the maximal one around it.
    assert np.abs(c.d2[inner, 2]).min() > 0.99
    assert np.abs(c.d1[inner, 2]).max() < 0.05
    # Normal curvature across and along the axis, and at 45 degrees (Euler: k1 cos^2 + k2 sin^2).
    axial = np.tile([0.0, 0.0, 1.0], (len(tube.vertices), 1))
    around = np.cross(c.normals, axial)
    assert np.allclose(c.normal_curvature(axial)[inner], 0.0, atol=2e-3)
    assert np.allclose(c.normal_curvature(around)[inner], 0.2, rtol=0.01)
    assert np.allclose(c.normal_curvature(axial + around)[inner], 0.1, rtol=0.02)


def test_torus_has_saddles_inside_and_convexity_outside():
    shape = torus(3.0, 1.0, segments=192, rings=96)
    c = principal_curvatures(shape.vertices, shape.faces)
    radius = np.linalg.norm(shape.vertices[:, :2], axis=1)
    equator = np.abs(shape.vertices[:, 2]) < 0.05
    outer, inner = equator & (radius > 3.99), equator & (radius < 2.01)
    assert c.k1[outer].mean() == pytest.approx(1.0, rel=0.01)
    assert c.k2[outer].mean() == pytest.approx(1.0 / 4.0, rel=0.01)
    assert c.k1[inner].mean() == pytest.approx(1.0, rel=0.01)
    assert c.k2[inner].mean() == pytest.approx(-1.0 / 2.0, rel=0.01)
    assert (c.gaussian[inner] < 0).all() and (c.gaussian[outer] > 0).all()


def test_curvature_at_a_scale_keeps_a_smooth_shape_true():
    sphere = icosphere(10.0, 5)
    c = principal_curvatures(sphere.vertices, sphere.faces, scale=2.0)
    assert np.allclose(c.k1, 0.1, rtol=0.05) and np.allclose(c.k2, 0.1, rtol=0.05)


def test_curvature_at_a_scale_does_not_follow_the_triangles():
    """The same faceted torus split into ever smaller triangles (the same shape): the 1-ring's
    tightest concave curvature doubles with each split past the first, the one at a scale stays
    where the coarse mesh has it, and so does the area a ball of 1.5 x the coarse concave radius
    would not fit."""
    from dscarver_wb.core.geometry.mesh import edge_lengths, face_areas
    from dscarver_wb.core.geometry.remesh import split_into
    coarse = torus(30.0, 10.0, segments=40, rings=20)
    scale = 0.6 * float(edge_lengths(coarse.vertices, coarse.faces).mean())
    original = np.arange(len(coarse.vertices))
    ring, scaled, ring_unfit, scaled_unfit = [], [], [], []
    for n in (1, 2, 4, 8):
        V, F = split_into(coarse.vertices, coarse.faces, n)
        areas = face_areas(V, F)
        for k2, tightest, unfit in ((principal_curvatures(V, F).k2, ring, ring_unfit),
                                    (principal_curvatures(V, F, scale).k2, scaled, scaled_unfit)):
            tightest.append(np.percentile(k2[original], 1))
            unfit.append(float((areas * (k2 < 1.5 * ring[0])[F].mean(axis=1)).sum() / areas.sum()))
    assert ring[-1] < 3.5 * ring[0] < 0 and ring_unfit[0] == 0 and ring_unfit[-1] > 0.01
    assert np.allclose(scaled, ring[0], rtol=0.15)
    assert max(scaled_unfit) == 0
