"""Tune the stronger classical baselines on the validation split (never on the test split).

    python scripts/tune_baselines.py            # writes results/baseline_tuning.md / .csv

Runs a grid of settings of ``lut_preview`` (preview weight w, speed-loop bandwidth ω_n) and
``lut_2dof`` (feed-forward gain k_ff, w, ω_n) through the harness on every episode of
:data:`ev_srm_env.splits.VALIDATION`, beside the paper's look-up-table controller. Each setting's
score is its speed RMSE over the LUT's, averaged over the validation scenarios; a setting that
spends more copper than the LUT on average, or faults more often, is not eligible. (The LUT
itself faults on some random profiles: an angle shift past 30° on an uphill grade leaves no
forward torque in its window, and the vehicle rolls back.) The best eligible setting of each
controller is printed in the form of :data:`agents.baselines.TUNED`, which holds the chosen
ones.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import sys
import time
from pathlib import Path

import numpy as np

from agents.baselines import PreviewLookupTablePolicy, TwoDofPolicy
from agents.evaluate import evaluate_split, make_env
from ev_srm_env.splits import VALIDATION

ROOT = Path(__file__).resolve().parents[1]
GRID = {
    "lut_preview": {"omega_n": (10.0, 15.0, 20.0, 25.0, 30.0, 40.0),
                    "preview": (0.0, 0.1, 0.2, 0.3, 0.4)},
    "lut_2dof": {"omega_n": (10.0, 15.0, 20.0, 25.0, 30.0, 40.0), "preview": (0.0, 0.2),
                 "k_ff": (0.7, 1.0, 1.3)},
}
CLASSES = {"lut_preview": PreviewLookupTablePolicy, "lut_2dof": TwoDofPolicy}


def validation_metrics(policy) -> dict[str, dict]:
    """``{scenario: metrics}`` of ``policy`` (a name or an object) over the validation split."""
    return {s: m for s, (m, _) in evaluate_split(policy, VALIDATION).items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "results", help="output folder")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    ref = validation_metrics("lut")
    ref_faults = sum(m["faults"] for m in ref.values())
    print(f"lut: {ref_faults} faults in the validation split", flush=True)
    env = make_env("lut")
    rows = []
    for name, grid in GRID.items():
        keys = list(grid)
        for values in itertools.product(*grid.values()):
            setting = dict(zip(keys, values, strict=True))
            m = validation_metrics(CLASSES[name](env, **setting))
            rmse = float(np.mean([m[s]["rmse"] / ref[s]["rmse"] for s in m]))
            cu = float(np.mean([m[s]["e_cu"] / ref[s]["e_cu"] for s in m]))
            faults = sum(m[s]["faults"] for s in m)
            rows.append((name, setting, rmse, cu, faults))
            print(f"{name} {setting}: RMSE ×{rmse:.3f}, copper ×{cu:.3f} of the LUT, "
                  f"{faults} faults ({time.perf_counter() - t0:.0f} s)", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    lines = ["| controller | setting | RMSE / LUT | copper / LUT | faults | chosen |",
             "|---|---|---|---|---|---|"]
    best = {}
    for name in GRID:
        ok = [r for r in rows if r[0] == name and r[3] <= 1.0 and r[4] <= ref_faults]
        best[name] = min(ok, key=lambda r: r[2])[1] if ok else None
    with open(args.out / "baseline_tuning.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["controller", "omega_n", "preview", "k_ff", "rmse_ratio", "copper_ratio",
                    "faults"])
        for name, setting, rmse, cu, faults in rows:
            w.writerow([name, setting["omega_n"], setting["preview"], setting.get("k_ff", ""),
                        rmse, cu, faults])
            chosen = "**yes**" if setting == best[name] else ""
            text = ", ".join(f"{k} = {v:g}" for k, v in setting.items())
            lines.append(f"| {name} | {text} | {rmse:.3f} | {cu:.3f} | {faults} | {chosen} |")
    (args.out / "baseline_tuning.md").write_text(
        "Classical baselines tuned on the validation split (`python scripts/tune_baselines.py`):"
        " speed RMSE and copper loss over the paper's LUT controller's, averaged over "
        f"{', '.join(s for s, _, _ in VALIDATION.jobs())}.\n\n" + "\n".join(lines) + "\n")
    print("TUNED =", best)
    print(f"in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
