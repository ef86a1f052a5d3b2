"""IT2 fuzzy bases (2), memberships (10), output (1)/(3) and the rank measurement."""

from __future__ import annotations

import dataclasses
import itertools

import casadi as ca
import numpy as np
import pytest

from fodesign.scenario.fields import frozen_array
from fodesign.scenario.model import FuzzySpec
from fodesign.symbolic import (
    basis_conditioning,
    basis_function,
    footprint_violations,
    membership_function,
    output_function,
    rule_table,
)


def with_rules(fz, rule_base):
    return dataclasses.replace(fz, rule_base=rule_base)


def spec(lc, ls, uc, us, rule_base="paired", q=0.5):
    return FuzzySpec(
        rule_base=rule_base, q=q, lower_centers=frozen_array(lc), lower_spreads=frozen_array(ls),
        upper_centers=frozen_array(uc), upper_spreads=frozen_array(us),
    )  # fmt: skip


def plain_basis(fz, s):
    """The quotient of (2) itself (fine near the centres)."""
    n, r = fz.lower_centers.shape
    rules = rule_table(fz)
    out = []
    for c, sig in ((fz.lower_centers, fz.lower_spreads), (fz.upper_centers, fz.upper_spreads)):
        mu = np.exp(-((s[:, None] - c) ** 2) / (2 * sig**2))
        w = np.array([np.prod(mu[np.arange(n), rule]) for rule in rules])
        out.append(w / w.sum())
    return out


@pytest.mark.parametrize("rule_base", ["paired", "grid"])
def test_bases_sum_to_one_and_stay_finite_far_away(paper, rule_base):
    fz = with_rules(paper.fuzzy, rule_base)
    f = basis_function(fz)
    s = ca.SX.sym("s", 3)
    jac = ca.Function("j", [s], [ca.jacobian(ca.vertcat(*f(s)), s)])
    rng = np.random.default_rng(0)
    points = [rng.normal(0, scale, 3) for scale in (1, 1e2, 1e4, 1e6) for _ in range(5)]
    points += [np.array([1e6, -1e6, 1e6]), np.array([-1e6, 0.0, 3.0]), np.zeros(3)]
    for p in points:
        lower, upper = (np.asarray(x).ravel() for x in f(p))
        for b in (lower, upper):
            assert np.all(np.isfinite(b)) and np.all(b >= 0)
            assert abs(b.sum() - 1) < 1e-14
        assert np.all(np.isfinite(np.asarray(jac(p))))


@pytest.mark.parametrize("rule_base", ["paired", "grid"])
def test_softmax_form_equals_the_plain_quotient_in_the_box(paper, rule_base):
    fz = with_rules(paper.fuzzy, rule_base)
    f = basis_function(fz)
    rng = np.random.default_rng(1)
    for _ in range(20):
        s = rng.uniform(-65, 65, 3)
        for got, want in zip(f(s), plain_basis(fz, s), strict=True):
            np.testing.assert_allclose(np.asarray(got).ravel(), want, rtol=1e-13, atol=1e-16)


def test_lower_membership_below_upper_on_the_paper_sets(paper):
    assert footprint_violations(paper.fuzzy) == []
    mu = membership_function(paper.fuzzy)
    for s in np.random.default_rng(2).uniform(-200, 200, (200, 3)):
        lo, up = (np.asarray(x) for x in mu(s))
        assert lo.shape == (3, 5) and np.all(lo <= up)


def test_footprint_check_is_exact():
    # set 0: valid; set 1: lower wider than upper; set 2: shifted centres (sup at finite x)
    fz = spec([[0.0, 0.0, 0.0]], [[1.0, 2.0, 1.0]], [[0.0, 0.0, 0.5]], [[2.0, 1.0, 2.0]])
    bad = {(k, j): sup for k, j, sup in footprint_violations(fz)}
    assert set(bad) == {(0, 1), (0, 2)} and bad[(0, 1)] == np.inf
    x = np.linspace(-5, 5, 200001)
    sampled = np.max(-(x**2) / 2 + (x - 0.5) ** 2 / 8)
    assert abs(bad[(0, 2)] - sampled) < 1e-8
    mu = membership_function(fz)
    lo, up = (np.asarray(m) for m in mu([x[np.argmax(-(x**2) / 2 + (x - 0.5) ** 2 / 8)]]))
    assert lo[0, 2] > up[0, 2]


def test_grid_and_paired_agree_where_they_must(paper):
    rng = np.random.default_rng(3)
    # one set per component: one rule either way, basis identically 1
    one = spec([[0.1], [0.2]], [[1.0], [2.0]], [[0.1], [0.2]], [[1.5], [2.5]])
    for fz in (one, with_rules(one, "grid")):
        assert fz.n_rules == 1 and rule_table(fz).shape == (1, 2)
        for s in rng.normal(0, 10, (5, 2)):
            assert all(float(b) == 1.0 for b in basis_function(fz)(s))
    # one component: the grid is the paired rule base
    row = paper.fuzzy
    single = spec(row.lower_centers[:1], row.lower_spreads[:1], row.upper_centers[:1],
                  row.upper_spreads[:1])  # fmt: skip
    fp, fg = basis_function(single), basis_function(with_rules(single, "grid"))
    for s in rng.normal(0, 30, (10, 1)):
        for a, b in zip(fp(s), fg(s), strict=True):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_rule_tables(paper):
    assert np.array_equal(rule_table(paper.fuzzy), np.repeat(np.arange(5)[:, None], 3, 1))
    grid = rule_table(with_rules(paper.fuzzy, "grid"))
    assert grid.shape == (125, 3)
    assert [tuple(r) for r in grid] == list(itertools.product(range(5), repeat=3))


def test_type_reduced_output(paper):
    fz = paper.fuzzy
    f = output_function(fz, n_out=2)
    rng = np.random.default_rng(4)
    s = rng.uniform(-20, 20, 3)
    th_l, th_r = rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    L, R = plain_basis(fz, s)
    want = fz.q * th_l.T @ L + (1 - fz.q) * th_r.T @ R  # eq. (1) with (2)
    got = np.asarray(f(s, th_l.ravel(), th_r.ravel())).ravel()
    np.testing.assert_allclose(got, want, rtol=1e-13)
    with pytest.raises(ValueError, match="n_out"):
        output_function(fz, n_out=0)


def test_grid_basis_is_ill_conditioned_paired_is_not(paper):
    paired = basis_conditioning(paper.fuzzy, paper.state_box, samples=1500)
    grid = basis_conditioning(with_rules(paper.fuzzy, "grid"), paper.state_box, samples=1500)
    assert paired.rank_lower == paired.rank_upper == 5
    assert grid.n_rules == 125
    assert grid.cond_lower > 1e3 * paired.cond_lower and grid.cond_upper > 1e3 * paired.cond_upper
    loose = basis_conditioning(
        with_rules(paper.fuzzy, "grid"), paper.state_box, samples=1500, rtol=1e-8
    )
    assert loose.rank_lower < 125 and loose.rank_upper < 125
    # the singular values are those of the sampled basis matrix
    assert np.all(np.diff(grid.singular_lower) <= 0)
    with pytest.raises(ValueError, match="box"):
        basis_conditioning(paper.fuzzy, np.zeros((2, 2)))
