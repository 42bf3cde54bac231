"""Results as a Modelica tool writes them: the "dsres" .mat (MATLAB v4) of Dymola and
OpenModelica, so that their readers (DyMat, OMPython, Dymola's own tools, the
Modelica buildingspy) open a cdasys run.

Matrices (the layout "binTrans": one signal per column of the character matrices):

- `Aclass`: the file class, rows "Atrajectory", "1.1", "", "binTrans";
- `name`, `description`: character matrices, signal i in column i; descriptions end in
  the unit in brackets ("cylinder pressure [Pa]");
- `dataInfo`: 4 rows per signal: data matrix (0: the abscissa time, 1: constants,
  2: time-varying), column with sign (a negative column is the same data negated: an
  alias), interpolation (0: linear), extrapolation (-1: undefined outside);
- `data_1`: constants, a row per constant (time first) at start and stop time;
- `data_2`: time-varying signals, a row per signal (time first), a column per sample.

Signals that are equal (or opposite) are stored once and share a column, as Modelica
tools store their aliases. Values are float64, lossless.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cdasys.components import units as U

if TYPE_CHECKING:
    from .results import Result


def _char_matrix(strings: list[str]) -> np.ndarray:
    """Strings as the columns of a character matrix (binTrans)."""
    width = max(1, max(len(s) for s in strings))
    m = np.full((width, len(strings)), " ", dtype="U1")
    for j, s in enumerate(strings):
        m[:len(s), j] = list(s)
    return m


def dsres_matrices(res: Result, names: list[str] | None = None) -> dict[str, np.ndarray]:
    """The dsres matrices of a Result (see the module doc)."""
    names = list(names or res.names())
    t = np.asarray(res.time, dtype=float)
    all_names = ["Time"] + names
    desc = ["Time [s]"] + [f"{res.descriptions.get(n, '')} [{U.pretty(res.unit(n))}]"
                           for n in names]
    info = np.zeros((4, len(all_names)), dtype=np.int32)
    info[:, 0] = [0, 1, 0, -1]
    const_rows = [t[[0, -1]]]
    var_rows = [t]
    seen: dict[bytes, int] = {}          # exact values -> column in data_2 (1-based)
    for j, n in enumerate(names, start=1):
        v = np.asarray(res.signals[n], dtype=float)
        if len(v) and np.all(v == v[0]) and np.isfinite(v[0]):
            const_rows.append(v[[0, -1]])
            info[:, j] = [1, len(const_rows), 0, -1]
            continue
        key, neg = v.tobytes(), (-v).tobytes()
        if key in seen:
            col = seen[key]
        elif neg in seen and np.any(v != 0):
            col = -seen[neg]
        else:
            var_rows.append(v)
            col = seen[key] = len(var_rows)
        info[:, j] = [2, col, 0, -1]
    return {"Aclass": np.ascontiguousarray(_char_matrix(["Atrajectory", "1.1", "", "binTrans"]).T),
            "name": _char_matrix(all_names), "description": _char_matrix(desc),
            "dataInfo": info, "data_1": np.array(const_rows, dtype=float),
            "data_2": np.array(var_rows, dtype=float)}


def write_dsres(res: Result, path: str | Path, names: list[str] | None = None) -> Path:
    """Write the dsres .mat (MATLAB v4) through a temporary name renamed at the end."""
    from scipy.io import savemat

    from .store import atomic_path
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        savemat(fh, dsres_matrices(res, names), format="4")
    return path
