"""Calls into the Python code of a user's component library (a netlist's `library:`).

An exception raised there is the user's code failing, not cdasys: it becomes a
ComponentError that names the component and the line of the library file. The
components of cdasys itself are not wrapped: an exception there is a bug of cdasys and
stays one (cdasys/failures.py reports it as such)."""

from __future__ import annotations

import sys
import traceback
from pathlib import Path
from typing import Any

import pint

from cdasys.components import fn
from cdasys.components.base import Component, ComponentError

USER_MODULE_PREFIX = "cdasys_user_"


def user_call(comp: Component | tuple[type, str], method: str, call: Any, *args: Any) -> Any:
    """Call a component's own code (`comp`, or its (class, name) before it exists); for
    a component of a user's library (a netlist's `library:`), an exception it raises
    becomes a ComponentError naming the component and the line of the library file. The
    library components of cdasys are not wrapped: an exception there is a bug of cdasys
    and stays one."""
    cls, name = comp if isinstance(comp, tuple) else (type(comp), comp.name)
    if not cls.__module__.startswith(USER_MODULE_PREFIX):
        return call(*args)
    try:
        return call(*args)
    except (ComponentError, pint.DimensionalityError, fn.DimensionMismatch,
            pint.OffsetUnitCalculusError):
        raise
    except Exception as exc:  # noqa: BLE001 - the user's code, said as such
        tb = traceback.extract_tb(exc.__traceback__)
        src = sys.modules[cls.__module__].__file__
        line = next((f"{Path(fr.filename).name}:{fr.lineno}" for fr in reversed(tb)
                     if fr.filename == src), Path(str(src)).name)
        what = f"{type(exc).__name__}: {' '.join(str(exc).split())[:120]}"
        raise ComponentError(f"{name} ({cls.__name__}): its {method}() raised "
                             f"{what} at {line}", where=name,
                             hint="fix the component in its library file") from None
