"""The 48V mild-hybrid starter-generator: pulley, machine, its controller and the
torque indices of the paper."""

from .controller import MHSGController
from .machine import MHSG, Pulley

__all__ = ["MHSG", "Pulley", "MHSGController"]
