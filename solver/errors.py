"""The errors of the solver: a problem found while compiling a model (CompileError,
BalanceError), a failure of the integrator (with what was computed before it) and an
interrupt by the user."""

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


class CompileError(Exception):
    """A problem found while compiling a model; `where` names the component or file."""

    def __init__(self, message: str, where: str | None = None, hint: str | None = None):
        super().__init__(message)
        self.message, self.where, self.hint = message, where, hint

    def __str__(self) -> str:
        return self.message + (f" ({self.hint})" if self.hint else "")


class BalanceError(CompileError):
    """Too many or too few equations, or equations that cannot be matched to unknowns."""
