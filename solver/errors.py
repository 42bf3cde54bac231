"""The errors of a simulation run: a failure of the integrator (with what was computed
before it) and an interrupt by the user."""

from __future__ import annotations

from typing import Any

import numpy as np


class SimulationError(RuntimeError):
    """The integrator failed. `result` holds everything computed before the failure."""

    def __init__(self, message: str, result: Any = None):
        super().__init__(message)
        self.result = result
        #: the output points integrated by the bisection up to the failure instant
        self.partial: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []


class SimulationInterrupted(SimulationError):
    """The user interrupted the run (Ctrl-C); `result` holds what was computed."""
