"""Netlists: YAML files of components and connections, subsystems and overlays.

A netlist is read in three steps, each with line numbers for its messages:

1. `load_document` (systems/overlay.py): the file, its sections' shapes checked, merged
   onto the files it `extends:` (overlays);
2. `expand` (systems/expand.py): subsystems replaced by their components (names
   prefixed with the instance name, `$parameter` references and expressions evaluated by
   systems/expressions.py, exposed ports mapped), and command-line overrides applied;
3. `systems.build`: types resolved, parameter values converted to SI with their
   dimensions checked, the graph checked, and Component objects made.

Reading is bounded (systems/yamlio.py, docs/robustness.md). The format is documented in
docs/netlist.md.
"""

from __future__ import annotations

from pathlib import Path

from .expand import (
    COMPONENT_KEYS,
    At,
    ComponentSpec,
    ConnectionSpec,
    Expanded,
    Overrides,
    expand,
)
from .expressions import evaluate
from .overlay import TOP_KEYS, load_document
from .yamlio import LDict, NetlistError, did_you_mean, load_yaml


def load_sections(path: str | Path, keys: set[str], shape: str,
                  section: str = "section") -> LDict:
    """A YAML file that is a mapping of known sections (sweep files, synth specs):
    `shape` says what it should be when it is not a mapping; an unknown section is an
    error at its line with a "did you mean"."""
    doc = load_yaml(Path(path), str(path))
    if not isinstance(doc, LDict):
        raise NetlistError(shape, f"{path}:1")
    for k in doc:
        if k not in keys:
            raise NetlistError(f"unknown {section} '{k}'", doc.where(k),
                               did_you_mean(k, keys) or
                               f"sections: {', '.join(sorted(keys))}")
    return doc


__all__ = ["At", "COMPONENT_KEYS", "ComponentSpec", "ConnectionSpec", "Expanded",
           "Overrides", "TOP_KEYS", "did_you_mean", "evaluate", "expand", "load_document",
           "load_sections"]
