"""The exact Euclidean distance from points to the convex hull of a few vertices."""

from __future__ import annotations

from itertools import combinations

import numpy as np

MAX_EXACT_LEADERS = 10
#: Barycentric coordinates down to -TOL count as non-negative (the projection is in the face).
TOL = 1e-12
#: Numbers per temporary array in :func:`hull_distances` (128 KiB: in cache, bounded memory).
BLOCK = 1 << 14


def hull_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Euclidean distance from points to the convex hull of vertices, exactly.

    The distance to a polytope is attained in the relative interior of one of its faces, so
    for each subset of vertices the point is projected onto the subset's affine hull (least
    squares in barycentric coordinates); projections with non-negative coordinates are points
    of the hull and the smallest such distance is the answer. The samples are solved together
    (:func:`hull_distances` with one point per sample).

    Parameters
    ----------
    points : array, shape (..., n)
        Query points (e.g. one follower's state over time, shape (T, n)).
    vertices : array, shape (..., R, n)
        Hull vertices for each sample (the leaders' states at the same times), or (R, n).

    Returns
    -------
    array, shape (...)
        ``dist(point, Co{vertices})``.
    """
    p = np.asarray(points, dtype=float)
    return hull_distances(p[..., None, :], vertices)[..., 0]


def hull_distances(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """:func:`hull_distance` of several points per sample to that sample's hull, at once.

    The containment error ``dist(s_i, Co{v_k})`` of eqs. (11)-(12) of all Q followers: each
    face's least-squares set-up (its edge matrix and pseudo-inverse) depends on the vertices
    only, so it is built once per sample for all points instead of once per follower, and the
    samples are taken in blocks of about :data:`BLOCK` numbers, so the temporaries stay in
    cache and bounded for any record length or Q. The arithmetic per point is that of
    :func:`hull_distance` one follower at a time (tests compare the two on random hulls).

    Parameters
    ----------
    points : array, shape (..., Q, n)
        Q query points per sample (the followers' states s_i over time, shape (T, Q, n)).
    vertices : array, shape (..., R, n) or (R, n)
        The hull's vertices per sample (the leaders' states v_k), or one hull for all.

    Returns
    -------
    array, shape (..., Q)
        ``dist(points[..., i, :], Co{vertices})``.
    """
    p = np.asarray(points, dtype=float)
    v = np.asarray(vertices, dtype=float)
    if p.ndim < 2:
        raise ValueError(f"points: expected shape (..., Q, n), got {p.shape}")
    batch, (q, n) = p.shape[:-2], p.shape[-2:]
    if v.ndim < 2 or (v.ndim > 2 and v.shape[:-2] != batch) or v.shape[-1] != n:
        raise ValueError(f"vertices: expected shape {batch} + (R, {n}) or (R, {n}), got {v.shape}")
    if v.shape[-2] > MAX_EXACT_LEADERS:
        raise ValueError(
            f"vertices: expected at most {MAX_EXACT_LEADERS} leaders, got {v.shape[-2]}"
        )
    flat = p.reshape(-1, q, n)
    shared = v.ndim == 2  # one hull for every sample: its faces are set up once
    hulls = v if shared else v.reshape(-1, *v.shape[-2:])
    out = np.empty(flat.shape[:-1])
    step = max(1, BLOCK // max(1, q * n))
    for a in range(0, len(flat), step):
        out[a : a + step] = _block(flat[a : a + step], hulls if shared else hulls[a : a + step])
    return out.reshape(*batch, q)


def _block(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Distances of ``p`` (B, Q, n) to the hulls ``v`` ((B, R, n) or (R, n)): the smallest
    over the faces whose projection has non-negative barycentric coordinates. Squared
    distances are compared (the square root is monotone, so the minimum is the same) and
    rooted once."""
    r = v.shape[-2]
    diff = [p - v[..., k, None, :] for k in range(r)]  # p - base, one per vertex
    best = np.full(p.shape[:-1], np.inf)
    for size in range(1, r + 1):
        for face in combinations(range(r), size):
            base, rhs = v[..., face[0], None, :], diff[face[0]]
            if size == 1:
                np.minimum(best, _square(rhs), out=best)
                continue
            # Edge vectors E (..., 1, n, size-1); coordinates c minimise |p - base - E c|.
            E = np.swapaxes(v[..., face[1:], :] - base, -1, -2)[..., None, :, :]
            c = _coordinates(E, rhs)
            feasible = 1.0 - _sum(c) >= -TOL
            for j in range(size - 1):
                feasible &= c[..., j] >= -TOL
            move = E[..., 0] * c if size == 2 else np.einsum("...ij,...j->...i", E, c)
            np.minimum(best, _square(p - (base + move)), out=best, where=feasible)
    return np.sqrt(best)


def _sum(x: np.ndarray) -> np.ndarray:
    """``x.sum(axis=-1)`` left to right, as numpy sums fewer than 8 numbers (its pairwise
    sum beyond), without a reduction over a short trailing axis (several times slower)."""
    if x.shape[-1] >= 8:
        return x.sum(axis=-1)
    s = x[..., 0].copy()
    for j in range(1, x.shape[-1]):
        s += x[..., j]
    return s


def _square(x: np.ndarray) -> np.ndarray:
    """``|x|^2`` over the last axis, summed as ``numpy.linalg.norm`` sums it (see _sum)."""
    if x.shape[-1] >= 8:
        return np.add.reduce(x * x, axis=-1)
    s = x[..., 0] * x[..., 0]
    for j in range(1, x.shape[-1]):
        s += x[..., j] * x[..., j]
    return s


def _coordinates(E: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Minimum-norm least squares ``c`` of ``E c = rhs`` for a batch of small systems: the
    pseudo-inverse of each E once (E is (..., 1, n, k), shared by the Q right-hand sides of
    rhs (..., Q, n)); for one edge (a segment) in closed form, ``c = e.r / e.e`` (``c = 0``
    when the edge is 0, as the pseudo-inverse gives), ~50x faster than a batched SVD."""
    if E.shape[-1] == 1:
        e = E[..., 0]
        ee = np.einsum("...i,...i->...", e, e)
        er = np.einsum("...i,...i->...", e, rhs)
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(ee > 0, er / np.where(ee > 0, ee, 1.0), 0.0)
        return c[..., None]
    pinv = np.linalg.pinv(E[..., 0, :, :])[..., None, :, :]
    return np.einsum("...ij,...j->...i", pinv, rhs)
