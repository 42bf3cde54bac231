"""What the `cdasys` command says about an exception that no check turned into a message.

Every problem in the user's input is caught where it is found and said in one line with
its file:line (NetlistError, CompileError, ComponentError). An exception that reaches
the top anyway is one of two things, told apart by where it was raised:

- in the Python code of a user's `library:` (a component's `equations()`, a sampled
  block's `update()`): the user's code failed; the message names its file and line
  (exit code 2, like any other bad input);
- anywhere else: a bug in cdasys. The message says so, with the place in cdasys and a
  request to report it (exit code `INTERNAL`, distinct from bad input), never dressed
  up as a problem of the input.
"""

from __future__ import annotations

import os
import traceback
from pathlib import Path
from types import TracebackType

from cdasys.solver.usercode import USER_MODULE_PREFIX

#: exit code of an internal error (sysexits.h EX_SOFTWARE)
INTERNAL = 70


def _roots() -> list[Path]:
    import cdasys
    import cdasys.components
    import cdasys.solver
    import cdasys.systems
    return [Path(m.__file__).resolve().parent for m in
            (cdasys, cdasys.components, cdasys.solver, cdasys.systems)
            if getattr(m, "__file__", None)]


def _frames(tb: TracebackType | None) -> list[tuple[str, int, str, str]]:
    """(file, line, function, module) of each frame, outermost first."""
    out = []
    while tb is not None:
        f = tb.tb_frame
        out.append((f.f_code.co_filename, tb.tb_lineno, f.f_code.co_name,
                    str(f.f_globals.get("__name__", ""))))
        tb = tb.tb_next
    return out


def _short(msg: str, n: int = 160) -> str:
    s = " ".join(str(msg).split())
    return s if len(s) <= n else s[: n - 3] + "..."


def user_code_error(exc: BaseException) -> str | None:
    """The one-line message for an exception raised in a user's library code, or None
    when the exception did not pass through one."""
    user = [fr for fr in _frames(exc.__traceback__) if fr[3].startswith(USER_MODULE_PREFIX)]
    if not user:
        return None
    file, line, func, _ = user[-1]
    what = f"{type(exc).__name__}: {_short(exc)}" if str(exc) else type(exc).__name__
    return (f"{file}:{line}: the library code raised {what} (in {func}(); this is the "
            "user component's code, not the netlist: fix it there)")


def internal_error(exc: BaseException) -> str:
    """The one-line message for a bug in cdasys: where in cdasys, and a request."""
    roots = _roots()
    mine = []
    for fr in _frames(exc.__traceback__):
        p = Path(fr[0]).resolve()
        for r in roots:
            if p.is_relative_to(r):
                mine.append((f"{r.name}/{p.relative_to(r)}", fr[1], fr[2]))
    loc = f"{mine[-1][0]}:{mine[-1][1]} in {mine[-1][2]}()" if mine else "an unknown place"
    what = f"{type(exc).__name__}: {_short(exc)}" if str(exc) else type(exc).__name__
    return (f"internal error in cdasys at {loc}: {what} -- this is a bug in cdasys, not "
            "a problem of your input; please report it to the cdasys maintainers with the "
            "netlist and the command (CDASYS_TRACEBACK=1 prints the traceback)")


def describe(exc: BaseException) -> tuple[str, int]:
    """(message, exit code) for an exception that no check caught."""
    if os.environ.get("CDASYS_TRACEBACK"):
        traceback.print_exception(exc)
    msg = user_code_error(exc)
    if msg is not None:
        return msg, 2
    return internal_error(exc), INTERNAL
