"""cdasys: acausal, unit-checked component models of cylinder-deactivation engines with a
48V mild-hybrid starter-generator, compiled to CasADi.

The installed package holds `cdasys.components` (the component library), `cdasys.systems`
(netlists, the graph, the Python API; the studies built on a model in
`cdasys.systems.studies`), `cdasys.solver` (the compile pipeline, integration, results)
and `cdasys.cli` (the `cdasys` command, with `cdasys.commands` and `cdasys.tools`). In a
source checkout these live in the top-level folders `components/`, `systems/` and
`solver/`.
"""

from __future__ import annotations

import os as _os

# In a source checkout (running from the repository without installing), the subpackages
# are the top-level folders beside this one.
_root = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if _os.path.isfile(_os.path.join(_root, "pyproject.toml")) and _os.path.isdir(
        _os.path.join(_root, "components")) and not _os.path.isdir(
        _os.path.join(_os.path.dirname(__file__), "components")):
    __path__.append(_root)  # type: ignore[name-defined]  # noqa: F821

__version__ = "0.1.0"


def __getattr__(name: str):  # lazy public API, so `import cdasys` stays fast
    if name in ("load", "Model", "run"):
        from .api import Model, load, run
        return {"load": load, "Model": Model, "run": run}[name]
    if name == "open_result":
        from cdasys.solver.store import open_result
        return open_result
    raise AttributeError(name)
