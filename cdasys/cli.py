"""The `cdasys` command.

    cdasys [--version] [-v|-q] COMMAND ...
    cdasys run FILE [--out DIR [--force]] [--set NAME=VALUE ...] [--csv [SIGNALS]] [--mat]
               [--jobs N] [--safe]          (--jobs: a study's controllers on N processes)
    cdasys check FILE [--set ...] [--verbose] [--safe]
    cdasys components [NAME]
    cdasys graph FILE [--out FILE.png] [--safe]  (default: runs/<name>_graph.png)
    cdasys sweep FILE [--out DIR] [--jobs N] [--scheduler ADDRESS] [--set ...]
    cdasys analyze TRACE.csv [--geometry FILE]
    cdasys synth SPEC [--out DIR] [--jobs N] [--scheduler ADDRESS]
    cdasys calibrate DATA [--method lsq|grid|both] [--out DIR] [--jobs N] [--scheduler ...]

Bad input gives one line (file:line: what is wrong (how to fix it)) and exit code 2; a
failed simulation gives exit code 1 after writing what was computed, an interrupted one
(Ctrl-C) exit code 130, also after writing what was computed; an error of cdasys itself
(a bug) says so and gives exit code 70 (cdasys/failures.py). `--safe` imports no Python
code a netlist names (docs/robustness.md).
"""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any

from .commands import CliError, cmd_calibrate, cmd_run, cmd_sweep, cmd_synth
from .tools import cmd_analyze, cmd_check, cmd_components, cmd_graph

EPILOG = """examples:
  cdasys run models/examples/two_inertias.yaml
  cdasys run models/examples/two_inertias.yaml --set J2.J="0.5 kg*m^2" --out runs/stiff
  cdasys run models/cda.yaml --set experiment.cycles=20
  cdasys check models/examples/orifice_discharge.yaml --verbose
  cdasys components Inertia
  cdasys graph models/examples/gear_train.yaml
  cdasys sweep models/sweeps/cda_map.yaml --jobs 2
  cdasys sweep models/sweeps/cda_map.yaml --scheduler tcp://10.0.0.5:8786
  cdasys synth models/calibration/synth.yaml --out data/synth
  cdasys calibrate data/synth --method both --jobs 2

Values carry units, as in netlists: --set cyl1.bore="72 mm". Run folders are never
overwritten. Netlist format: docs/netlist.md."""


log = logging.getLogger("cdasys")


def _worker_options(p: argparse.ArgumentParser, jobs: int = 0,
                    jobs_help: str = "local processes (default: the number of CPUs)"
                    ) -> None:
    """--jobs and --scheduler of the commands that run on workers."""
    p.add_argument("--jobs", "-j", type=int, default=jobs, help=jobs_help)
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster, e.g. tcp://host:8786 (pip install "
                        "'dask[distributed]')")


def _safe_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--safe", "--no-library", dest="safe", action="store_true",
                   help="import no Python code: refuse a netlist (or subsystem) that names "
                        "a library: (a netlist from someone else can run anything)")


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cdasys", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Acausal, unit-checked models of cylinder-deactivation engines with a "
                    "48V mild-hybrid starter-generator: netlists in YAML, compiled to CasADi.",
        epilog=EPILOG)
    from cdasys.systems.provenance import version_text
    p.add_argument("--version", action="version", version=version_text())
    p.add_argument("-v", "--verbose", action="count", default=0, dest="log_verbose",
                   help="more messages (-vv: debug, with the solver's own)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="only results and errors: no phase messages, no progress")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    r = sub.add_parser("run", help="simulate a netlist and write a run folder",
                       description="Simulate FILE and write results.nc (every signal, "
                       "netCDF4), summary.json and plots into a new run folder; "
                       "timeseries.csv and the dsres timeseries.mat on request.")
    r.add_argument("file", help="netlist (YAML)")
    r.add_argument("--out", help="run folder (default: runs/<name>, never overwritten)")
    r.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a parameter or experiment setting, with units")
    r.add_argument("--compiled", action="store_true",
                   help="compile the right-hand side to C (cached by model hash)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--single", action="store_true",
                   help="run the netlist once, without the study it describes")
    r.add_argument("--csv", nargs="?", const="*", metavar="SIGNALS",
                   help="also write timeseries.csv: every signal, or the comma-separated "
                        "names and patterns given (e.g. 'cyl*.cyl.p,brake.tau')")
    r.add_argument("--mat", action="store_true",
                   help="also write timeseries.mat (the dsres .mat of Modelica tools)")
    r.add_argument("--force", action="store_true",
                   help="write into a non-empty --out folder (the files of the earlier "
                        "run there are removed)")
    _safe_option(r)
    r.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="a study (models/cda.yaml): run its controllers on N local "
                        "processes (default: the available cores; 1: one after the "
                        "other)")
    r.set_defaults(fn=cmd_run)
    c = sub.add_parser("check", help="validate a netlist and print its size, no simulation")
    c.add_argument("file")
    c.add_argument("--set", action="append", metavar="NAME=VALUE")
    c.add_argument("--verbose", "-v", action="store_true", help="show each compile step")
    _safe_option(c)
    c.set_defaults(fn=cmd_check)
    k = sub.add_parser("components", help="list component types with ports and parameters")
    k.add_argument("name", nargs="?", help="one type, with its documentation")
    k.add_argument("--library", action="append", metavar="FILE",
                   help="list the components of a library file (Python), or of the "
                        "library: files of a netlist")
    k.set_defaults(fn=cmd_components)
    g = sub.add_parser("graph", help="draw the netlist graph (PNG)")
    g.add_argument("file")
    g.add_argument("--out", help="PNG file or folder (default: runs/<name>_graph.png)")
    g.add_argument("--set", action="append", metavar="NAME=VALUE")
    _safe_option(g)
    g.set_defaults(fn=cmd_graph)
    w = sub.add_parser(
        "sweep", help="run a grid of operating points (local processes or Dask)",
        description="Run every point of a sweep file's grid (each a full run, or the "
        "model's MHSG study) and write sweeps/<name>/sweep.csv and maps. Each point is "
        "written when it finishes; running again computes only what is missing. Exit "
        "code 3 when points failed (recorded in the table), 130 when interrupted.")
    w.add_argument("file", help="sweep file (YAML: model, grid, set)")
    w.add_argument("--out", help="sweep folder (default: sweeps/<name>; reused to resume)")
    _worker_options(w)
    w.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override for every point (a change reruns all points)")
    w.add_argument("--retry-failed", action="store_true", help="run failed points again")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.set_defaults(fn=cmd_sweep)
    y = sub.add_parser(
        "synth", help="write a synthetic pressure data set from the model",
        description="Run the model at each point of a synth spec with known flame "
        "multipliers and write a data set (dataset.yaml and one pressure CSV per point) "
        "with cycle-to-cycle variation and sensor noise, for testing the calibration.")
    y.add_argument("file", help="synth spec (YAML: truth, cycles, ccv, noise, points)")
    y.add_argument("--out", help="data set folder (default: data/<spec name>)")
    _worker_options(y)
    y.set_defaults(fn=cmd_synth)
    c = sub.add_parser(
        "calibrate", help="fit the flame multipliers to measured cylinder pressure",
        description="Fit C_DE, C_FKG, C_TFS and C_TLS to a pressure data set (a folder "
        "with dataset.yaml, docs/calibration.md): the paper's grid search, a "
        "least-squares fit with CasADi sensitivities, or both; parallel over operating "
        "points. Writes calibration.json, accuracy.csv (R^2 and RMSE per mode, the "
        "paper's Tables 3-5) and traces.png.")
    c.add_argument("data", help="data set folder (or its dataset.yaml)")
    c.add_argument("--method", choices=["lsq", "grid", "both"], default="lsq",
                   help="lsq (default), grid, or both")
    c.add_argument("--out", help="report folder (default: calibrations/<data set>)")
    _worker_options(c, jobs=1,
                    jobs_help="local processes (default 1: each point's model is small)")
    c.add_argument("--grid-n", type=int, default=5, help="grid values per multiplier")
    c.add_argument("--grid-levels", type=int, default=4, help="grid refinements + 1")
    c.add_argument("--ccv", default="auto",
                   help="cycle-to-cycle spread sigma in the model of the mean cycle: auto "
                        "(estimated from the data, default) or a number (0: the plain "
                        "mean)")
    c.set_defaults(fn=cmd_calibrate)
    a = sub.add_parser(
        "analyze", help="combustion analysis of pressure traces (IMEP, MFB, ...)",
        description="Analyse cylinder pressure traces: IMEP gross and net, PMEP, PcylMax "
        "and its angle, heat release, MFB10/50/90 and burn duration, per cycle. FILE is a "
        "CSV: the first column the crank angle (0 = firing TDC; header e.g. 'theta [deg]'),"
        " then one column of pressure per cycle (header e.g. 'p1 [bar]'). The geometry "
        "defaults to the paper's engine (72 x 97 mm, rod 152.2 mm, CR 12).")
    a.add_argument("file")
    a.add_argument("--geometry", help="YAML with bore, stroke, rod, cr (with units)")
    a.add_argument("--bore")
    a.add_argument("--stroke")
    a.add_argument("--rod")
    a.add_argument("--cr")
    a.add_argument("--gamma", type=float, default=1.32,
                   help="ratio of heat capacities for the heat release (default 1.32)")
    a.add_argument("--pressure-unit", default="bar",
                   help="unit of pressure columns without [unit] (default bar)")
    a.add_argument("--json", help="also write the indices to this JSON file")
    a.set_defaults(fn=cmd_analyze)
    return p


class _PhaseHandler(logging.StreamHandler):
    """Phase messages on stderr, held back until the model has passed its checks (the
    first C compile or integration message): bad input stays one line of error."""

    START = ("C compile", "integration", "study:")

    def __init__(self, stream: Any, hold: bool):
        super().__init__(stream)
        self.held: list[logging.LogRecord] | None = [] if hold else None

    def emit(self, record: logging.LogRecord) -> None:
        if self.held is not None and record.levelno < logging.WARNING:
            self.held.append(record)
            if not str(record.msg).startswith(self.START):
                return
            held, self.held = self.held, None
            for r in held:
                super().emit(r)
            return
        super().emit(record)

    def drop(self) -> None:
        if self.held is not None:
            self.held = []


def setup_logging(verbose: int, quiet: bool) -> None:
    """Messages of the phases (pipeline, C compile, integration, writing) on stderr:
    INFO by default, WARNING with -q, DEBUG with -vv (with the solver's messages); at
    the default level the loading phases are held back until the model passed its
    checks."""
    level = logging.WARNING if quiet else (logging.DEBUG if verbose >= 2 else logging.INFO)
    logger = logging.getLogger("cdasys")
    logger.setLevel(level)
    for h in [h for h in logger.handlers if getattr(h, "_cdasys", False)]:
        logger.removeHandler(h)
    h = _PhaseHandler(sys.stderr, hold=verbose < 1)
    h.setFormatter(logging.Formatter("cdasys: %(message)s"))
    h._cdasys = True  # type: ignore[attr-defined]
    logger.addHandler(h)
    logger.propagate = False
    for stream in (sys.stdout, sys.stderr):
        try:  # lines appear as they are written, also in a pipe or a file
            stream.reconfigure(line_buffering=True)  # type: ignore[union-attr]
        except (AttributeError, ValueError):
            pass


def _interrupt_in_finalizer(unraisable: Any) -> None:
    """sys.unraisablehook: a Ctrl-C that lands in an object's __del__ (a pipe of a
    process pool being collected) cannot be raised there, and Python would print it
    with a traceback and lose it. It is given back to the main thread instead
    (`_thread.interrupt_main`, as if the signal came again, from a short-lived thread
    10 ms later: raised in the main thread once this hook has returned, at its next safe
    point); anything else goes to the default hook. The thread is started without
    waiting for it (a `threading.Timer`'s start() waits, and under load its interrupt
    landed in that wait, inside this hook, and was lost)."""
    if unraisable.exc_type is KeyboardInterrupt:
        import _thread
        import time

        def later() -> None:
            time.sleep(0.01)
            _thread.interrupt_main()
        _thread.start_new_thread(later, ())
        return
    sys.__unraisablehook__(unraisable)


def main(argv: list[str] | None = None) -> int:
    from cdasys.components.base import ComponentError
    from cdasys.solver.flatten import CompileError
    from cdasys.solver.simulate import SimulationError, SimulationInterrupted
    from cdasys.systems.run import RunFolderError
    from cdasys.systems.yamlio import NetlistError
    parser = make_parser()
    args = parser.parse_args(argv)
    args.verbose_level = max(getattr(args, "log_verbose", 0),
                             1 if getattr(args, "verbose", False) is True else 0)
    setup_logging(getattr(args, "log_verbose", 0), getattr(args, "quiet", False))
    sys.unraisablehook = _interrupt_in_finalizer
    if not getattr(args, "fn", None):
        parser.print_help()
        return 2
    try:
        return int(args.fn(args) or 0)
    except (NetlistError, CompileError, ComponentError, CliError, RunFolderError) as exc:
        for h in logging.getLogger("cdasys").handlers:
            if isinstance(h, _PhaseHandler):
                h.drop()
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except SimulationInterrupted as exc:
        out = getattr(exc, "out", None)
        tail = f"; the results up to then are in {out}/" if out else ""
        print(f"interrupted: {exc}{tail}", file=sys.stderr)
        return 130
    except SimulationError as exc:
        out = getattr(exc, "out", None)
        tail = f"; results up to the failure are in {out}/" if out else ""
        print(f"error: {exc}{tail}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - told apart: user code, or a bug of cdasys
        from cdasys.failures import describe
        msg, code = describe(exc)
        print(f"error: {msg}", file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
