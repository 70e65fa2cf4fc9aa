"""The shipped trained agent beside the paper's two controllers (part of ``scripts/demo.sh``).

    python scripts/compare_agent.py
    python scripts/compare_agent.py --agent runs/EVSRM-v0__ppo__0/best/best_model.zip \
        --randomize grade,load,shift,mass,wind --out results/candidate

Runs the normal (``fixed``) and proposed (``lut``) controllers, the proposed one with a
reference preview in its speed loop (a stronger classical baseline, not the paper's) and the
shipped agent (``agents/trained/EVSRM-v0``, or ``--agent``) through one harness on ``paper_cycle``,
``paper_braking`` and the scaled ECE-15 for seeds 0–2, and on random profiles with the
training's domain randomisation from seeds 1000–1004, which training never used. Writes
``results/agent_metrics.md`` / ``.csv`` and ``results/agent.png``, and prints the goal check: at
least 30 % lower speed RMSE than the look-up-table controller at no more copper loss, and no
fault, scenario by scenario.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from agents.baselines import LookupTablePolicy
from agents.evaluate import SHIPPED_AGENT, evaluate, make_env, write_table

ROOT = Path(__file__).resolve().parents[1]
PREVIEW = 0.3
"""The preview weight of the stronger classical baseline (``LookupTablePolicy(preview=…)``)."""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "results", help="output folder")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2],
                    help="seeds of the paper scenarios and ECE-15")
    ap.add_argument("--random-seeds", type=int, nargs="+", default=list(range(1000, 1005)),
                    help="seeds of the random profiles (never used in training)")
    ap.add_argument("--agent", type=Path, default=SHIPPED_AGENT,
                    help="the agent's model file, with vecnormalize.pkl and env_kwargs.json "
                         "beside it (default: the shipped agent)")
    ap.add_argument("--randomize", default=None,
                    help="domain randomisation of the random profiles, comma-separated "
                         "(default: the training's, from training.json beside the model)")
    args = ap.parse_args(argv)
    if not args.agent.is_file():
        ap.error(f"--agent: no model file at {args.agent}")
    info_file = args.agent.parent / "training.json"
    training = json.loads(info_file.read_text()) if info_file.is_file() else None
    if args.randomize is None and training is None:
        ap.error(f"--randomize is needed: no training.json beside {args.agent}")
    randomize = (training["randomize"] if args.randomize is None
                 else [r for r in args.randomize.split(",") if r])
    preview = LookupTablePolicy(make_env("lut"), preview=PREVIEW)
    policies = {"fixed": ("fixed", "normal controller"),
                "lut": ("lut", "proposed controller (LUT)"),
                "preview": (preview, f"LUT with preview (w = {PREVIEW})"),
                "agent": (str(args.agent), "trained agent")}
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    jobs = [(sc, args.seeds, {}) for sc in ("paper_cycle", "paper_braking", "ece15")]
    jobs.append(("random", args.random_seeds, {"randomize": randomize}))
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows, results = [], {}
    fig, ax = plt.subplots(3, 1, figsize=(9, 9))
    for n, (scenario, seeds, kwargs) in enumerate(jobs):
        for key, (pol, label) in policies.items():
            metrics, records = evaluate(pol, scenario, seeds=seeds, env_kwargs=kwargs)
            results[key, scenario] = metrics
            rows.append((label, scenario, metrics))
            if n < 3:
                ax[n].plot(records[0]["time"], records[0]["v"], lw=1, label=label)
        if n < 3:
            ax[n].plot(records[0]["time"], records[0]["v_ref"], "k--", lw=1, label="reference")
            ax[n].set(title=f"{scenario}, seed {seeds[0]}", xlabel="time (s)",
                      ylabel="speed (m/s)")
            ax[n].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out / "agent.png", dpi=80)
    plt.close(fig)
    print(write_table(rows, args.out / "agent_metrics.md", args.out / "agent_metrics.csv"))
    if training is not None:
        print(f"agent: {training['algo']} for {training['timesteps']} steps in "
              f"{training['minutes']:.0f} min ({training['command']})")
    for scenario, _, _ in jobs:
        a, b = results["agent", scenario], results["lut", scenario]
        cut = 1 - a["rmse"] / b["rmse"]
        verdict = ("meets" if cut >= 0.3 and a["e_cu"] <= b["e_cu"] and not a["faults"]
                   else "misses")
        change = f"{100 * cut:.0f} % lower" if cut >= 0 else f"{-100 * cut:.0f} % higher"
        print(f"{scenario}: RMSE {a['rmse']:.4f} vs {b['rmse']:.4f} m/s ({change}), copper "
              f"loss {a['e_cu']:.1f} vs {b['e_cu']:.1f} J, {a['faults']} faults in "
              f"{a['seeds']} episodes: {verdict} the goal")
    print(f"in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
