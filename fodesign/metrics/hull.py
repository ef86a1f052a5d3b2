"""The exact Euclidean distance from points to the convex hull of a few vertices."""

from __future__ import annotations

from itertools import combinations

import numpy as np

MAX_EXACT_LEADERS = 10


def hull_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Euclidean distance from points to the convex hull of vertices, exactly.

    The distance to a polytope is attained in the relative interior of one of its faces, so
    for each subset of vertices the point is projected onto the subset's affine hull (least
    squares in barycentric coordinates); projections with non-negative coordinates are points
    of the hull and the smallest such distance is the answer. Every sample is solved at once.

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
    v = np.asarray(vertices, dtype=float)
    if v.ndim == 2:
        v = np.broadcast_to(v, p.shape[:-1] + v.shape)
    if v.shape[:-2] != p.shape[:-1] or v.shape[-1] != p.shape[-1]:
        raise ValueError(
            f"vertices: expected shape {p.shape[:-1]} + (R, {p.shape[-1]}), got {v.shape}"
        )
    r = v.shape[-2]
    if r > MAX_EXACT_LEADERS:
        raise ValueError(f"vertices: expected at most {MAX_EXACT_LEADERS} leaders, got {r}")
    best = np.full(p.shape[:-1], np.inf)
    for size in range(1, r + 1):
        for face in combinations(range(r), size):
            base = v[..., face[0], :]
            if size == 1:
                d = np.linalg.norm(p - base, axis=-1)
                best = np.minimum(best, d)
                continue
            # Edge vectors E (..., n, size-1); coordinates c minimise |p - base - E c|.
            E = np.swapaxes(v[..., face[1:], :] - base[..., None, :], -1, -2)
            rhs = p - base
            c = _lstsq_batched(E, rhs)
            lam0 = 1.0 - c.sum(axis=-1)
            feasible = (c >= -1e-12).all(axis=-1) & (lam0 >= -1e-12)
            proj = base + np.einsum("...ij,...j->...i", E, c)
            d = np.linalg.norm(p - proj, axis=-1)
            best = np.where(feasible, np.minimum(best, d), best)
    return best


def _lstsq_batched(E: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Minimum-norm least squares for a batch of small systems via pseudo-inverses; for one
    edge (a segment, the two-leader hull) in closed form, ``c = e.r / e.e`` (``c = 0`` when
    the edge is 0, as the pseudo-inverse gives), ~50x faster than a batched SVD."""
    if E.shape[-1] == 1:
        e = E[..., 0]
        ee = np.einsum("...i,...i->...", e, e)
        er = np.einsum("...i,...i->...", e, rhs)
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(ee > 0, er / np.where(ee > 0, ee, 1.0), 0.0)
        return c[..., None]
    return np.einsum("...ij,...j->...i", np.linalg.pinv(E), rhs)
