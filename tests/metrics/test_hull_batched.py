"""The batched hull distance of all followers (issue 20) against the former one-follower-at-a-
time computation, on random hulls, and the shared RMSE integrand against rmse itself."""

from __future__ import annotations

import json
from itertools import combinations

import numpy as np
import pytest

from fodesign.metrics import containment_metrics, hull, hull_distance, hull_distances, rmse
from fodesign.metrics.integrals import rmse_of_squares


def _former(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """fodesign/metrics.py's hull_distance at c93da1b (one point set, pinv per face)."""
    p, v = np.asarray(points, float), np.asarray(vertices, float)
    if v.ndim == 2:
        v = np.broadcast_to(v, p.shape[:-1] + v.shape)
    r = v.shape[-2]
    best = np.full(p.shape[:-1], np.inf)
    for size in range(1, r + 1):
        for face in combinations(range(r), size):
            base = v[..., face[0], :]
            if size == 1:
                best = np.minimum(best, np.linalg.norm(p - base, axis=-1))
                continue
            E = np.swapaxes(v[..., face[1:], :] - base[..., None, :], -1, -2)
            rhs = p - base
            if size == 2:
                e = E[..., 0]
                ee, er = np.einsum("...i,...i->...", e, e), np.einsum("...i,...i->...", e, rhs)
                with np.errstate(divide="ignore", invalid="ignore"):
                    c = np.where(ee > 0, er / np.where(ee > 0, ee, 1.0), 0.0)[..., None]
            else:
                c = np.einsum("...ij,...j->...i", np.linalg.pinv(E), rhs)
            ok = (c >= -1e-12).all(axis=-1) & (1.0 - c.sum(axis=-1) >= -1e-12)
            d = np.linalg.norm(p - (base + np.einsum("...ij,...j->...i", E, c)), axis=-1)
            best = np.where(ok, np.minimum(best, d), best)
    return best


def _case(seed: int, r: int, n: int, q: int, t: int = 40):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(t, r, n))
    if r > 2:  # a degenerate face (two leaders at one point) on some samples
        v[::7, 1] = v[::7, 0]
    p = rng.normal(size=(t, q, n)) * 1.5
    p[::5, 0] = v[::5, :].mean(axis=1)  # inside: distance 0 (or rounding) for some samples
    return p, v


@pytest.mark.parametrize("r", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("n", [1, 2, 3, 9])
def test_batched_equals_the_former_per_follower_distance(r, n, monkeypatch):
    p, v = _case(100 * r + n, r, n, q=4)
    want = np.stack([_former(p[:, i], v) for i in range(4)], axis=1)
    got = hull_distances(p, v)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)
    monkeypatch.setattr(hull, "BLOCK", 3 * n)  # one sample per block: the blocks add nothing
    np.testing.assert_array_equal(hull_distances(p, v), got)
    # one hull for every sample, and the one-point-set front end
    np.testing.assert_allclose(hull_distances(p, v[0]), np.stack(
        [_former(p[:, i], v[0]) for i in range(4)], 1), rtol=1e-12, atol=1e-14)  # fmt: skip
    np.testing.assert_array_equal(hull_distance(p[:, 2], v), got[:, 2])


def test_batched_distance_checks_its_shapes():
    p, v = _case(1, 3, 2, q=2)
    with pytest.raises(ValueError, match="^vertices: expected shape"):
        hull_distances(p, v[:-1])
    with pytest.raises(ValueError, match="^points: expected shape"):
        hull_distances(p[0, 0], v)


def test_containment_metrics_with_given_distances_are_the_same():
    p, v = _case(7, 3, 3, q=3, t=400)
    t = np.linspace(0.0, 8.0, 400)
    d = hull_distances(p, v)
    a = containment_metrics(t, p, v, transient=2.0, schedule=(3.0, 5.0), faults=True)
    b = containment_metrics(t, p, v, transient=2.0, schedule=(3.0, 5.0), faults=True,
                            distances=d)  # fmt: skip
    assert json.dumps(a.as_dict()) == json.dumps(b.as_dict())  # NaN equal to NaN
    # the shared integrand gives rmse itself, window by window
    sq = np.mean(d**2, axis=1)
    for after, until in ((0.0, None), (2.0, 3.0), (5.0, 8.0)):
        assert rmse_of_squares(t, sq, after=after, until=until) == rmse(t, d, after=after,
                                                                        until=until)  # fmt: skip
