"""Open-loop constant body-frame force, passed straight to the actuator."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ControllerContext, Measurement, Reference

__all__ = ["OpenLoop"]


@dataclass(frozen=True)
class OpenLoop:
    """Constant command ``force = [tau_x, tau_y, tau_n]`` (N, N, N m).

    The command is not clipped here: the plant's actuator applies its
    dead-zone and saturation.
    """

    force: tuple = (0.0, 0.0, 0.0)

    def init(self, context: ControllerContext, measurement: Measurement, reference: Reference) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.force, dtype=float), (context.batch_size, 3)).copy()

    def step(self, state: np.ndarray, measurement: Measurement, reference: Reference):
        return state.copy(), state
