"""Gaussian RBF grid: the separable evaluation equals the textbook formula (40)."""

from __future__ import annotations

import numpy as np
import pytest

from shipdp.controllers.rbf import GaussianGrid


@pytest.mark.parametrize("d, n, width", [(1, 4, None), (2, 3, 0.7), (3, 5, None), (4, 2, 1.3)])
def test_separable_basis_equals_direct_gaussians(d, n, width):
    grid = GaussianGrid(d, n, centre_range=1.5, width=width)
    rng = np.random.default_rng(d * 10 + n)
    x = rng.uniform(-2.5, 2.5, size=(7, 3, d))
    c = grid.centres()
    assert c.shape == (n**d, d)
    b = grid.basis_width
    # (40) with the full centre vectors, node by node
    direct = np.exp(-np.sum((x[:, :, None, :] - c[None, None]) ** 2, axis=-1) / (2.0 * b * b))
    h = grid.basis(x)
    assert h.shape == (7, 3, n**d)
    np.testing.assert_allclose(h, direct, rtol=1e-13, atol=1e-300)


def test_centres_cover_the_grid_once():
    grid = GaussianGrid(3, 5, centre_range=2.0)
    c = grid.centres()
    assert len({tuple(r) for r in c}) == 125
    assert set(np.unique(c)) == {-2.0, -1.0, 0.0, 1.0, 2.0}
    assert grid.basis_width == pytest.approx(1.0)  # default: the spacing


def test_squared_norm_without_forming_the_basis():
    grid = GaussianGrid(3, 5)
    x = np.random.default_rng(1).normal(size=(4, 3, 3))
    g = grid.factors(x)
    h = grid.basis_from_factors(g)
    np.testing.assert_allclose(grid.squared_norm_from_factors(g), np.sum(h * h, axis=-1), rtol=1e-13)
    # at the centre, analytically (sum_j exp(-c_j^2 / b^2))^3 with c = -2..2, b = 1
    expect = (1.0 + 2.0 * np.exp(-1.0) + 2.0 * np.exp(-4.0)) ** 3
    assert grid.centre_energy() == pytest.approx(expect, rel=1e-14)


def test_output_is_the_weighted_sum():
    grid = GaussianGrid(2, 4)
    rng = np.random.default_rng(2)
    x = rng.normal(size=(5, 3, 2))
    w = rng.normal(size=(5, 3, 16))
    h = grid.basis(x)
    np.testing.assert_allclose(GaussianGrid.output(w, h), np.sum(h * w, axis=-1), rtol=1e-13)


def test_grid_network_approximates_a_smooth_function():
    """Least-squares weights make the grid a good approximator (Assumption 2 is reachable)."""
    grid = GaussianGrid(2, 9, centre_range=2.0)
    rng = np.random.default_rng(3)
    xtr = rng.uniform(-1.5, 1.5, size=(2000, 1, 2))
    xte = rng.uniform(-1.5, 1.5, size=(500, 1, 2))

    def target(x):
        return np.sin(x[..., 0]) + 0.25 * x[..., 0] * x[..., 1]

    w, *_ = np.linalg.lstsq(grid.basis(xtr)[:, 0], target(xtr)[:, 0], rcond=None)
    pred = GaussianGrid.output(np.broadcast_to(w, (500, 1, w.size)), grid.basis(xte))
    assert np.max(np.abs(pred - target(xte))) < 0.02
    # a single node cannot do this: the test can fail
    coarse = GaussianGrid(2, 1, centre_range=2.0)
    wc, *_ = np.linalg.lstsq(coarse.basis(xtr)[:, 0], target(xtr)[:, 0], rcond=None)
    assert np.max(np.abs(coarse.basis(xte)[:, 0] @ wc - target(xte)[:, 0])) > 0.3


@pytest.mark.parametrize("kwargs", [dict(n_inputs=0), dict(nodes_per_input=0), dict(centre_range=0.0),
                                    dict(width=-1.0)])
def test_invalid_grids_are_rejected(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        GaussianGrid(**kwargs)
