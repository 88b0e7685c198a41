"""MOVEC geometry: circle through three points, degeneracy detection by name, scale awareness."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from kinematics.arc import Arc, ArcProblem, arc_through


def circumradius(a, b, c):
    """|a||b||a-b| / (2 |a × b|) with a, b the edges from the third point."""
    e1, e2 = np.subtract(a, c), np.subtract(b, c)
    return np.linalg.norm(e1) * np.linalg.norm(e2) * np.linalg.norm(e1 - e2) / (2 * np.linalg.norm(np.cross(e1, e2)))


def min_angle(a, b, c):
    pts = [np.asarray(p, float) for p in (a, b, c)]
    angles = []
    for i in range(3):
        p, q, r = pts[i], pts[(i + 1) % 3], pts[(i + 2) % 3]
        u, v = q - p, r - p
        if np.linalg.norm(u) == 0 or np.linalg.norm(v) == 0:
            return 0.0
        angles.append(math.acos(np.clip(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)), -1, 1)))
    return min(angles)


def check_arc(arc: Arc, a, b, c, rel=1e-9):
    C = np.asarray(arc.center)
    for p in (a, b, c):
        assert abs(np.linalg.norm(np.subtract(p, C)) - arc.radius) <= rel * arc.radius
    assert 0.0 < arc.via_angle < arc.sweep < 2 * math.pi
    assert arc.length == pytest.approx(arc.radius * arc.sweep)
    np.testing.assert_allclose(np.linalg.norm(arc.normal), 1.0, rtol=1e-15)
    np.testing.assert_allclose([np.dot(arc.u, arc.v), np.dot(arc.u, arc.normal), np.dot(arc.v, arc.normal)], 0, atol=1e-14)
    # every sample on the circle and in the plane
    th = np.linspace(0.0, arc.sweep, 1001)
    pts = arc.point(th)
    r = np.linalg.norm(pts - C, axis=1)
    assert np.all(np.abs(r - arc.radius) <= rel * arc.radius)
    assert np.all(np.abs((pts - C) @ np.asarray(arc.normal)) <= rel * arc.radius)
    # ends exact, via where the angle says
    np.testing.assert_array_equal(pts[0], a)
    np.testing.assert_array_equal(pts[-1], c)
    scale = max(arc.radius, np.linalg.norm(C))
    np.testing.assert_allclose(arc.point(arc.via_angle)[0], b, atol=1e-12 * max(scale, 1.0))
    # tangents: unit, perpendicular to the radius, and pointing the way theta grows
    tan = arc.tangent(th)
    np.testing.assert_allclose(np.linalg.norm(tan, axis=1), 1.0, rtol=1e-14)
    fd = np.diff(pts, axis=0)
    assert np.all(np.einsum("ij,ij->i", fd, tan[:-1]) > 0)


def test_quarter_circle():
    arc = arc_through((1, 0, 0), (math.sqrt(0.5), math.sqrt(0.5), 0), (0, 1, 0))
    assert isinstance(arc, Arc)
    np.testing.assert_allclose(arc.center, 0, atol=1e-15)
    assert arc.radius == pytest.approx(1.0, rel=1e-15)
    assert arc.sweep == pytest.approx(math.pi / 2, rel=1e-14)
    assert arc.via_angle == pytest.approx(math.pi / 4, rel=1e-14)
    np.testing.assert_allclose(arc.normal, (0, 0, 1), atol=1e-15)
    np.testing.assert_allclose(arc.tangent(0.0)[0], (0, 1, 0), atol=1e-15)
    check_arc(arc, (1, 0, 0), (math.sqrt(0.5), math.sqrt(0.5), 0), (0, 1, 0))


def test_via_on_the_far_side_gives_the_long_way_round():
    a, b, c = (1, 0, 0), (-1, 0, 0), (0, 1, 0)  # start → (-1,0) → (0,1): clockwise, 3/2 π
    arc = arc_through(a, b, c)
    assert arc.sweep == pytest.approx(1.5 * math.pi, rel=1e-14)
    assert arc.via_angle == pytest.approx(math.pi, rel=1e-14)
    np.testing.assert_allclose(arc.normal, (0, 0, -1), atol=1e-15)
    check_arc(arc, a, b, c)


def test_point_at_length_ends_exactly():
    a, b, c = (0.3, 0.1, 0.2), (0.35, 0.18, 0.22), (0.41, 0.12, 0.19)
    arc = arc_through(a, b, c)
    p = arc.point_at_length(np.array([0.0, arc.length / 2, arc.length]))
    np.testing.assert_array_equal(p[0], a)
    np.testing.assert_array_equal(p[-1], c)
    np.testing.assert_allclose(arc.angle_of(p[1:2]), arc.sweep / 2, rtol=1e-12)


def test_two_millimetre_circle_far_from_origin_works():
    # The Pilz/MoveIt absolute threshold rejected this class of arc (moveit2#2374).
    base = np.array([0.45, -0.2, 0.3])
    a, b, c = base + (0, 0, 0), base + (1e-3, 1e-3, 0), base + (2e-3, 0, 0)
    arc = arc_through(a, b, c)
    assert isinstance(arc, Arc)
    assert arc.radius == pytest.approx(1e-3, rel=1e-9)
    check_arc(arc, a, b, c)


def test_km_straight_triple_is_colinear():
    res = arc_through((0, 0, 0), (500.0, 0, 1e-7), (1000.0, 0, 0))
    assert isinstance(res, ArcProblem) and res.kind == "colinear"
    assert res.colinearity < 1e-9
    assert res.radius > 1e12  # the would-be radius is reported


def test_exactly_colinear_reports_infinite_radius():
    res = arc_through((0, 0, 0), (0.1, 0.1, 0.1), (0.3, 0.3, 0.3))
    assert isinstance(res, ArcProblem) and res.kind == "colinear"
    assert res.radius == math.inf and res.colinearity == 0.0
    assert res.points == ("start", "via", "end")


def test_colinear_with_via_outside_the_segment():
    res = arc_through((0, 0, 0), (2.0, 0, 0), (1.0, 0, 0))
    assert isinstance(res, ArcProblem) and res.kind == "colinear"


@pytest.mark.parametrize(
    "pts,pair",
    [
        (((0, 0, 0), (0, 0, 0), (1, 1, 0)), ("start", "via")),
        (((0, 0, 0), (1, 1, 0), (1, 1, 0)), ("via", "end")),
        (((0.2, 0.1, 0.3), (0.4, 0.4, 0.3), (0.2, 0.1, 0.3)), ("start", "end")),  # Pilz #70: full circle?
        (((1.0, 0, 0), (1.0 + 3e-11, 0, 0), (1.0, 1e-11, 0)), ("start", "end")),  # all three within tolerance
        (((0, 0, 0), (0, 0, 0), (0, 0, 0)), ("start", "via")),
    ],
)
def test_coincident_points_are_named(pts, pair):
    res = arc_through(*pts)
    assert isinstance(res, ArcProblem) and res.kind == "coincident"
    assert set(res.points) == set(pair)
    assert res.distance <= res.threshold


def test_coincidence_threshold_is_scale_aware():
    # 10 nm apart: coincident for a 100 m triangle, distinct for a 1 cm one.
    big = arc_through((0, 0, 0), (1e-8, 0, 0), (100.0, 50.0, 0))
    assert isinstance(big, ArcProblem) and big.kind == "coincident"
    small = arc_through((0, 0, 0), (1e-2, 1e-2, 0), (2e-2, 1e-8, 0))
    assert isinstance(small, Arc)


def test_nearly_full_circle_is_an_arc():
    a = (1.0, 0.0, 0.0)
    c = (math.cos(-1e-3), math.sin(-1e-3), 0.0)  # 1 mrad short of a full turn
    arc = arc_through(a, (-1.0, 0.0, 0.0), c)
    assert isinstance(arc, Arc)
    assert arc.sweep == pytest.approx(2 * math.pi - 1e-3, rel=1e-9)


@pytest.mark.parametrize("bad", [(math.nan, 0, 0), (0, math.inf, 0)])
def test_non_finite_input_raises(bad):
    with pytest.raises(ValueError, match="NaN or infinity"):
        arc_through((0, 0, 0), bad, (1, 1, 0))


def test_wrong_shape_raises():
    with pytest.raises(ValueError, match="3 coordinates"):
        arc_through((0, 0), (1, 1, 0), (1, 0, 0))


coord = st.floats(-1.0, 1.0, allow_nan=False)
point = st.tuples(coord, coord, coord)


@settings(max_examples=150, deadline=None)
@given(point, point, point, st.sampled_from([1e-3, 1.0, 10.0]), point)
def test_random_triples(a, b, c, scale, offset):
    a, b, c = (np.asarray(p) * scale + np.asarray(offset) for p in (a, b, c))
    assume(min_angle(a, b, c) > 1e-3)  # well-conditioned; degenerate ones are tested by name
    arc = arc_through(a, b, c)
    assert isinstance(arc, Arc)
    assert arc.radius == pytest.approx(circumradius(a, b, c), rel=1e-9)
    check_arc(arc, a, b, c)
    # the via point really is between start and end along the sweep
    assert 0 < float(arc.angle_of(b)[0]) < arc.sweep


@settings(max_examples=60, deadline=None)
@given(point, point, st.floats(-2.0, 3.0), st.sampled_from([1e-3, 1.0, 1e3]))
def test_random_colinear_triples_detected(a, b, t, scale):
    a, b = np.asarray(a) * scale, np.asarray(b) * scale
    assume(np.linalg.norm(b - a) > 1e-6 * scale)
    c = a + t * (b - a)
    res = arc_through(a, b, c)
    assert isinstance(res, ArcProblem)
    assert res.kind in ("colinear", "coincident")
    if min(abs(t), abs(t - 1)) > 1e-6:
        assert res.kind == "colinear"
