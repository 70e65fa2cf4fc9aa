"""Fit the ripple map of :mod:`agents.ripple` on the validation cycles and write the shipped
file, then compare the compensated 2-DOF controller with the plain one on them.

    python scripts/fit_ripple.py          # ev_srm_env/data/ripple_map.json, results/ripple.md
    python scripts/fit_ripple.py --out /tmp/map.json --no-compare

Fitted on ``paper_cycle``, ``ece15`` and ``eudc`` (validation; seeds 0–2, the last held out for
the reported R²). The comparison runs both controllers on the whole validation split.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    from agents.ripple import MAP_PATH

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=MAP_PATH, help="the map's JSON file")
    ap.add_argument("--results", type=Path, default=Path("results"),
                    help="folder of ripple.md (the validation comparison)")
    ap.add_argument("--no-compare", action="store_true", help="fit and write the map only")
    args = ap.parse_args(argv)
    from agents.ripple import fit_ripple_map

    start = time.perf_counter()
    ripple = fit_ripple_map()
    ripple.save(args.out)
    print(f"fitted in {time.perf_counter() - start:.0f} s: R² {ripple.r2:.3f} on the held-out "
          f"seed; commands up to {ripple.torque_max:.2f} N·m, speeds up to "
          f"{ripple.omega_max:.1f} rad/s; wrote {args.out}")
    if args.no_compare:
        return 0
    from agents.baselines import RippleCompensatedPolicy
    from agents.evaluate import evaluate, make_env
    from ev_srm_env.splits import VALIDATION

    lines = ["# The ripple-compensated 2-DOF controller on the validation split", "",
             f"`python scripts/fit_ripple.py`: the map explains {ripple.r2:.1%} of the period-mean "
             "torque's deviation from the command on the held-out seed (`agents.ripple`). "
             "Speed RMSE in mm/s, copper loss in J, means over the seeds.", "",
             "| scenario | lut_2dof RMSE | lut_2dof_rc RMSE | ratio | copper ratio | faults |",
             "|---|---|---|---|---|---|"]
    for scenario, seeds, kw in VALIDATION.jobs():
        plain, _ = evaluate("lut_2dof", scenario, seeds, env_kwargs=kw)
        env = make_env("lut_2dof_rc", scenario, **kw)
        comp, _ = evaluate(RippleCompensatedPolicy(env, ripple=ripple), scenario, seeds,
                           env_kwargs=kw)
        env.close()
        line = (f"| {scenario} | {plain['rmse'] * 1e3:.3f} | {comp['rmse'] * 1e3:.3f} | "
                f"{comp['rmse'] / plain['rmse']:.3f} | {comp['e_cu'] / plain['e_cu']:.3f} | "
                f"{plain['faults']} / {comp['faults']} |")
        lines.append(line)
        print(line, flush=True)
    args.results.mkdir(parents=True, exist_ok=True)
    (args.results / "ripple.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
