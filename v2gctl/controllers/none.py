"""The no-control baseline: every hub idle all day."""

from __future__ import annotations

import numpy as np

from v2gctl.controllers.base import Controller, Observation


class NoControl(Controller):
    """Hubs stay idle: the paper's baseline rows."""

    description = "no control: every hub idle (the paper's baseline)"

    def act(self, observation: Observation) -> np.ndarray:
        return np.zeros((self.context.n_hubs, 2))
