"""The plots of the MHSG study, drawn as the paper's figures (Jeong et al. 2021):

- cylinder_pressures.png: the four cylinder pressures over the last cycle, the
  deactivated cylinders dashed and marked;
- torque_components.png (Fig. 12): indicated, inertia, friction and engine torque
  from the cylinder pressures, against the brake torque sensor;
- desired_torque.png (Fig. 13): (a) the brake torque and its mean, (b) the torque
  variation T(theta) - T(theta - 180 deg), (c) the desired MHSG torque (Eq. 14);
- mhsg_torque.png (Fig. 15): per controller the set-point after the compensation and
  the actual MHSG torque in one colour pair, the desired torque, the limits;
- torque_with_without_mhsg.png (Fig. 17): the torque of engine and MHSG without and
  with each controller, and the MHSG's share at the crank.

Figures are drawn outside pyplot (`cdasys.solver.plots.new_figure`): the user's
matplotlib backend is never touched.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cdasys.solver.plots import new_figure, save
from cdasys.solver.results import Result

CYCLE, STEP = 720.0, 0.5
# one hue per controller: (actual, set-point)
PAIRS = {"paper": ("#1f77b4", "#9ecae9"), "limit_aware": ("#d62728", "#f4a6a6")}
XLABEL = "crank angle in the cycle [deg] (0: firing TDC of cylinder 1)"


def _last(res: Result, name: str) -> np.ndarray:
    from .study import last_cycle
    return last_cycle(res, name)


def _finish(fig: Any, ax: Any, path: Path, fontsize: int = 8, ncol: int = 1) -> str:
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=fontsize, ncol=ncol)
    save(fig, path)
    return path.name


def _deactivated(res: Result) -> set[int]:
    eng = res.summary.get("engine", {})
    return {int(c[3]) for c in eng.get("deactivated_cylinders", []) if c[3:4].isdigit()}


def cylinder_pressures(res: Result, out: Path, th: np.ndarray) -> str:
    fig, ax = new_figure()
    deac = _deactivated(res)
    for i in range(1, 5):
        # the engine's Cylinder (cyl1.cyl.p) or a cylinder component itself (the HIL
        # class's PressureTraceCylinder, cyl1.p)
        n = next((c for c in (f"cyl{i}.cyl.p", f"cyl{i}.p") if c in res), "")
        if n:
            off = i in deac
            ax.plot(th, _last(res, n) / 1e5, lw=1.0 if off else 1.3, ls="--" if off else "-",
                    label=f"cylinder {i}" + (" (deactivated)" if off else ""))
    ax.set(xlabel=XLABEL, ylabel="cylinder pressure [bar]", xlim=(0, CYCLE),
           title="Cylinder pressures, last cycle" + (
               f" (cylinders {', '.join(map(str, sorted(deac)))} deactivated)"
               if deac else ""))
    return _finish(fig, ax, out / "cylinder_pressures.png")


def torque_components(res: Result, state: dict[str, Any], ctrl_m: str,
                      out: Path) -> str | None:
    est = state.get("estimate")
    if est is None:
        return None
    fig, ax = new_figure()
    ang = np.degrees(est["angle"]) - np.degrees(est["angle"][0])
    for k, lab in (("indicated", "indicated (Eq. 9)"), ("inertia", "inertia (Eq. 10)"),
                   ("friction", "friction (Eqs. 11-12)"), ("engine", "engine = sum (Eq. 13)")):
        ax.plot(ang, est[k], lw=1.1, label=lab)
    ax.plot(ang, np.interp(est["angle"], res.angle, res["brake.tau"]), "k--", lw=1.0,
            label="brake torque (sensor)")
    ax.set(xlabel="crank angle in the cycle [deg]", ylabel="torque [N*m]", xlim=(0, CYCLE),
           title=f"Engine torques from the cylinder pressures ({ctrl_m}; paper Fig. 12)")
    return _finish(fig, ax, out / "torque_components.png")


def desired_torque(res: Result, ratio: float, out: Path, th: np.ndarray) -> str:
    """Fig. 13: mean, variation and the desired MHSG torque of the engine without MHSG."""
    T = _last(res, "brake.tau")
    k = len(T) // 4
    shifted = np.roll(T, k)
    fig, axs = new_figure((8, 7), 3, 1, sharex=True)
    axs[0].plot(th, T, lw=1.2, label="brake torque T(theta)")
    axs[0].plot(th, shifted, lw=1.0, ls="--", label="T(theta - 180 deg)")
    axs[0].axhline(float(T.mean()), color="k", lw=0.8, label=f"mean {T.mean():.1f} N*m")
    axs[0].set(ylabel="torque [N*m]", title="(a) brake torque and its mean")
    axs[1].plot(th, T - shifted, lw=1.2, color="tab:purple", label="T(theta) - T(theta - 180)")
    axs[1].set(ylabel="torque [N*m]", title="(b) torque variation")
    axs[2].plot(th, 0.5 * (shifted - T), lw=1.2, color="tab:green",
                label="desired at the crank, Eq. 14")
    axs[2].plot(th, 0.5 * (shifted - T) / ratio, lw=1.0, ls="--", color="tab:olive",
                label=f"desired at the MHSG shaft (/ {ratio:g})")
    axs[2].set(ylabel="torque [N*m]", xlabel=XLABEL, xlim=(0, CYCLE),
               title="(c) desired MHSG torque")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle("Desired MHSG torque from the torque of the engine without MHSG "
                 "(paper Fig. 13)", fontsize=10)
    save(fig, out / "desired_torque.png")
    return "desired_torque.png"


def mhsg_torque(results: dict[str, Result], states: dict[str, dict[str, Any]],
                out: Path, th: np.ndarray) -> str:
    fig, ax = new_figure((8, 5))
    lim = None
    for m, r in results.items():
        if m == "none":
            continue
        dark, light = PAIRS.get(m, ("#2ca02c", "#98df8a"))
        des = states.get(m, {}).get("desired")
        if des is not None and m == "paper":
            # on the controller's own grid (n values over the cycle: 360 in the HIL class)
            ax.plot(np.arange(len(des)) * CYCLE / len(des), des, color="k", lw=1.0, ls="--",
                    label="desired, Eq. 14")
        ax.plot(th, _last(r, "mhsg_cmd.y"), color=light, lw=1.6,
                label=f"set-point after compensation ({m})")
        ax.plot(th, _last(r, "mhsg.tau_m"), color=dark, lw=1.2, label=f"actual ({m})")
        lim = _last(r, "mhsg.T_lim")
    if lim is not None:
        ax.plot(th, lim, color="gray", lw=0.9, ls=":", label="limit: min(100 N*m, 10 kW / w)")
        ax.plot(th, -lim, color="gray", lw=0.9, ls=":")
    ax.set(xlabel=XLABEL, ylabel="MHSG torque at its shaft [N*m]", xlim=(0, CYCLE),
           title="MHSG torque: desired, set-point and actual (paper Fig. 15)")
    return _finish(fig, ax, out / "mhsg_torque.png", 7, ncol=2)


def with_without(results: dict[str, Result], ratio: float, out: Path,
                 th: np.ndarray) -> str:
    fig, axs = new_figure((8, 6.5), 2, 1, sharex=True, height_ratios=[2, 1])
    for m, r in results.items():
        T = _last(r, "brake.tau") + ratio * _last(r, "mhsg.tau_m")
        col = "k" if m == "none" else PAIRS.get(m, ("#2ca02c", ""))[0]
        axs[0].plot(th, T, color=col, lw=1.3 if m == "none" else 1.1,
                    label="without MHSG" if m == "none" else f"with MHSG ({m})")
        if m != "none":
            axs[1].plot(th, ratio * _last(r, "mhsg.tau_m"), color=col, lw=1.1,
                        label=f"MHSG at the crank ({m})")
    axs[0].set(ylabel="brake + ratio x MHSG torque [N*m]",
               title="Torque of engine and MHSG over one cycle (paper Fig. 17)")
    axs[1].set(xlabel=XLABEL, ylabel="ratio x MHSG torque [N*m]", xlim=(0, CYCLE))
    for ax in axs:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper right")
    save(fig, out / "torque_with_without_mhsg.png")
    return "torque_with_without_mhsg.png"


def study_plot_jobs(methods: list[str], ratio: float, out: Path
                    ) -> list[tuple[str, set[str], Any]]:
    """The study's plots as jobs (file, the controller runs it needs, fn(runs) -> file
    or None), in the order of the summary: each can be drawn as soon as the runs it
    needs are done. `runs[m]` has `.result` (the run's last cycles) and `.state` (the
    controller's estimate and desired torque)."""
    th = np.arange(0.0, CYCLE, STEP)
    ctrl_m = next((m for m in ("paper", "limit_aware") if m in methods), None)
    ctrls = [m for m in methods if m != "none"]

    def results(runs: dict[str, Any], ms: list[str]) -> dict[str, Result]:
        return {m: runs[m].result for m in ms}
    jobs: list[tuple[str, set[str], Any]] = [
        ("cylinder_pressures.png", {ctrl_m or "none"},
         lambda runs: cylinder_pressures(runs[ctrl_m or "none"].result, out, th))]
    if ctrl_m:
        jobs.append(("torque_components.png", {ctrl_m}, lambda runs: torque_components(
            runs[ctrl_m].result, runs[ctrl_m].state, ctrl_m, out)))
    jobs.append(("desired_torque.png", {"none"},
                 lambda runs: desired_torque(runs["none"].result, ratio, out, th)))
    if ctrl_m:
        jobs.append(("mhsg_torque.png", set(methods), lambda runs: mhsg_torque(
            results(runs, methods), {m: runs[m].state for m in ctrls}, out, th)))
    jobs.append(("torque_with_without_mhsg.png", set(methods),
                 lambda runs: with_without(results(runs, methods), ratio, out, th)))
    return jobs


def study_plots(runs: dict[str, Any], ratio: float, out: Path) -> list[str]:
    """Draw every plot of the study (runs: as for `study_plot_jobs`)."""
    files = []
    for _, _, fn in study_plot_jobs(list(runs), ratio, out):
        f = fn(runs)
        files += [f] if f else []
    return files
