"""Mechanically implementable accommodation matrices (Goswami and Peshkin 1999).

Joint-space accommodation matrices that a hydraulic network of dampers can synthesise
are the dominant matrices (Definition 2); they form a polyhedral convex cone whose n^2
edges are the dominant basis matrices (Property 1). The wrist maps them to task space by
the congruence of eq. 15; eq. 16 is its inverse.

Jacobian convention: ``J`` is the joint-from-task Jacobian ^jJ (rows = the cylinders'
Plücker line coordinates [l_i, r_i x l_i], eq. 17-18), so that
A_j = J A_t J^T (eq. 16, :func:`inverse_accommodation`) and
A_t = J^-1 A_j J^-T (eq. 15 with ^tJ_j = J^-1, :func:`forward_accommodation`).
Eq. 17 as printed omits A_t and the order of the product; with J = ^jJ_p ^pJ_t and
A_j = J A_t J^T, eq. 20 follows from eq. 18 to the printed digits.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from ocsuite.cache import cached

SIN60 = math.sin(math.radians(60.0))
COS60 = 0.5


# -- validation ---------------------------------------------------------------------------
def as_square(A: Any, name: str = "A", symmetric: bool = True, tol: float = 1e-9) -> np.ndarray:
    try:
        arr = np.asarray(A, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a numeric square matrix") from None
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] == 0:
        raise ValueError(f"{name}: expected a square matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite entries")
    if symmetric and not np.allclose(arr, arr.T, atol=tol * max(1.0, np.abs(arr).max()), rtol=0.0):
        raise ValueError(f"{name}: expected a symmetric matrix")
    return arr


def as_jacobian(J: Any, n: int | None = None, name: str = "J") -> np.ndarray:
    arr = as_square(J, name, symmetric=False)
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name}: expected shape ({n}, {n}), got {arr.shape}")
    if np.linalg.cond(arr) > 1e12:
        raise ValueError(f"{name}: expected a nonsingular Jacobian (the wrist is at a singularity)")
    return arr


# -- dominance, paramountcy, dampers ----------------------------------------------------------
def dominance_margins(A: Any) -> np.ndarray:
    """A_ii - sum_{m != i} |A_im| per row (Definition 2); all >= 0 iff A is dominant."""
    A = as_square(A)
    return 2.0 * np.diag(A) - np.abs(A).sum(axis=1)


def is_dominant(A: Any, tol: float = 1e-12) -> bool:
    """Definition 2: every diagonal entry >= the sum of |other entries| of its row."""
    A = as_square(A)
    return bool(np.all(dominance_margins(A) >= -tol * max(1.0, np.abs(A).max())))


def is_paramount(A: Any, tol: float = 1e-12) -> bool:
    """Definition 1: every principal minor >= |any minor on the same rows with other columns|."""
    A = as_square(A)
    n = A.shape[0]
    scale = max(1.0, np.abs(A).max())
    for k in range(1, n + 1):
        for rows in itertools.combinations(range(n), k):
            principal = np.linalg.det(A[np.ix_(rows, rows)])
            for cols in itertools.combinations(range(n), k):
                if abs(np.linalg.det(A[np.ix_(rows, cols)])) > principal + tol * scale**k:
                    return False
    return True


def damper_values(A: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Accommodations of the damper elements that synthesise a dominant A (eqs. 2-3).

    Returns ``a`` (n,) with a_i = A_ii - sum_{m != i} |A_im| (eq. 2) and symmetric ``a1``,
    ``a2`` (n, n) with a_ik1 = |A_ik| - A_ik and a_ik2 = |A_ik| + A_ik (eq. 3), zero diagonals.
    """
    A = as_square(A)
    off = A - np.diag(np.diag(A))
    return dominance_margins(A), np.abs(off) - off, np.abs(off) + off


def basis_pairs(n: int) -> list[tuple[int, int]]:
    return list(itertools.combinations(range(n), 2))


def dominant_basis(n: int) -> np.ndarray:
    """The n^2 dominant basis matrices (Property 1, eqs. 8-10), shape (n*n, n, n):
    e_i e_i^T for i = 1..n, then for each pair i < k (in order) (e_i + e_k)(e_i + e_k)^T
    and (e_i - e_k)(e_i - e_k)^T."""
    if int(n) != n or n < 1:
        raise ValueError(f"n: expected a whole number >= 1, got {n}")
    n = int(n)
    eye = np.eye(n)
    basis = [np.outer(e, e) for e in eye]
    for i, k in basis_pairs(n):
        for sign in (1.0, -1.0):
            v = eye[i] + sign * eye[k]
            basis.append(np.outer(v, v))
    return np.array(basis)


def basis_coefficients(A: Any) -> np.ndarray:
    """alpha (n*n,) with A = sum alpha_i A_i (eq. 4) in the order of :func:`dominant_basis`:
    diagonal margins (eq. 11), then (|A_ik| + A_ik)/2 and (|A_ik| - A_ik)/2 (eqs. 12-13).
    All are >= 0 exactly when A is dominant."""
    A = as_square(A)
    n = A.shape[0]
    out = list(dominance_margins(A))
    for i, k in basis_pairs(n):
        out += [(abs(A[i, k]) + A[i, k]) / 2.0, (abs(A[i, k]) - A[i, k]) / 2.0]
    return np.array(out)


def range_limited_scale(A: Any, a_max: float) -> float:
    """The largest s such that s A is synthesised with every damper <= a_max (Section 5):
    a_max over the largest damper of eqs. 2-3 (all of them scale with s); nan if A is not
    dominant (then no s > 0 is synthesisable).

    It is exact when that largest damper is an arm of eq. 3: in any decomposition (eq. 4)
    A_ik = alpha_(ik,+) - alpha_(ik,-), so the larger arm 2 max(alpha_(ik,+/-)) is at least
    2 |A_ik|, the arm of eq. 3. Where a single damper of eq. 2 is the largest it is only a
    lower bound (moving weight from a_i onto both arms of a pair lowers a_i)."""
    A = as_square(A)
    if not is_dominant(A):
        return math.nan
    largest = max(float(np.max(values)) for values in damper_values(A))
    return math.inf if largest <= 0.0 else float(a_max) / largest


def network_dampers(alpha: Any, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Damper accommodations of the fully connected lattice for basis coefficients alpha:
    a_i = alpha_i, a_ik2 = 2 alpha_(ik,+) (cross arms), a_ik1 = 2 alpha_(ik,-) (parallel arms)."""
    alpha = np.asarray(alpha, dtype=float)
    a1, a2 = np.zeros((n, n)), np.zeros((n, n))
    for index, (i, k) in enumerate(basis_pairs(n)):
        a2[i, k] = a2[k, i] = 2.0 * alpha[n + 2 * index]
        a1[i, k] = a1[k, i] = 2.0 * alpha[n + 2 * index + 1]
    return alpha[:n].copy(), a1, a2


# -- congruences (eqs. 15-16) -----------------------------------------------------------------
def inverse_accommodation(A_t: Any, J: Any) -> np.ndarray:
    """A_j = J A_t J^T (eq. 16), J the joint-from-task Jacobian."""
    A_t = as_square(A_t, "A_t")
    J = as_jacobian(J, A_t.shape[0])
    return J @ A_t @ J.T


def forward_accommodation(A_j: Any, J: Any) -> np.ndarray:
    """A_t = J^-1 A_j J^-T (eq. 15 with ^tJ_j = J^-1)."""
    A_j = as_square(A_j, "A_j")
    J = as_jacobian(J, A_j.shape[0])
    Jinv = np.linalg.inv(J)
    return Jinv @ A_j @ Jinv.T


# -- wrists -----------------------------------------------------------------------------------
def planar_joint_from_platform() -> np.ndarray:
    """^jJ_p of the nominal planar wrist (eq. 18, Fig. 10): row i = [l_ix, l_iy, r_i x l_i]
    with l_1 = l_3 = (cos 60, sin 60), l_2 = (cos 120, sin 60), r_1 x l_1 = r_2 x l_2 =
    -0.5 sin 60 and r_3 x l_3 = 0.5 sin 60 (printed as 0.5, 0.867, 0.433)."""
    w = 0.5 * SIN60
    return np.array([[COS60, SIN60, -w], [-COS60, SIN60, -w], [COS60, SIN60, w]])


def platform_from_task(t_x: float, t_y: float) -> np.ndarray:
    """^pJ_t for the task frame at (t_x, t_y) in the platform frame (eq. 18)."""
    return np.array([[1.0, 0.0, t_y], [0.0, 1.0, -t_x], [0.0, 0.0, 1.0]])


def planar_wrist_jacobian(t_x: float, t_y: float) -> np.ndarray:
    """J = ^jJ_p ^pJ_t(t_x, t_y) (eqs. 17-18)."""
    for name, value in (("t_x", t_x), ("t_y", t_y)):
        if not np.isfinite(value):
            raise ValueError(f"{name}: expected a finite number")
    return planar_joint_from_platform() @ platform_from_task(t_x, t_y)


def planar_cylinder_axes() -> list[tuple[np.ndarray, np.ndarray]]:
    """(point, unit direction) of each cylinder axis in the platform frame: the platform
    attachments r_1 = r_2 = (-0.5, 0), r_3 = (0.5, 0) give the cross products of eq. 18."""
    rows = planar_joint_from_platform()
    points = [np.array([-0.5, 0.0]), np.array([-0.5, 0.0]), np.array([0.5, 0.0])]
    return [(p, r[:2] / np.linalg.norm(r[:2])) for p, r in zip(points, rows)]


def planar_base_joints() -> list[np.ndarray]:
    """Base joints of the nominal planar wrist (Fig. 10: unit cylinders), b_i = r_i - l_i in
    the platform frame: (-1, -sin 60) for the left cylinder, (0, -sin 60) for the middle and
    right ones, a base plate of unit length."""
    return [p - l for p, l in planar_cylinder_axes()]


def planar_family_matrices(t_x, t_y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M_x, M_y, M_theta of eqs. 21-23 (arrays broadcast over t_x, t_y: shape (..., 3, 3)),
    so that A_j = a_tx M_x + a_ty M_y + a_ttheta M_theta for a diagonal A_t."""
    s, q, w = COS60, SIN60, 0.5 * SIN60
    t_x, t_y = np.broadcast_arrays(np.asarray(t_x, float), np.asarray(t_y, float))
    Mx = s * s * np.array([[1, -1, 1], [-1, 1, -1], [1, -1, 1]], dtype=float)
    My = q * q * np.ones((3, 3))
    kmn = np.stack([t_x * q - t_y * s + w, t_x * q + t_y * s + w, t_x * q - t_y * s - w], axis=-1)
    Mt = kmn[..., :, None] * kmn[..., None, :]
    shape = t_x.shape + (3, 3)
    return np.broadcast_to(Mx, shape), np.broadcast_to(My, shape), Mt


# The nominal 6-DOF Stewart wrist of Fig. 2 (the paper gives no dimensions): base joints
# on a circle of radius 1 at 0 +/- 20, 120 +/- 20, 240 +/- 20 degrees, platform joints on a
# circle of radius 0.6 at 60 +/- 20, 180 +/- 20, 300 +/- 20 degrees, platform 1 above
# the base; task frame at the platform centre.
STEWART = {"base_radius": 1.0, "platform_radius": 0.6, "height": 1.0, "half_spread_deg": 20.0}


def stewart_wrist_jacobian(geometry: dict | None = None) -> np.ndarray:
    """J (6, 6): row i = [l_i, r_i x l_i], l_i the unit leg direction from base to platform
    joint, r_i the platform joint in the task frame."""
    g = {**STEWART, **(geometry or {})}
    spread = g["half_spread_deg"]
    base_angles = [a + s for a in (0.0, 120.0, 240.0) for s in (-spread, spread)]
    top_angles = [a + s for a in (60.0, 180.0, 300.0) for s in (-spread, spread)]
    # pair each base joint with the nearest platform joint
    top_angles = top_angles[-1:] + top_angles[:-1]
    rows = []
    for ab, at in zip(base_angles, top_angles):
        b = g["base_radius"] * np.array([math.cos(math.radians(ab)), math.sin(math.radians(ab)), 0.0])
        r = g["platform_radius"] * np.array([math.cos(math.radians(at)), math.sin(math.radians(at)), 0.0])
        leg = r + np.array([0.0, 0.0, g["height"]]) - b
        l = leg / np.linalg.norm(leg)
        rows.append(np.concatenate([l, np.cross(r, l)]))
    return np.array(rows)


def parallel_2dof_task_from_joint(x: float, y: float, base_width: float = 1.0) -> np.ndarray:
    """^tJ_j of the 2-DOF parallel mechanism of Figs. 7 and 9b: two cylinders from
    (-w/2, 0) and (w/2, 0) to the end point (x, y); joint rates are u_i . v, so
    ^tJ_j = U^-1 with U's rows the unit cylinder directions."""
    p = np.array([x, y], dtype=float)
    anchors = (np.array([-base_width / 2, 0.0]), np.array([base_width / 2, 0.0]))
    if any(np.linalg.norm(p - a) == 0 for a in anchors):
        raise np.linalg.LinAlgError("the end point sits on a cylinder pivot")
    U = np.array([(p - a) / np.linalg.norm(p - a) for a in anchors])
    return np.linalg.inv(U)


def serial_2dof_task_from_joint(theta1: float, theta2: float) -> np.ndarray:
    """^tJ_j of the unit-link 2-DOF serial arm of Figs. 8 and 9a."""
    s1, c1 = math.sin(theta1), math.cos(theta1)
    s12, c12 = math.sin(theta1 + theta2), math.cos(theta1 + theta2)
    return np.array([[-s1 - s12, -s12], [c1 + c12, c12]])


# -- cones (Sections 2.3-2.4) -------------------------------------------------------------------
def task_quadrilateral_area(task_from_joint: Any) -> float:
    """Area of the synthesisable task-space polygon on the plane a + c = sqrt(2) (Figs. 7-9):
    the four 2x2 dominant basis matrices mapped by A_t = ^tJ_j A_j ^tJ_j^T, scaled onto the
    plane, in in-plane coordinates (u along (1, 0, -1)/sqrt 2, v = b). The joint-space
    quadrilateral has area sqrt(2); the PSD ellipse pi / sqrt(2)."""
    T = np.asarray(task_from_joint, dtype=float)
    points = []
    for B in dominant_basis(2):
        M = T @ B @ T.T
        trace = M[0, 0] + M[1, 1]
        if trace <= 1e-15:
            continue
        M = M * math.sqrt(2.0) / trace
        points.append(((M[0, 0] - M[1, 1]) / math.sqrt(2.0), M[0, 1]))
    if len(points) < 3:
        return 0.0
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(np.array(points)).volume)
    except QhullError:  # collinear: a degenerate (zero-area) polygon
        return 0.0


def multivariate_gamma(n: int, a: float) -> float:
    """Gamma_n(a) = pi^(n(n-1)/4) prod_{j=1..n} Gamma(a - (j - 1)/2)."""
    return math.pi ** (n * (n - 1) / 4.0) * math.prod(math.gamma(a - (j - 1) / 2.0) for j in range(1, n + 1))


def dominant_fraction_exact(n: int) -> float:
    """vol(dominant slice) / vol(PSD slice) on a plane tr A = const, in entry coordinates.

    Dominant slice: with off-diagonals b (m = n(n-1)/2 of them) and diagonal slacks s >= 0,
    tr A = sum s + 2 |b|_1, which integrates to sqrt(n) / (D - 1)! for tr A = 1 (D = n(n+1)/2).
    PSD slice: from int_{A >= 0} exp(-tr A) dA = Gamma_n((n + 1)/2), sqrt(n) Gamma_n((n+1)/2)
    / (D - 1)!. The ratio is 1 / Gamma_n((n + 1)/2): 2/pi for n = 2, as in Section 2.4
    (quadrilateral sqrt(2) over ellipse pi/sqrt(2))."""
    return 1.0 / multivariate_gamma(n, (n + 1) / 2.0)


@cached  # 400k samples per report otherwise (the claims and the cone table)
def dominant_fraction_sample(n: int, samples: int, seed: int = 0, tilt: float = 0.0,
                             batch: int = 100_000) -> tuple[float, float, float]:
    """Monte-Carlo estimate of the dominant fraction of the PSD slice with a 95% interval.

    W = G G^T with G an n x (n + 1 + 2 tilt) standard Gaussian matrix, scaled to unit trace,
    has density proportional to det(W)^tilt on the PSD slice: uniform for ``tilt = 0``
    (the estimate is the hit rate). With ``tilt > 0`` samples concentrate near the
    identity, where the dominant matrices are, and each hit is weighted by
    Z(tilt) / (Z(0) det(W)^tilt), Z(k) = Gamma_n((n+1)/2 + k) / Gamma(D + n k) being the
    normaliser of det^k on the slice (importance sampling). Returns (estimate, low, high).
    """
    rng = np.random.default_rng(seed)
    m = n + 1 + int(round(2 * tilt))
    tilt = (m - n - 1) / 2.0
    dim = n * (n + 1) // 2
    log_scale = (math.lgamma(dim) - math.lgamma(dim + n * tilt)
                 + math.log(multivariate_gamma(n, (n + 1) / 2.0 + tilt))
                 - math.log(multivariate_gamma(n, (n + 1) / 2.0)))
    total, total_sq, count = 0.0, 0.0, 0
    while count < samples:
        size = min(batch, samples - count)
        G = rng.standard_normal((size, n, m))
        W = G @ G.transpose(0, 2, 1)
        W /= np.trace(W, axis1=1, axis2=2)[:, None, None]
        diag = np.diagonal(W, axis1=1, axis2=2)
        hit = np.all(2.0 * diag >= np.abs(W).sum(axis=2), axis=1)
        if tilt:
            weights = np.zeros(size)
            weights[hit] = np.exp(log_scale - tilt * np.linalg.slogdet(W[hit])[1])
        else:
            weights = hit.astype(float)
        total += weights.sum()
        total_sq += (weights**2).sum()
        count += size
    mean = total / count
    se = math.sqrt(max(total_sq / count - mean**2, 0.0) / count)
    return mean, mean - 1.96 * se, mean + 1.96 * se
