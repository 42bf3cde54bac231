"""The compile pipeline (flattening to a CasADi DAE), integration and results."""

from .pipeline import STEPS, Compiled, compile_model
from .results import Result
from .simulate import Experiment, SimulationError, Simulator, simulate

__all__ = ["STEPS", "Compiled", "compile_model", "Result", "Experiment", "SimulationError",
           "Simulator", "simulate"]
