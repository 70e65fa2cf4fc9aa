"""Open-loop acceleration of the paper's vehicle with both of the paper's angle sets.

From rest, the current reference held at the 6 A limit for 4 s, control period 5 ms, and phase A's
current and voltage over one electrical period at 0.1 and 0.5 m/s:
* fixed angles θ_on = 1°, θ_off = 16° (the paper's normal controller, single-phase excitation);
* advanced turn-on θ_on = −5°, θ_off = 25° (the paper's θ_off of the proposed controller with a
  turn-on before the unaligned position, multi-phase excitation).

Prints speed, torque and energy figures, and writes ``results/open_loop.png`` and
``results/open_loop.md``. Usage: ``python scripts/open_loop.py [--seconds 4] [--out results]``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from ev_srm_env.kernels import layout as L
from ev_srm_env.params import paper_1hp_8_6
from ev_srm_env.plant import Plant

DEG = math.pi / 180
ANGLE_SETS = {
    "fixed 1°/16°": (1.0, 16.0),
    "advanced −5°/25°": (-5.0, 25.0),
}


I_REF = 6.0  # A, the converter limit
CONTROL_DT = 5e-3  # s
WAVEFORM_SPEEDS = (0.1, 0.5)  # m/s, the low and high speed of panels (g) and (h)


def run(plant: Plant, theta_on_deg: float, theta_off_deg: float, seconds: float) -> np.ndarray:
    """Run from rest; one row per control period: time (s), speed (m/s), mean torque (N·m),
    RMS current (A), distance (m), cumulative DC-link and copper energy (J), motor speed
    (rad/s)."""
    n_sub = round(CONTROL_DT / plant.dt)
    plant.reset()
    rows = []
    e_dc = e_cu = 0.0
    for _ in range(round(seconds / CONTROL_DT)):
        res, _ = plant.step(theta_on_deg * DEG, theta_off_deg * DEG, I_REF, n_sub)
        e_dc += res.e_dc
        e_cu += res.e_cu
        rows.append((plant.time, plant.v, res.t_e_mean, res.i_rms, plant.state[L.X_DIST], e_dc,
                     e_cu, res.omega_mean))
    return np.array(rows)


def waveform(plant: Plant, theta_on_deg: float, theta_off_deg: float, speed: float) -> np.ndarray:
    """Phase A over one electrical period at ``speed`` (m/s) held (a dynamometer test), after one
    period to settle: rows of phase-A angle (deg), current (A), voltage (V)."""
    m = plant.params.motor
    plant.reset(v=speed)
    omega = plant.omega_m
    n_sub = round(m.period / omega / plant.dt)  # sub-steps per electrical period
    plant.step(theta_on_deg * DEG, theta_off_deg * DEG, I_REF, n_sub, hold_speed=True)
    _, tr = plant.step(theta_on_deg * DEG, theta_off_deg * DEG, I_REF, n_sub, hold_speed=True,
                       trace_every=max(n_sub // 4000, 1))
    if tr is None:  # step returns a trace whenever trace_every > 0
        raise RuntimeError("the plant returned no trace")
    angle = np.degrees(np.mod(tr[:, L.TR_THETA], m.period))
    order = np.argsort(angle)
    q = plant.phases
    return np.column_stack([angle, tr[:, L.TR_PHASE], tr[:, L.TR_PHASE + q]])[order]


def time_to(series: np.ndarray, speed: float) -> float:
    reached = np.flatnonzero(series[:, 1] >= speed)
    return float(series[reached[0], 0]) if reached.size else math.nan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated time (s)")
    ap.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    args = ap.parse_args()
    if not (math.isfinite(args.seconds) and args.seconds > 0.1):
        ap.error(f"--seconds must be > 0.1, got {args.seconds}")
    args.out.mkdir(parents=True, exist_ok=True)

    params = paper_1hp_8_6()
    plant = Plant(params)
    results, lines = {}, []
    header = ("| angle set | t to 0.3 m/s (s) | t to 0.55 m/s (s) | speed at end (m/s) | "
              "mean torque, first 0.5 s (N·m) | distance (m) | DC energy (J) | copper loss (J) |")
    lines += [header, "|" + "---|" * 8]
    walls = []
    for name, (on, off) in ANGLE_SETS.items():
        t0 = time.perf_counter()
        s = run(plant, on, off, args.seconds)
        wall = time.perf_counter() - t0
        results[name] = {"series": s,
                         "waves": [waveform(plant, on, off, v) for v in WAVEFORM_SPEEDS]}
        first = s[:, 0] <= 0.5
        t_03, t_055 = (f"{t:.3f}" if math.isfinite(t) else "never"
                       for t in (time_to(s, 0.3), time_to(s, 0.55)))
        lines.append(f"| {name} | {t_03} | {t_055} | {s[-1, 1]:.3f} "
                     f"| {s[first, 2].mean():.3f} | {s[-1, 4]:.3f} | {s[-1, 5]:.1f} "
                     f"| {s[-1, 6]:.1f} |")
        walls.append(f"{name}: {wall:.2f} s")
    table = "\n".join(lines)
    intro = (f"Open-loop acceleration from rest, i_ref = 6 A, {args.seconds:g} s, preset "
             f"paper_1hp_8_6 ({params.converter.u_dc:g} V bus), dt = {params.sim.dt * 1e6:g} µs.")
    print(intro)
    print(table)
    print("wall time (simulation and waveforms):", ", ".join(walls))
    (args.out / "open_loop.md").write_text(intro + "\n\n" + table + "\n", encoding="utf-8")
    plot(results, params, args.out / "open_loop.png")
    print(f"wrote {args.out / 'open_loop.md'} and {args.out / 'open_loop.png'}")


def plot(results: dict, params, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 3, figsize=(14, 7.5), constrained_layout=True)
    colors = dict(zip(results, ("tab:blue", "tab:orange"), strict=True))
    for name, r in results.items():
        s, c = r["series"], colors[name]
        ax[0, 0].plot(s[:, 0], s[:, 1], color=c, label=name)
        ax[0, 1].plot(s[:, 0], s[:, 2], color=c, label=name)
        ax[0, 2].plot(s[:, 0], s[:, 4], color=c, label=name)
        rpm = s[:, 7] * 60 / (2 * math.pi)
        ax[1, 0].plot(rpm, s[:, 2], color=c, label=f"{name}: torque")
        ax[1, 0].plot(rpm, s[:, 2] * s[:, 7] / 100, color=c, ls="--", label=f"{name}: power/100")
        for col, wave in zip((1, 2), r["waves"], strict=True):
            ax[1, col].plot(wave[:, 0], wave[:, 1], color=c, label=f"{name}: current")
            ax[1, col].plot(wave[:, 0], wave[:, 2] / params.converter.u_dc * I_REF, color=c,
                            lw=0.6, alpha=0.45, label=f"{name}: voltage (V_dc = {I_REF:g})")
    ax[0, 0].axhline(0.6, color="k", lw=0.8, ls=":")
    ax[0, 0].set(xlabel="time (s)", ylabel="vehicle speed (m/s)", title="(a) vehicle speed")
    ax[0, 1].set(xlabel="time (s)", ylabel="mean torque (N·m)",
                 title="(d) motor torque, 5 ms means")
    ax[0, 2].set(xlabel="time (s)", ylabel="distance (m)", title="(e) distance")
    ax[1, 0].set(xlabel="motor speed (rpm)", ylabel="torque (N·m), power/100 (W)",
                 title="(f) torque and power vs speed")
    for col, v in zip((1, 2), WAVEFORM_SPEEDS, strict=True):
        ax[1, col].set(xlabel="phase A angle (deg, 0 = unaligned)", ylabel="current (A)",
                       title=f"({'gh'[col - 1]}) phase A at {v:g} m/s", xlim=(-0.5, 60.5))
        ax[1, col].axvline(30, color="k", lw=0.6, ls=":")
    for a in (ax[0, 0], ax[1, 0], ax[1, 1]):
        a.legend(fontsize=7)
    fig.suptitle(f"Open-loop acceleration from rest, i_ref = {I_REF:g} A, "
                 f"{params.converter.u_dc:g} V bus (preset paper_1hp_8_6)")
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
