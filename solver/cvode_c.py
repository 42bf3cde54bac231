"""CVODE in C (`experiment.solver: cvode_c`): a segment of an ODE model integrated by
SUNDIALS's CVODE (6.x; Debian's `libsundials-dev`) in one C call, on the model's
compiled right-hand side and state Jacobian, with no Python and no CasADi between the
steps.

Why: CasADi's CVODES interface spends about 8 us a step beyond the model's own functions
(it times every call of its integrator's functions with std::clock(), a system call on
this VM, and goes through its function-call machinery). For a small model that is most of
the step: the HIL model (models/cda_fast.yaml, 7 states and a 1394-operation right-hand
side), one cycle at 1000 rpm from the same state, the same tolerances and output grid:
1.69 ms and 293 steps in C against 4.50 ms and 317 steps through CasADi (2026-12-25).

What it integrates is what CasADi's CVODES does, with the same settings: BDF, Newton on
the exact Jacobian (a dense LU up to DENSE_MAX states, above it SUNDIALS's sparse KLU on
the Jacobian's pattern with its diagonal), rtol and atol on the scaled states,
the Newton convergence coefficient 0.01, the same step limit. The accounting integrals
are integrated as states with an absolute tolerance of 1e30 (out of the error test, as
CasADi's quadratures without error control; `experiment.quad_error_control` is not
offered on this path) and no influence on the others (their Jacobian columns are zero).

Where there is no SUNDIALS library or header, or the compiler fails, the simulator says
so once and integrates with CasADi's CVODES (`available`, `CVodeC.build`).

The run-time outputs (the signals the blocks and events read) are compiled into the
same library and evaluated in the C loop at every output point, from the integrator's
state, the accounts' start values and the segment's time map: the simulator then needs
no compiled map call per segment (the HIL model: 2.95 against 3.15 ms a cycle, the
median of 720 cycles alternating in one process, 2026-12-25).

One library per model, cached under the hash of its functions beside the other compiled
libraries; calls into it are serialised (its CVODE memory is the library's).
"""

from __future__ import annotations

import ctypes
import logging
import os
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from .ccode import _lock, cache_dir
from .dae import function_key
from .errors import CompileError

#: the SUNDIALS libraries the driver links (Debian: libsundials-dev)
LIBS = ("sundials_cvode", "sundials_nvecserial", "sundials_sunmatrixdense",
        "sundials_sunlinsoldense", "sundials_sunmatrixsparse", "sundials_sunlinsolklu",
        "klu")
#: above this many states the Newton matrix is sparse (CSC, SUNDIALS's KLU), else dense
DENSE_MAX = 30
HEADER = Path("/usr/include/cvode/cvode.h")
#: one lock per loaded library: its CVODE memory is static, shared by every simulator of
#: the model in the process (ctypes releases the GIL during the call)
_LOCKS: dict[str, threading.Lock] = {}

DRIVER = r"""
#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <string.h>
typedef long long casadi_int;
int cdasys_rhs(const double** arg, double** res, casadi_int* iw, double* w, int mem);
int cdasys_jac(const double** arg, double** res, casadi_int* iw, double* w, int mem);
int cdasys_out(const double** arg, double** res, casadi_int* iw, double* w, int mem);
#define NX @NX@
static const double* P;
static double W[@NW@ + 1];
static casadi_int IW[@NIW@ + 1];
static const double* ARG[@NARG@ + 2];
static double* RES[@NRES@ + 2];
#define SPARSE @SPARSE@
#define NNZ @NNZ@
static double JD[SPARSE ? NNZ : NX * NX];
static const sunindextype COLIND[NX + 1] = {@COLIND@};
static const sunindextype ROW[NNZ] = {@ROW@};
static int f(sunrealtype t, N_Vector y, N_Vector yd, void* u) {
  ARG[0] = N_VGetArrayPointer(y); ARG[1] = P; RES[0] = N_VGetArrayPointer(yd);
  return cdasys_rhs(ARG, RES, IW, W, 0) ? 1 : 0;
}
static int jac(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void* u,
               N_Vector t1, N_Vector t2, N_Vector t3) {
  ARG[0] = N_VGetArrayPointer(y); ARG[1] = P; RES[0] = JD;
  if (cdasys_jac(ARG, RES, IW, W, 0)) return 1;
  if (SPARSE) {        /* CasADi's nonzeros are in CSC order, as SUNDIALS's CSC matrix */
    memcpy(SUNSparseMatrix_IndexPointers(J), COLIND, (NX + 1) * sizeof(sunindextype));
    memcpy(SUNSparseMatrix_IndexValues(J), ROW, NNZ * sizeof(sunindextype));
    memcpy(SUNSparseMatrix_Data(J), JD, NNZ * sizeof(double));
  } else {
    for (int j = 0; j < NX; j++) memcpy(SUNDenseMatrix_Column(J, j), JD + j * NX,
                                        NX * sizeof(double));
  }
  return 0;
}
static SUNContext ctx; static void* cv = NULL; static N_Vector y, av;
static SUNMatrix A; static SUNLinearSolver LS;
#define NOUT @NOUT@
/* x0 (NX), p, the output points tout[0..n-1] (0 < ... <= 1), xout (n x NX);
   stats: steps, rhs evaluations, Newton matrix set-ups, Newton iterations; with rout,
   the run-time outputs (n x NOUT) at the output points, of (state, xq0, pout, d, tau,
   tinfo): the start values of the accounts, the outputs' parameters, the held values,
   the output point and the segment's time map */
int cdasys_cvode(const double* x0, const double* p, int n, const double* tout,
                 double* xout, double rtol, const double* atol, double conv,
                 long max_steps, long* stats, const double* xq0, const double* pout,
                 const double* d, const double* tinfo, double* rout) {
  P = p;
  if (!cv) {
    if (SUNContext_Create(NULL, &ctx)) return -100;
    y = N_VNew_Serial(NX, ctx); av = N_VNew_Serial(NX, ctx);
    memcpy(N_VGetArrayPointer(y), x0, NX * sizeof(double));
    cv = CVodeCreate(CV_BDF, ctx);
    if (!cv || CVodeInit(cv, f, 0.0, y)) return -101;
    if (SPARSE) { A = SUNSparseMatrix(NX, NX, NNZ, CSC_MAT, ctx); LS = SUNLinSol_KLU(y, A, ctx); }
    else { A = SUNDenseMatrix(NX, NX, ctx); LS = SUNLinSol_Dense(y, A, ctx); }
    if (CVodeSetLinearSolver(cv, LS, A) || CVodeSetJacFn(cv, jac)) return -102;
  } else {
    memcpy(N_VGetArrayPointer(y), x0, NX * sizeof(double));
    if (CVodeReInit(cv, 0.0, y)) return -103;
  }
  memcpy(N_VGetArrayPointer(av), atol, NX * sizeof(double));
  CVodeSVtolerances(cv, rtol, av);
  CVodeSetNonlinConvCoef(cv, conv);
  CVodeSetMaxNumSteps(cv, max_steps);
  CVodeSetStopTime(cv, tout[n - 1]);
  sunrealtype t;
  int flag = 0;
  for (int k = 0; k < n; k++) {
    flag = CVode(cv, tout[k], y, &t, CV_NORMAL);
    if (flag < 0) break;
    memcpy(xout + k * NX, N_VGetArrayPointer(y), NX * sizeof(double));
    if (NOUT && rout) {   /* ARG, RES: of the functions' sizes (nested calls' space) */
      ARG[0] = N_VGetArrayPointer(y); ARG[1] = xq0; ARG[2] = pout; ARG[3] = d;
      ARG[4] = tout + k; ARG[5] = tinfo; RES[0] = rout + k * NOUT;
      if (cdasys_out(ARG, RES, IW, W, 0)) { flag = -104; break; }
    }
  }
  long v;
  CVodeGetNumSteps(cv, &v); stats[0] = v;
  CVodeGetNumRhsEvals(cv, &v); stats[1] = v;
  CVodeGetNumLinSolvSetups(cv, &v); stats[2] = v;
  CVodeGetNumNonlinSolvIters(cv, &v); stats[3] = v;
  return flag < 0 ? flag : 0;
}
"""


def available() -> bool:
    """Whether SUNDIALS's CVODE header and libraries are on this machine."""
    import ctypes.util
    return HEADER.exists() and all(ctypes.util.find_library(lib) for lib in LIBS)


class CVodeC:
    """The C integrator of one model: `integrate(grid, x0, pp)` as the simulator's CasADi
    integrator call, (x at the grid points after the first, the quadratures' increments)."""

    def __init__(self, f_sx: ca.Function, rtol: float, atol: float, max_steps: int,
                 conv: float, out_run: ca.Function | None = None,
                 layout: tuple[list[int], list[int], int, bool] | None = None):
        self.nxd = f_sx.sparsity_in(1).nnz()
        self.nq = f_sx.sparsity_out(2).nnz()
        self.n = self.nxd + self.nq
        x = ca.SX.sym("x", self.n)
        p = ca.SX.sym("p", f_sx.sparsity_in(3).nnz())
        out = f_sx(0.0, x[:self.nxd], ca.SX(f_sx.sparsity_in(2)), p,
                   ca.SX(f_sx.sparsity_in(4)))
        rhs = ca.vertcat(out[0], out[2])
        self.rhs = ca.Function("cdasys_rhs", [x, p], [rhs], {"cse": True})
        J = ca.jacobian(rhs, x)
        self.sparse = self.n > DENSE_MAX
        if self.sparse:
            # the pattern with its diagonal (the Newton matrix I - gamma J has one)
            self.pattern = J.sparsity() + ca.Sparsity.diag(self.n)
            J = ca.project(J, self.pattern)
        else:
            J = ca.densify(J)
        self.jac = ca.Function("cdasys_jac", [x, p], [J], {"cse": True})
        self.out = self._outputs(x, out_run, layout)
        self.n_out = self.out.sparsity_out(0).nnz()
        self.rtol, self.conv, self.max_steps = float(rtol), float(conv), int(max_steps)
        self.atol = np.full(self.n, float(atol))
        self.atol[self.nxd:] = 1e30              # the accounts: out of the error test
        self.key = function_key(self.rhs, "cvode_c" + function_key(self.jac)
                                + function_key(self.out))
        self.lib: Any = None
        self._mutex = threading.Lock()       # replaced by the library's in build()

    def _outputs(self, x: ca.SX, out_run: ca.Function | None,
                 layout: tuple[list[int], list[int], int, bool] | None) -> ca.Function:
        """The run-time outputs (the simulator's out_run: (x, z, p_out, d, t) -> signals)
        as a function of the integrator's state, evaluated in the C loop at every output
        point: the model's states from it (dynamic ones and time, the accounts as their
        start values xq0 plus the increments), and t the time state (crank domain) or
        tinfo[0] + tau tinfo[1] (time domain). Without out_run, no outputs."""
        xq0 = ca.SX.sym("xq0", self.nq)
        pout = ca.SX.sym("pout", out_run.sparsity_in(2).nnz() if out_run else 0)
        d = ca.SX.sym("d", out_run.sparsity_in(3).nnz() if out_run else 0)
        tau, tinfo = ca.SX.sym("tau"), ca.SX.sym("tinfo", 2)
        ins = [x, xq0, pout, d, tau, tinfo]
        if out_run is None or layout is None or out_run.sparsity_out(0).nnz() == 0:
            return ca.Function("cdasys_out", ins, [ca.SX(0, 1)])
        dyn, quad, nx, crank = layout
        xs = [ca.SX(0)] * nx
        for i, k in enumerate(dyn):
            xs[k] = x[i]
        for j, k in enumerate(quad):
            xs[k] = xq0[j] + x[self.nxd + j]
        t = x[len(dyn)] if crank else tinfo[0] + tau * tinfo[1]
        res = out_run(ca.vertcat(*xs), ca.SX(out_run.sparsity_in(1)), pout, d, t)
        return ca.Function("cdasys_out", ins, [res], {"cse": True})

    def build(self) -> bool:
        """Compile (once; cached) and load the library. Returns whether it was cached;
        raises CompileError when it cannot be built."""
        if not available():
            raise CompileError("no SUNDIALS CVODE library or header on this machine",
                               hint="install libsundials-dev (Debian/Ubuntu)")
        path = cache_dir() / f"cvodec-{self.key}.so"
        cached = path.exists()
        if not cached:
            locks = cache_dir() / ".locks"
            locks.mkdir(exist_ok=True)
            with _lock(locks / f"cvodec-{self.key}.lock"):
                if not path.exists():
                    logging.getLogger("cdasys").info(
                        "C compile: the CVODE driver and the model's functions (once; "
                        "cached under %s)", cache_dir())
                    self._compile(path)
        # its own SUNDIALS before the process's: CasADi's plugins carry an older
        # CVODES under the same names
        mode = os.RTLD_NOW | getattr(os, "RTLD_DEEPBIND", 0)
        lib = ctypes.CDLL(str(path), mode=mode)
        D = ctypes.POINTER(ctypes.c_double)
        lib.cdasys_cvode.argtypes = [D, D, ctypes.c_int, D, D, ctypes.c_double, D,
                                     ctypes.c_double, ctypes.c_long,
                                     ctypes.POINTER(ctypes.c_long), D, D, D, D, D]
        lib.cdasys_cvode.restype = ctypes.c_int
        self.lib = lib
        self._mutex = _LOCKS.setdefault(str(path), threading.Lock())
        return cached

    def _compile(self, path: Path) -> None:
        cc = os.environ.get("CC", "gcc")
        fs = (self.rhs, self.jac, self.out)
        if self.sparse:
            colind, row = self.pattern.colind(), self.pattern.row()
        else:
            colind, row = [0] * (self.n + 1), [0]
        sizes = {"@SPARSE@": int(self.sparse), "@NNZ@": len(row),
                 "@COLIND@": ", ".join(map(str, colind)), "@ROW@": ", ".join(map(str, row)),
                 "@NX@": self.n, "@NOUT@": self.n_out,
                 "@NW@": max(f.sz_w() for f in fs), "@NIW@": max(f.sz_iw() for f in fs),
                 "@NARG@": max(f.sz_arg() for f in fs),
                 "@NRES@": max(f.sz_res() for f in fs)}
        src = DRIVER
        for k, v in sizes.items():
            src = src.replace(k, str(v))
        with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
            cg = ca.CodeGenerator("model.c", {"with_header": False})
            for f in fs:
                cg.add(f)
            cg.generate(tmp + os.sep)
            Path(tmp, "driver.c").write_text(src)
            out = Path(tmp) / "lib.so"
            try:
                subprocess.run([cc, "-O1", "-fPIC", "-shared", "-I/usr/include/suitesparse",
                                "model.c", "driver.c", "-o",
                                str(out), *[f"-l{lib}" for lib in LIBS], "-lm"],
                               cwd=tmp, check=True, capture_output=True)
            except (OSError, subprocess.CalledProcessError) as exc:
                err = getattr(exc, "stderr", b"") or b""
                raise CompileError("the C compiler failed on the CVODE driver: "
                                   + err.decode(errors="replace").strip()[-300:],
                                   hint="install gcc and libsundials-dev") from exc
            os.replace(out, path)

    def integrate(self, grid: np.ndarray, x0: np.ndarray, pp: np.ndarray,
                  run: tuple[np.ndarray, np.ndarray, np.ndarray, list[float]] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, dict[str, int], np.ndarray | None]:
        """States (dynamic ones and time, nxd x points) and the accounts' increments
        (nq x points) at grid[1:], the integrator's counters, and with `run` (the
        accounts' start values, the outputs' parameters, the held values, the time map)
        the run-time outputs (n_out x points; else None); RuntimeError with CVODE's flag
        when it fails."""
        tout = np.ascontiguousarray(grid[1:], dtype=float)
        n_pts = len(tout)
        xa = np.zeros(self.n)
        xa[:self.nxd] = x0
        pp = np.ascontiguousarray(pp, dtype=float)
        xout = np.empty((n_pts, self.n))
        stats = (ctypes.c_long * 4)()
        D = ctypes.POINTER(ctypes.c_double)
        rout = None
        extra: list[Any] = [None] * 5
        if run is not None and self.n_out:
            rout = np.empty((n_pts, self.n_out))
            keep = [np.ascontiguousarray(a, dtype=float) for a in run]
            extra = [a.ctypes.data_as(D) for a in keep] + [rout.ctypes.data_as(D)]
        with self._mutex:
            rc = self.lib.cdasys_cvode(xa.ctypes.data_as(D), pp.ctypes.data_as(D), n_pts,
                                       tout.ctypes.data_as(D), xout.ctypes.data_as(D),
                                       self.rtol, self.atol.ctypes.data_as(D), self.conv,
                                       self.max_steps, stats, *extra)
        counters = dict(zip(("nsteps", "nfevals", "nlinsetups", "nniters"),
                            (int(v) for v in stats)))
        if rc != 0:
            raise RuntimeError(f"CVODE (C) failed: flag {rc} (CV_ flags: "
                               "sundials/cvode/cvode.h)")
        return (xout[:, :self.nxd].T, xout[:, self.nxd:].T, counters,
                None if rout is None else rout.T)


__all__ = ["CVodeC", "available"]
