"""Build the look-up tables of the paper's two controllers and ship them as package data.

    python scripts/build_lut.py            # rebuilds ev_srm_env/data/control_tables_*.npz

Four steady-state sweeps at constant speed (:func:`ev_srm_env.steady_state.build_control_tables`):
θ_on = 1°/θ_off = 16° (the fixed-angle controller's torque-to-current curve) and θ_on from −15° to
10° at θ_off = 25° (the proposed controller), each also mirrored for braking. Then the table
picks, for each speed and torque command, the θ_on and i_ref with the least RMS current. Writes
``results/lut.png`` (the table, and the torque/power envelope of both angle sets) and prints the
sweep time.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ev_srm_env import Plant
from ev_srm_env.steady_state import (
    DEFAULT_TABLES_PATH,
    build_control_tables,
    envelope,
    save_control_tables,
)

ROOT = Path(__file__).resolve().parents[1]


def plot(tables, path: Path) -> None:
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
    ax[2].set(title="envelope at the 6 A limit", xlabel="motor speed (rpm)", ylabel="N·m")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_TABLES_PATH, help="NPZ file to write")
    ap.add_argument("--figure", type=Path, default=ROOT / "results" / "lut.png",
                    help="figure of the table and envelopes ('' for none)")
    args = ap.parse_args(argv)
    plant = Plant()
    plant.step(0.0, 0.1, 1.0, 10)  # compile (or load the cache) before timing
    bar = tqdm(total=1, desc="steady-state sweep", unit="speed")

    def progress(done, total):
        bar.total = total
        bar.update(done - bar.n)

    t0 = time.perf_counter()
    tables = build_control_tables(plant, progress=progress)
    elapsed = time.perf_counter() - t0
    bar.close()
    points = sum(r.torque.size for r in tables[:4])
    command = "python scripts/build_lut.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_control_tables(args.out, tables, command=command.strip())
    print(f"{points} steady-state points and the table selection in {elapsed:.1f} s; "
          f"wrote {args.out}")
    if str(args.figure):
        args.figure.parent.mkdir(parents=True, exist_ok=True)
        plot(tables, args.figure)
        print(f"wrote {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
