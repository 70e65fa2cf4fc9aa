"""Build the look-up tables of the paper's two controllers (the package data's, rebuilt).

    ev-srm-build-lut            # the default preset: results/control_tables_paper_8_6_arcs.npz
    ev-srm-build-lut --out ev_srm_env/data/control_tables_paper_8_6_arcs.npz   # replaces the
                                # shipped tables (in a checkout: what a maintainer does)
    ev-srm-build-lut --preset paper_1hp_8_6 --out ev_srm_env/data/control_tables_paper_1hp_8_6.npz

(``python scripts/build_lut.py`` is the same command.)

Four steady-state sweeps at constant speed (:func:`ev_srm_env.steady_state.build_control_tables`):
θ_on = 1°/θ_off = 16° (the fixed-angle controller's torque-to-current curve) and θ_on from −15° to
10° at θ_off = 25° (the proposed controller), each also mirrored for braking. Then the table
picks, for each speed and torque command, the θ_on and i_ref with the least RMS current; the
currents run in 0.5 A steps to the preset's limit, the torque commands in 0.1 N·m steps past the
proposed sweep's peak. The env and the baselines find the shipped tables of a preset by its
plant (``ev_srm_env.steady_state.load_control_tables(plant=...)``). Writes
``--figure`` (``results/lut.png`` in the current directory by default: the table, and the
torque/power envelope of both angle sets) and prints the sweep time.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

import numpy as np

from agents.commands.common import add_quiet, make_parser, progress
from ev_srm_env import Plant
from ev_srm_env.params import DEFAULT_PRESET, PRESETS, get_preset
from ev_srm_env.steady_state import (
    build_control_tables,
    envelope,
    save_control_tables,
    shipped_tables_path,
)


def plot(tables, path: Path, i_max: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lut = tables.lut
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    extent = (lut.speed_rpm[0], lut.speed_rpm[-1], lut.torque_cmd[0], lut.torque_cmd[-1])
    for a, data, title in ((ax[0], lut.theta_on_deg, "θ_on (deg)"), (ax[1], lut.i_ref,
                                                                    "i_ref (A)")):
        reached = lut.torque >= lut.torque_cmd[None, :] - 1e-9
        im = a.imshow(np.where(reached, data, np.nan).T, origin="lower", aspect="auto",
                      extent=extent, cmap="viridis")
        fig.colorbar(im, ax=a)
        a.set(title=f"look-up table: {title}", xlabel="motor speed (rpm)",
              ylabel="torque command (N·m)")
    for res, label in ((tables.fixed, "fixed 1°/16°"), (tables.proposed, "θ_off 25°, best θ_on")):
        torque, power = envelope(res)
        ax[2].plot(res.speed_rpm, torque, label=f"torque, {label}")
        ax[2].plot(res.speed_rpm, power / 25, "--", label=f"power/25 W, {label}")
    ax[2].set(title=f"envelope at the {i_max:g} A limit", xlabel="motor speed (rpm)", ylabel="N·m")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = make_parser(__doc__)
    ap.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                    help="the plant (default: the default preset)")
    ap.add_argument("--out", type=Path, default=None,
                    help="NPZ file to write (default results/control_tables_<preset>.npz; the "
                         "shipped tables are ev_srm_env/data/control_tables_<preset>.npz)")
    ap.add_argument("--figure", default=None,
                    help="figure of the table and envelopes ('' for none; default: "
                         "results/lut.png, results/lut_<preset>.png for another preset)")
    add_quiet(ap)
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = Path("results") / shipped_tables_path(args.preset).name
    if args.figure is None:
        args.figure = str(Path("results") / ("lut.png" if args.preset == DEFAULT_PRESET
                                             else f"lut_{args.preset}.png"))
    if args.out.suffix != ".npz":
        ap.error(f"--out: an .npz file, got {str(args.out)!r}")
    if args.figure and Path(args.figure).suffix.lower() not in (".png", ".pdf", ".svg"):
        ap.error(f"--figure: a .png, .pdf or .svg file or '', got {args.figure!r}")
    plant = Plant(get_preset(args.preset))
    plant.step(0.0, 0.1, 1.0, 10)  # compile (or load the cache) before timing
    bar = progress(1, "steady-state sweep", args.quiet, unit="speed")
    shown = [0]

    def report(done, total):
        bar.total = total
        bar.update(done - shown[0])
        shown[0] = done

    t0 = time.perf_counter()
    tables = build_control_tables(plant, progress=report)
    elapsed = time.perf_counter() - t0
    bar.close()
    points = sum(r.torque.size for r in tables[:4])
    command = "python scripts/build_lut.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_control_tables(args.out, tables, command=command.strip())
    print(f"{points} steady-state points and the table selection in {elapsed:.1f} s; "
          f"wrote {args.out}")
    if args.figure:
        figure = Path(args.figure)
        figure.parent.mkdir(parents=True, exist_ok=True)
        plot(tables, figure, plant.params.converter.i_max)
        print(f"wrote {figure}")
    return 0
