"""Evaluate policies on scenarios through one harness (:mod:`agents.evaluate`).

    ev-srm-evaluate runs/EVSRM-v1__ppo__0                 # a run folder: its best model, else
                                                          # its final one
    ev-srm-evaluate --policy fixed lut --scenario paper_cycle ece15 --seeds 0 1 2
    ev-srm-evaluate lut_2dof logs/ppo/EVSRM-v1_1 --scenario udds   # an rl-zoo3 run folder

(``python scripts/evaluate.py`` is the same command.) A policy is a baseline name, in any case
(``fixed``: the paper's normal controller, ``lut``: its proposed one, ``lut_preview``,
``lut_2dof`` and ``lut_ffp``: the stronger classical ones), ``agent`` (the shipped agent), or a
saved SB3 model: a run folder of ``ev-srm-train`` (``best/best_model.zip`` if there is one,
else ``final/model.zip``), an rl-zoo3 run folder, or a model file, with the normalisation and
env arguments saved with it (:func:`agents.evaluate.find_model`; each model's line says which
files it read). For the benchmark on the splits, use ``ev-srm-compare``. Writes
``metrics.md``, ``metrics.csv`` and one speed figure per scenario under ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.commands.common import (
    add_quiet,
    check_env,
    kwargs_arg,
    make_parser,
    policy_arg,
    progress,
    scenario_arg,
)


def build_parser() -> argparse.ArgumentParser:
    ap = make_parser(__doc__)
    ap.add_argument("policies", nargs="*", metavar="POLICY", default=argparse.SUPPRESS,
                    help="baseline names (any case), 'agent', model files or run folders; "
                         "without any here or in --policy: fixed lut")
    ap.add_argument("--policy", nargs="+", default=argparse.SUPPRESS,
                    help="more of the same, after the POLICY ones")
    ap.add_argument("--scenario", nargs="+", default=["paper_cycle"],
                    help="scenarios: random or a named one (an error lists them)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="env seeds")
    ap.add_argument("--env-kwargs", default="{}",
                    help="EVSRM-v1 arguments for every policy, as JSON or key:value pairs, "
                         "e.g. '{\"randomize\": [\"grade\", \"load\"]}' with --scenario random")
    ap.add_argument("--out", type=Path, default=Path("results") / "evaluate",
                    help="output folder")
    add_quiet(ap)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    specs = [*getattr(args, "policies", []), *getattr(args, "policy", [])] or ["fixed", "lut"]
    scenarios = [scenario_arg(ap, "--scenario", s) for s in args.scenario]
    env_kwargs = kwargs_arg(ap, "--env-kwargs", args.env_kwargs)
    for scenario in scenarios:
        check_env(ap, "--env-kwargs", env_kwargs, scenario=scenario)
    policies = []
    for spec in specs:
        policy = policy_arg(ap, "--policy", spec)
        if not isinstance(policy, str):  # its env arguments under the user's
            print(f"{spec}: {policy.source}", flush=True)
            check_env(ap, "--env-kwargs", {**policy.env_kwargs, **env_kwargs},
                      scenario=scenarios[0])
        name = policy if isinstance(policy, str) else _label(Path(spec))
        policies.append((name, policy))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from agents.evaluate import evaluate, write_table

    args.out.mkdir(parents=True, exist_ok=True)
    bar = progress(len(scenarios) * len(policies) * len(args.seeds), "episodes", args.quiet)
    rows = []
    for scenario in scenarios:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        for name, policy in policies:
            bar.set_description(f"{name} on {scenario}")
            metrics, records = evaluate(policy, scenario, seeds=args.seeds,
                                        env_kwargs=env_kwargs, progress=bar)
            rows.append((name, scenario, metrics))
            ax.plot(records[0]["time"], records[0]["v"], label=name)
        ax.plot(records[0]["time"], records[0]["v_ref"], "k--", lw=1, label="reference")
        ax.set(title=f"{scenario}, seed {args.seeds[0]}", xlabel="time (s)",
               ylabel="speed (m/s)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(args.out / f"{scenario}.png", dpi=80)
        plt.close(fig)
    bar.close()
    print(write_table(rows, args.out / "metrics.md", args.out / "metrics.csv"))
    return 0


def _label(path: Path) -> str:
    """A model's name in the table: its run folder's (``…/best/best_model.zip`` → the run)."""
    path = path.resolve()
    if path.is_file():
        path = path.parent
    return path.parent.name if path.name in ("best", "final") else path.name
