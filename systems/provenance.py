"""Where a run came from: the command line, every override, the cdasys version (and the
git commit when cdasys runs from a checkout), the model's hash. Written into
summary.json and the results store."""

from __future__ import annotations

import functools
import hashlib
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source checkout cdasys runs from (with '-dirty' when it has
    uncommitted changes); None for an installed package."""
    root = Path(__file__).resolve().parent.parent
    if not (root / ".git").exists() or not (root / "pyproject.toml").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                              capture_output=True, text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("-dirty" if dirty else "") if head else None


def version_text() -> str:
    from cdasys import __version__
    c = git_commit()
    return f"cdasys {__version__}" + (f" (git {c})" if c else "")


def model_hash(sim: Any) -> str:
    """A hash of the compiled equations (the DAE function's key) and every parameter,
    start and held value: two runs with one hash simulate the same model."""
    dae = sim.dae
    h = hashlib.sha256(str(sim.key).encode())
    for a in (dae.p0, dae.x0, dae.z0, dae.d0):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()[:16]


def provenance(model: Any, sim: Any, command: list[str] | None = None) -> dict[str, Any]:
    """The provenance block of summary.json."""
    from cdasys import __version__
    argv = command if command is not None else ["python"] + sys.argv
    out: dict[str, Any] = {
        "command_line": shlex.join(str(a) for a in argv),
        "overrides": {str(k): override_text(v)
                      for k, v in getattr(model, "_overrides", {}).items()},
        "cdasys_version": __version__,
        "model": str(model.path),
        "model_hash": model_hash(sim),
        "python": sys.version.split()[0],
    }
    c = git_commit()
    if c:
        out["git_commit"] = c
    return out


def override_text(v: Any) -> Any:
    """An override as summary.json holds it: its value (a number, text, bool or None), else
    its text."""
    v = getattr(v, "value", v)  # At(value, where) of the netlist loader
    return v if isinstance(v, (int, float, str, bool)) or v is None else str(v)
