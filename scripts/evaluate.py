"""Evaluate policies on scenarios through one harness (:mod:`agents.evaluate`).

    python scripts/evaluate.py --policy fixed lut --scenario paper_cycle ece15 --seeds 0 1 2
    python scripts/evaluate.py --policy lut_2dof runs/EVSRM-v1__ppo__0/best/best_model.zip \
        --scenario udds

A policy is a baseline name (``fixed``: the paper's normal controller, ``lut``: its proposed one,
``lut_preview`` and ``lut_2dof``: the stronger classical ones) or an SB3 model file (its
``vecnormalize.pkl`` and ``env_kwargs.json`` beside it are applied). For the benchmark on the
splits, use ``scripts/compare_agent.py``. Writes ``metrics.md``,
``metrics.csv`` and one speed figure per scenario under ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from agents.evaluate import evaluate, write_table
from ev_srm_env.reference import SCENARIOS


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", nargs="+", default=["fixed", "lut"],
                    help="baseline names (fixed, lut, lut_preview, lut_2dof) or SB3 model files")
    ap.add_argument("--scenario", nargs="+", default=["paper_cycle"],
                    help=f"scenarios: random or one of {sorted(SCENARIOS)}")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="env seeds")
    ap.add_argument("--env-kwargs", default="{}",
                    help="JSON of EVSRM-v1 arguments for every policy, e.g. "
                         "'{\"randomize\": [\"grade\", \"load\"]}' with --scenario random")
    ap.add_argument("--out", type=Path, default=Path("results") / "evaluate",
                    help="output folder")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for scenario in args.scenario:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for spec in args.policy:
            name = Path(spec).parent.name if spec.endswith(".zip") else spec
            metrics, records = evaluate(spec, scenario, seeds=args.seeds,
                                        env_kwargs=json.loads(args.env_kwargs))
            rows.append((name, scenario, metrics))
            ax.plot(records[0]["time"], records[0]["v"], label=name)
        ax.plot(records[0]["time"], records[0]["v_ref"], "k--", lw=1, label="reference")
        ax.set(title=f"{scenario}, seed {args.seeds[0]}", xlabel="time (s)",
               ylabel="speed (m/s)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.out / f"{scenario}.png", dpi=80)
        plt.close(fig)
    print(write_table(rows, args.out / "metrics.md", args.out / "metrics.csv"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
