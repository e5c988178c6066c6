"""Gaussian radial-basis-function networks on a regular grid, eqs. (40)-(43).

One network per output axis ``k`` (paper: ``f_hat_k = H_k(X)^T W_k``). Each
node ``i`` has the Gaussian activation

    h_i(X) = exp(-|X - c_i|^2 / (2 b^2))                                  (40)

with the centres ``c_i`` on the full tensor grid of ``nodes_per_input``
evenly spaced values in ``[-centre_range, centre_range]`` per input
dimension, and one width ``b`` for every node. Because the Gaussian of a
squared Euclidean distance factorises,

    h_i(X) = prod_d exp(-(X_d - c_{i,d})^2 / (2 b^2)),

the ``n^D`` activations are outer products of ``D`` vectors of ``n``
one-dimensional Gaussians: ``D n`` exponentials instead of ``n^D``. Node
``i`` has the grid multi-index ``(i_1, ..., i_D)`` with
``i = i_1 + n i_2 + ... + n^(D-1) i_D`` (the first input varies fastest:
with this order the last, largest outer product has the longest inner
loop).

Arrays carry a leading vessel axis ``N`` and an axis ``A`` over the output
networks (3 in shipdp): inputs ``(N, A, D)``, basis ``(N, A, n^D)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["GaussianGrid"]


@dataclass(frozen=True)
class GaussianGrid:
    """Separable Gaussian RBF grid shared by the ``A`` output networks.

    Parameters
    ----------
    n_inputs : int
        Input dimension ``D`` of each network (inputs are expected normalised,
        dimensionless).
    nodes_per_input : int
        Grid points ``n`` per input dimension; ``n^D`` nodes per network.
    centre_range : float
        Centres span ``[-centre_range, centre_range]`` in every dimension.
    width : float, optional
        Gaussian width ``b`` (same units as the inputs); default: the grid
        spacing ``2 centre_range / (n - 1)``.
    """

    n_inputs: int = 3
    nodes_per_input: int = 5
    centre_range: float = 2.0
    width: float | None = None

    def __post_init__(self) -> None:
        if self.n_inputs < 1:
            raise ValueError("n_inputs: must be >= 1")
        if self.nodes_per_input < 1:
            raise ValueError("nodes_per_input: must be >= 1")
        if not self.centre_range > 0:
            raise ValueError("centre_range: must be > 0")
        if self.width is not None and not self.width > 0:
            raise ValueError("width: must be > 0")

    @property
    def n_nodes(self) -> int:
        """Nodes per network, ``n^D``."""
        return self.nodes_per_input ** self.n_inputs

    @cached_property
    def centres_1d(self) -> np.ndarray:
        """The ``n`` grid values of one input dimension, shape (n,) (read-only)."""
        c = np.zeros(1) if self.nodes_per_input == 1 else np.linspace(-self.centre_range, self.centre_range,
                                                                        self.nodes_per_input)
        c.flags.writeable = False
        return c

    @cached_property
    def basis_width(self) -> float:
        """Gaussian width ``b``."""
        if self.width is not None:
            return float(self.width)
        if self.nodes_per_input == 1:
            return float(self.centre_range)
        return 2.0 * self.centre_range / (self.nodes_per_input - 1)

    def centres(self) -> np.ndarray:
        """Every node centre ``c_i``, shape (n^D, D), in node order (first input fastest)."""
        grids = np.meshgrid(*([self.centres_1d] * self.n_inputs), indexing="ij")
        return np.stack([g.ravel(order="F") for g in grids], axis=1)

    def factors(self, x: np.ndarray) -> np.ndarray:
        """One-dimensional Gaussians ``exp(-(x_d - c_j)^2 / (2 b^2))``.

        Parameters
        ----------
        x : ndarray, shape (N, A, D)

        Returns
        -------
        ndarray, shape (N, A, D, n)
        """
        t = x[..., None] - self.centres_1d
        t *= t
        t *= -0.5 / self.basis_width**2
        return np.exp(t, out=t)

    def basis(self, x: np.ndarray) -> np.ndarray:
        """Activations ``H(X)`` (40) of every node, shape (N, A, n^D), from inputs (N, A, D)."""
        return self.basis_from_factors(self.factors(x))

    @staticmethod
    def basis_from_factors(g: np.ndarray) -> np.ndarray:
        """Outer product over the input dimension of factors (N, A, D, n) -> (N, A, n^D)."""
        h = g[:, :, 0]
        for d in range(1, g.shape[2]):
            # h_new[j * len(h) + i] = g_d[j] h[i]; einsum measured faster than a broadcast multiply here
            h = np.einsum("naj,nai->naji", g[:, :, d], h).reshape(h.shape[0], h.shape[1], -1)
        return h

    @staticmethod
    def output(weights: np.ndarray, basis: np.ndarray) -> np.ndarray:
        """Network outputs ``f_hat_k = H_k^T W_k`` (41)-(43), shape (N, A)."""
        return np.einsum("naj,naj->na", basis, weights)

    @staticmethod
    def squared_norm_from_factors(g: np.ndarray) -> np.ndarray:
        """``|H(X)|^2`` per (vessel, axis) without forming ``H``: ``prod_d sum_j g_dj^2``; (N, A)."""
        return np.prod(np.einsum("nadj,nadj->nad", g, g), axis=-1)

    def centre_energy(self) -> float:
        """``|H(0)|^2``, the squared basis norm with every input at the grid centre."""
        g = self.factors(np.zeros((1, 1, self.n_inputs)))
        return float(self.squared_norm_from_factors(g)[0, 0])
