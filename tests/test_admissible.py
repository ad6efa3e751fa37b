"""Classification of admissible maps: Table 2 (4x4) and Table 4 (any dimension)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cameras import NotAdmissibleError, classify, classify_nd, minimal_polynomial
from cameras.lines import join, point_on_line

U = np.array([[2.0, 0], [1, 2.0]])
Z = np.zeros((2, 2))
# one reduced form per row of Table 2 (docs/camera-model.md, section 2), eigenvalues a = 2, b = 5
TABLE2 = {
    "pinhole": np.diag([2.0, 2, 2, 5]),
    "two-slit": np.diag([2.0, 2, 5, 5]),
    "degenerate": np.block([[np.diag([2.0, 2]), Z], [Z, U]]),
    "pencil": np.block([[U, Z], [Z, U]]),
    "oblique": np.block([[np.array([[2.0, -3], [3, 2]]), Z], [Z, np.array([[2.0, -3], [3, 2]])]]),
}
LOCUS = {"pinhole": "point", "two-slit": "lines", "degenerate": "plane", "pencil": "line", "oblique": "empty"}


def random_basis(seed):
    rng = np.random.default_rng(seed)
    while True:
        P = rng.standard_normal((4, 4))
        if abs(np.linalg.det(P)) > 0.1:
            return P


@pytest.mark.parametrize("kind", list(TABLE2))
def test_table2_rows(kind):
    c = classify(TABLE2[kind])
    assert c.kind == kind
    assert c.locus.kind == LOCUS[kind]
    # A = basis @ reduced @ basis^-1 exactly (the reduced form carries the eigenvalues)
    np.testing.assert_allclose(c.basis @ c.reduced @ np.linalg.inv(c.basis), TABLE2[kind], atol=1e-9)


def test_table2_loci_geometry():
    c = classify(TABLE2["pinhole"])
    np.testing.assert_allclose(c.locus.point, [0, 0, 0, 1])
    s1, s2 = classify(TABLE2["two-slit"]).locus.lines
    # slits e0 v e1 (the line at infinity of z = const planes) and e2 v e3 (the z axis)
    z_axis = join([0, 0, 0, 1], [0, 0, 1, 0])
    assert any(np.allclose(abs(s @ z_axis) / np.linalg.norm(z_axis), 1) for s in (s1, s2))
    axis = classify(TABLE2["pencil"]).locus.lines[0]
    assert point_on_line([0, 1, 0, 0], axis) and point_on_line([0, 0, 0, 1], axis)  # e1 v e3


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(list(TABLE2)), st.integers(0, 10_000), st.floats(-5, 5), st.floats(0.1, 50))
def test_invariance_conjugation_shift_scale(kind, seed, t, s):
    P = random_basis(seed)
    A = P @ TABLE2[kind] @ np.linalg.inv(P)
    for B in (A, A + t * np.eye(4), s * A, -s * A + t * np.eye(4)):
        c = classify(B)
        assert c.kind == kind
        np.testing.assert_allclose(c.basis @ c.reduced @ np.linalg.inv(c.basis), B, atol=1e-7 * np.linalg.norm(B))


@pytest.mark.parametrize("kind", ["pinhole", "two-slit", "pencil", "oblique"])
def test_noisy_scaled_matrices(kind):
    rng = np.random.default_rng(3)
    P = random_basis(11)
    A = 1e4 * (P @ TABLE2[kind] @ np.linalg.inv(P))
    noisy = A + 1e-10 * np.linalg.norm(A) * rng.standard_normal((4, 4))
    assert classify(noisy).kind == kind
    assert classify(noisy * 1e-8).kind == kind


def test_identity_multiple_is_rejected():
    with pytest.raises(NotAdmissibleError, match="multiple of the identity"):
        classify(3 * np.eye(4))


def test_generic_matrix_is_rejected():
    with pytest.raises(NotAdmissibleError, match="degree 3 or 4"):
        classify(np.diag([1.0, 2, 3, 4]))
    with pytest.raises(NotAdmissibleError, match="degree 3 or 4"):
        classify(np.random.default_rng(0).standard_normal((4, 4)))


def test_wrong_shape_and_nan():
    with pytest.raises(NotAdmissibleError, match="4x4"):
        classify(np.eye(5))
    with pytest.raises(NotAdmissibleError, match="finite"):
        classify(np.full((4, 4), np.nan))


def test_minimal_polynomial_coefficients():
    mp = minimal_polynomial(np.diag([2.0, 2, 5, 5]))
    assert mp.degree == 2
    np.testing.assert_allclose(mp.coefficients, [10, -7, 1], atol=1e-9)  # (X-2)(X-5)
    mp = minimal_polynomial(TABLE2["oblique"])
    np.testing.assert_allclose(sorted(r.imag for r in mp.roots), [-3, 3], atol=1e-9)


# Table 4 (seed appendix B): one test per row, in several dimensions d
@pytest.mark.parametrize("d", [2, 3, 4, 5, 6])
def test_table4_type_A(d):
    n = d + 1
    for k in range(1, (d + 1) // 2 + 1):
        A = np.diag([1.0] * k + [4.0] * (n - k))
        rng = np.random.default_rng(k)
        P = rng.standard_normal((n, n)) + n * np.eye(n)
        c = classify_nd(P @ A @ np.linalg.inv(P))
        assert c.type == f"A_{k}"
        assert c.locus_dims == ((0,) if k == 1 else (k - 1, d - k))


@pytest.mark.parametrize("d", [2, 3, 4, 5, 6])
def test_table4_type_B(d):
    n = d + 1
    for k in range(1, (d + 1) // 2 + 1):
        A = 2.0 * np.eye(n)
        for b in range(k):
            A[2 * b + 1, 2 * b] = 1.0
        rng = np.random.default_rng(k)
        P = rng.standard_normal((n, n)) + n * np.eye(n)
        c = classify_nd(P @ A @ np.linalg.inv(P))
        assert c.type == f"B_{k}"
        assert c.locus_dims == (d - k,)


@pytest.mark.parametrize("d", [3, 5, 7])
def test_table4_type_C(d):
    n = d + 1
    S = np.array([[1.0, -2], [2, 1]])
    A = np.kron(np.eye(n // 2), S)
    c = classify_nd(A)
    assert c.type == "C" and c.locus_dims == (-1,)


def test_nd_matches_4x4_names():
    assert classify_nd(TABLE2["pinhole"]).type == "A_1"
    assert classify_nd(TABLE2["two-slit"]).type == "A_2"
    assert classify_nd(TABLE2["pencil"]).type == "B_2"
    assert classify_nd(TABLE2["degenerate"]).type == "B_1"
    assert classify_nd(TABLE2["oblique"]).type == "C"
