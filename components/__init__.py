"""The cdasys component library, one physical domain per folder.

Importing this package registers every component type (`REGISTRY`, by class name).
"""

from . import electrical, engine, fluid, mhsg, rotational, signal, thermal  # noqa: F401  (registration)
from .base import REGISTRY, Component, SampledBlock

__all__ = ["REGISTRY", "Component", "SampledBlock", "load_all"]


def load_all() -> dict[str, type[Component]]:
    """Every registered component type, by name."""
    return dict(sorted(REGISTRY.items()))
