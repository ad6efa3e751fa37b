"""Plücker lines: join, meet, incidence, distance, Λ²M."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cameras import lines as L


def rng_points(seed, n=5):
    return np.random.default_rng(seed).standard_normal((n, 4))


def test_join_is_on_quadric_and_contains_its_points():
    a, b = rng_points(0, 2)
    xi = L.join(a, b)
    assert abs(L.plucker_quadric(xi)) < 1e-12
    assert L.point_on_line(a, xi) and L.point_on_line(b, xi)
    assert L.point_on_line(0.3 * a - 2 * b, xi)
    assert not L.point_on_line(rng_points(9, 1)[0], xi)


def test_point_direction_form_matches_join():
    p, v = np.array([1.0, 2, 3]), np.array([0.5, -1, 2])
    xi = L.line_from_point_direction(p, v)
    eta = L.join(np.append(p, 1), np.append(p + v, 1))
    np.testing.assert_allclose(xi, eta, atol=1e-12)


def test_meets_and_reciprocal_product():
    a, b, c = rng_points(1, 3)
    l1 = L.join(a, b)
    l2 = L.join(a, c)  # share a
    assert L.meets(l1, l2)
    l3 = L.join(rng_points(2, 1)[0], rng_points(3, 1)[0])
    assert not L.meets(l1, l3)
    np.testing.assert_allclose(L.reciprocal_product(l1, l3), np.dot(l1, L.star(l3)))


def test_meet_plane_lies_on_plane_and_line():
    a, b = rng_points(4, 2)
    xi = L.join(a, b)
    R = np.array([0.3, -0.2, 1.0, -2.0])
    X = L.meet_plane(xi, R)
    assert abs(X @ R) < 1e-12 * np.linalg.norm(X)
    assert L.point_on_line(X, xi)
    # the seed's join form: (R.b) a - (R.a) b, same projective point
    Y = (R @ b) * a - (R @ a) * b
    np.testing.assert_allclose(X / X[3], Y / Y[3], rtol=1e-10)


def test_line_distance_skew_and_parallel():
    # x axis and the line z = 2 parallel to y: distance 2
    l1 = L.line_from_point_direction([0, 0, 0], [1, 0, 0])
    l2 = L.line_from_point_direction([5, 0, 2], [0, 3, 0])
    np.testing.assert_allclose(L.line_distance(l1, l2), 2.0)
    l3 = L.line_from_point_direction([0, 1, 1], [-2, 0, 0])  # parallel to x axis at distance sqrt 2
    np.testing.assert_allclose(L.line_distance(l1, l3), np.sqrt(2))


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10_000))
def test_line_map_acts_on_joins(seed):
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((4, 4))
    a, b = rng.standard_normal((2, 4))
    np.testing.assert_allclose(L.line_map(M) @ L.join(a, b), L.join(M @ a, M @ b), atol=1e-9)


def test_is_line_rejects_screws():
    assert L.is_line(L.join(*rng_points(5, 2)))
    assert not L.is_line(np.array([1.0, 0, 0, 1, 0, 0]))  # d . m = 1: a screw
    assert not L.is_line(np.zeros(6))


def test_plucker_matrix_is_the_incidence_form():
    rng = np.random.default_rng(7)
    eta = L.join(*rng.standard_normal((2, 4)))
    x, y = rng.standard_normal((2, 4))
    np.testing.assert_allclose(x @ L.plucker_matrix(eta) @ y, L.reciprocal_product(L.join(x, y), eta), atol=1e-12)


def test_points_on_line_span_the_line():
    xi = L.line_from_point_direction([1, 2, 3], [0, 1, 1])
    p, q = L.points_on_line(xi)
    np.testing.assert_allclose(L.join(p, q) / np.linalg.norm(L.join(p, q)), xi / np.linalg.norm(xi), atol=1e-12)
    at_inf = np.array([0, 0, 0, 0, 0, 1.0])  # the line at infinity of planes z = const
    p, q = L.points_on_line(at_inf)
    assert p[3] == 0 and q[3] == 0 and abs(p[2]) < 1e-12 and abs(q[2]) < 1e-12
