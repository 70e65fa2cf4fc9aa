"""Tune the stronger classical baselines on the validation split (never on the test split).

    ev-srm-tune-baselines           # writes results/baseline_tuning.md / .csv
                                    # (python scripts/tune_baselines.py is the same command)

Runs a grid of settings of ``lut_preview`` (preview weight w, speed-loop bandwidth ω_n),
``lut_2dof`` (feed-forward gain k_ff, w, ω_n, the feed-forward's horizon), ``lut_ffp`` (ω_n,
which sets its K_p, and the horizon), ``lut_2dof_rc`` (ω_n and ζ), ``lut_2dof_sa`` (its shift
detector, then ω_n and ζ) and ``lut_ffpi_sa`` (ω_n and ζ; ``--only`` picks some) through
the harness on every episode of :data:`ev_srm_env.splits.VALIDATION`, beside the paper's
look-up-table controller. Each setting's score is its speed RMSE over the LUT's, averaged over
the validation scenarios; a setting that spends more copper than the LUT on average, or faults
more often, is not eligible. (The LUT itself faults on some random profiles: an angle shift past
30° on an uphill grade leaves no forward torque in its window, and the vehicle rolls back.) The
best eligible setting of each controller is printed in the form of
:data:`agents.baselines.TUNED`, which holds the chosen ones.
"""

from __future__ import annotations

import csv
import itertools
import sys
import time
from pathlib import Path

import numpy as np

from agents.baselines import make_baseline
from agents.commands.common import add_quiet, make_parser, progress
from agents.evaluate import evaluate_split, make_env, split_episodes
from ev_srm_env.splits import VALIDATION

Stage = dict[str, tuple[float, ...]]
"""One block of a controller's grid: the values tried per setting, every combination run."""

GRID: dict[str, tuple[Stage, ...]] = {
    "lut_ffp": ({"omega_n": (15.0, 20.0, 25.0, 40.0, 60.0, 80.0, 100.0),
                 "horizon": (0.005, 0.01, 0.02, 0.03, 0.05, 0.1)},),
    "lut_2dof": ({"omega_n": (15.0, 25.0, 30.0, 40.0), "preview": (0.0, 0.2),
                  "k_ff": (1.0, 1.3), "horizon": (0.01, 0.03, 0.1)},),
    "lut_preview": ({"omega_n": (10.0, 15.0, 20.0, 25.0, 30.0, 40.0),
                     "preview": (0.0, 0.1, 0.2, 0.3, 0.4)},),
    "lut_2dof_rc": ({"omega_n": (25.0, 30.0, 40.0, 60.0), "zeta": (1.0,)},
                    {"omega_n": (10.0, 15.0, 20.0, 25.0), "zeta": (2.4, 4.0, 6.0)}),
    "lut_2dof_sa": ({"omega_n": (25.0,), "zeta": (1.0,), "tau": (0.005, 0.01, 0.02, 0.05),
                     "kappa": (0.1, 0.3, 0.6), "t_min": (0.1, 0.2, 0.4)},
                    {"omega_n": (10.0, 15.0, 20.0, 25.0, 40.0), "zeta": (1.0, 2.4, 4.0, 6.0),
                     "tau": (0.005,), "kappa": (0.3,), "t_min": (0.2,)},
                    {"omega_n": (10.0, 15.0), "zeta": (8.0, 10.0), "tau": (0.005,),
                     "kappa": (0.3,), "t_min": (0.2,)}),
    "lut_ffpi_sa": ({"omega_n": (10.0, 15.0, 20.0, 25.0, 40.0),
                     "zeta": (1.0, 2.4, 4.0, 6.0)},),
}
"""The settings tried per controller: the union of its stages' combinations, each setting once
(``horizon``: the feed-forward's, s; see :func:`agents.baselines.ff_preview`). A later stage
holds the settings an earlier one chose and tries others around them, one coordinate search.
``lut_ffp`` (the agents' base before run 17) comes first.
``lut_2dof_rc`` keeps the 2-DOF controller's tuned feed-forward and tries its speed loop: the
compensation leaves less error for the loop, so the best bandwidth may move; its second stage
tries the damping ζ as ``lut_ffpi_sa``'s grid does.
``lut_2dof_sa`` first tries its shift detector with ``lut_2dof_rc``'s first speed loop (ω_n =
25 rad/s, ζ = 1): the estimate's forgetting time ``tau`` (s), the gain ``kappa`` below −1 × which
it turns and the least command ``t_min`` (N·m) it judges; its second stage keeps the detector
chosen and tries its PI's ω_n and ζ (K_p = 2ζω_n·J, K_i = ω_n²·J: a larger ζ moves the PI's
zero, ω_n/(2ζ), below its bandwidth); its third, larger ζ at the low bandwidths, as the second
chose ζ = 6, its largest. ``lut_ffpi_sa`` (the base of runs 17–18: feed-forward + PI with
that detector, in the env) keeps ``lut_2dof``'s horizon and ``lut_2dof_sa``'s detector and tries
the same ω_n and ζ."""


def settings(name: str, stages: int | None = None) -> list[dict[str, float]]:
    """The settings of ``name``'s :data:`GRID` (of its first ``stages`` stages, or all), each
    once, in the order they are run. ValueError if its stages do not all name the same
    arguments."""
    blocks = GRID[name][:stages]
    keys = list(blocks[0])
    out: list[dict[str, float]] = []
    for stage in blocks:
        if set(stage) != set(keys):
            raise ValueError(f"GRID[{name!r}]: every stage names {keys}, got {list(stage)}")
        for values in itertools.product(*(stage[k] for k in keys)):
            setting = dict(zip(keys, values, strict=True))
            if setting not in out:
                out.append(setting)
    return out


def validation_metrics(policy, bar=None) -> dict[str, dict]:
    """``{scenario: metrics}`` of ``policy`` (a name or an object) over the validation split."""
    return {s: m for s, (m, _) in evaluate_split(policy, VALIDATION, progress=bar).items()}


def choose(rows, name: str, ref_faults: int) -> dict | None:
    """The setting of ``name`` with the least RMSE ratio among ``rows`` ((controller, setting,
    RMSE ratio, copper ratio, faults)) that spend no more copper than the LUT (ratio ≤ 1) and
    fault no more often (``ref_faults``); None if none does."""
    ok = [r for r in rows if r[0] == name and r[3] <= 1.0 and r[4] <= ref_faults]
    return min(ok, key=lambda r: r[2])[1] if ok else None


def main(argv=None) -> int:
    ap = make_parser(__doc__)
    ap.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    ap.add_argument("--only", nargs="+", choices=sorted(GRID), default=None,
                    help="tune these controllers only (default: all of GRID); give another "
                         "--out to keep results/baseline_tuning.md")
    add_quiet(ap)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    runs = {name: settings(name) for name in GRID if args.only is None or name in args.only}
    bar = progress((1 + sum(map(len, runs.values()))) * split_episodes(VALIDATION), "tuning",
                   args.quiet)
    ref = validation_metrics("lut", bar)
    ref_faults = sum(m["faults"] for m in ref.values())
    print(f"lut: {ref_faults} faults in the validation split", flush=True)
    env = make_env("lut")
    rows = []
    for name, tried in runs.items():
        for setting in tried:
            m = validation_metrics(make_baseline(name, env, **setting), bar)
            rmse = float(np.mean([m[s]["rmse"] / ref[s]["rmse"] for s in m]))
            cu = float(np.mean([m[s]["e_cu"] / ref[s]["e_cu"] for s in m]))
            faults = sum(m[s]["faults"] for s in m)
            rows.append((name, setting, rmse, cu, faults))
            print(f"{name} {setting}: RMSE ×{rmse:.3f}, copper ×{cu:.3f} of the LUT, "
                  f"{faults} faults ({time.perf_counter() - t0:.0f} s)", flush=True)
    bar.close()
    args.out.mkdir(parents=True, exist_ok=True)
    lines = ["| controller | setting | RMSE / LUT | copper / LUT | faults | chosen |",
             "|---|---|---|---|---|---|"]
    best = {name: choose(rows, name, ref_faults) for name in runs}
    with open(args.out / "baseline_tuning.csv", "w", newline="") as f:
        w = csv.writer(f)
        keys = list(dict.fromkeys(["omega_n", "preview", "k_ff", "horizon",
                                   *(k for _, s, _, _, _ in rows for k in s)]))
        w.writerow(["controller", *keys, "rmse_ratio", "copper_ratio", "faults"])
        w.writerow(["lut", 10.0, *[""] * (len(keys) - 1), 1.0, 1.0, ref_faults])  # the reference
        for name, setting, rmse, cu, faults in rows:
            w.writerow([name, *(setting.get(k, "") for k in keys), rmse, cu, faults])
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
