"""Where the classical controllers' error on the cycles comes from: an iterative-learning oracle
(:mod:`agents.headroom`) on the validation cycles.

    python scripts/headroom.py                       # results/headroom.md
    python scripts/headroom.py --iterations 8 --scenarios ece15

For each scenario: the tuned 2-DOF controller's speed RMSE and copper loss (seed 0), the best of
``--iterations`` learning runs (its RMSE and copper as ratios of the controller's), and the
sequence learned for seed 0 replayed on seeds 1 and 2 (other initial rotor angles) beside the
controller alone there. Validation scenarios only: nothing here looks at the test split.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ev_srm_env.splits import VALIDATION


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", nargs="+", default=list(VALIDATION.scenarios),
                    help="validation scenarios (default: all three)")
    ap.add_argument("--iterations", type=int, default=15, help="learning runs per scenario")
    ap.add_argument("--gain", type=float, default=0.3, help="learning gain g in (0, 1]")
    ap.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    args = ap.parse_args(argv)
    unknown = [s for s in args.scenarios if s not in VALIDATION.scenarios]
    if unknown:
        ap.error(f"--scenarios takes validation scenarios {list(VALIDATION.scenarios)}, got "
                 f"{unknown}")
    if args.iterations < 1 or not 0.0 < args.gain <= 1.0:
        ap.error("--iterations must be ≥ 1 and --gain in (0, 1]")
    import math

    from agents.evaluate import make_env
    from agents.headroom import learn_sequence, replay
    from ev_srm_env.kernels.layout import X_THETA

    env = make_env("lut_2dof", args.scenarios[0])
    plant = env.unwrapped.plant  # type: ignore[attr-defined]
    stroke = plant.params.motor.stroke
    phases = []
    for seed in (0, 1, 2):  # the initial rotor angle's place within a stroke (deg)
        env.reset(seed=seed)
        phases.append(math.degrees(plant.state[X_THETA] % stroke))
    env.close()

    rows = []
    start = time.perf_counter()
    for sc in args.scenarios:
        out = learn_sequence(sc, 0, args.iterations, args.gain)
        h0, hb = out["history"][0], out["history"][out["best"]]
        others = []
        for seed in (1, 2):
            alone = replay(sc, seed, out["sequence"] * 0.0)
            moved = replay(sc, seed, out["sequence"])
            others.append(f"{alone['rmse'] * 1e3:.3f} → {moved['rmse'] * 1e3:.3f}")
        rows.append((sc, h0, hb, out["best"], out["faults"][out["best"]], others))
        print(f"{sc}: {h0['rmse'] * 1e3:.3f} → {hb['rmse'] * 1e3:.3f} mm/s "
              f"(×{hb['rmse'] / h0['rmse']:.2f}, copper ×{hb['e_cu'] / h0['e_cu']:.3f}, run "
              f"{out['best']}); seeds 1, 2 with seed 0's sequence: {'; '.join(others)}",
              flush=True)
    seconds = time.perf_counter() - start
    lines = [
        "# Headroom on the validation cycles: an iterative-learning oracle",
        "",
        f"`python scripts/headroom.py --iterations {args.iterations} --gain {args.gain}` "
        f"({seconds:.0f} s). The tuned 2-DOF controller (`lut_2dof`) plus a torque sequence "
        "learned over repeated runs of the same episode (seed 0), `agents.headroom`. Speed RMSE "
        "in mm/s. The seeds start the rotor at "
        + ", ".join(f"{p:.2f}°" for p in phases)
        + f" within a {math.degrees(stroke):g}° stroke (seeds 0, 1, 2).",
        "",
        "| scenario | lut_2dof RMSE | copper (J) | oracle RMSE | RMSE ratio | copper ratio | "
        "best run | fault | seeds 1, 2: lut_2dof → with seed 0's sequence |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for sc, h0, hb, best, fault, others in rows:
        lines.append(f"| {sc} | {h0['rmse'] * 1e3:.3f} | {h0['e_cu']:.1f} | "
                     f"{hb['rmse'] * 1e3:.3f} | {hb['rmse'] / h0['rmse']:.2f} | "
                     f"{hb['e_cu'] / h0['e_cu']:.3f} | {best} | {fault or 'none'} | "
                     f"{'; '.join(others)} |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "headroom.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out / 'headroom.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
