"""What the loop saves: :class:`SaveAt` says which samples, :class:`Recorder` keeps them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SaveAt", "Recorder"]


@dataclass(frozen=True)
class SaveAt:
    """Save every ``every``-th controller sample (1: all of them).

    Pass ``save=None`` to :func:`~shipdp.sim.simulate` to keep no time series
    at all (metrics are streamed either way).
    """

    every: int = 1

    def __post_init__(self) -> None:
        if int(self.every) < 1:
            raise ValueError(f"SaveAt.every must be >= 1, got {self.every}")


class Recorder:
    """Buffers of named (N, d) signals at the saved samples ``k = 0, every, 2 every, ... <= K``.

    Signals are named at their first :meth:`record`, so new ones (an
    observer's estimate, a sensor's reading) need no change here.
    """

    def __init__(self, save: SaveAt | None, n: int, kmax: int):
        self.every = None if save is None else int(save.every)
        self.index = np.arange(0, kmax + 1, self.every) if self.every else np.arange(0)
        self._n, self._next = n, 0
        self.buffers: dict[str, np.ndarray] = {}

    def due(self, k: int) -> bool:
        """True if sample ``k`` is saved."""
        return self._next < self.index.shape[0] and self.index[self._next] == k

    def record(self, k: int, signals: dict[str, np.ndarray]) -> None:
        """Store the signals of sample ``k`` if it is due."""
        if not self.due(k):
            return
        for name, v in signals.items():
            v = v.reshape(self._n, -1)
            buf = self.buffers.get(name)
            if buf is None:
                buf = self.buffers[name] = np.full((self._n, self.index.shape[0], v.shape[1]), np.nan)
            buf[:, self._next] = v
        self._next += 1

    def record_many(self, ks: np.ndarray, signals: dict[str, np.ndarray]) -> None:
        """:meth:`record` of the samples ``ks`` (K,), the next K due, with ``signals[name][j]`` (K, N, d) those of
        sample ``ks[j]`` (a compiled loop's block)."""
        s, j = len(ks), self._next
        if not np.array_equal(self.index[j:j + s], ks):
            raise ValueError(f"record_many: samples {list(ks)[:3]}... are not the next ones due")
        for name, v in signals.items():
            v = v.reshape(s, self._n, -1)
            buf = self.buffers.get(name)
            if buf is None:
                buf = self.buffers[name] = np.full((self._n, self.index.shape[0], v.shape[2]), np.nan)
            buf[:, j:j + s] = v.transpose(1, 0, 2)
        self._next += s

    def series(self, stop: int | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Saved sample indices and buffers, cut before sample ``stop`` if given."""
        keep = self.index < stop if stop is not None else slice(None)
        return self.index[keep], {k: v[:, keep] for k, v in self.buffers.items()}
