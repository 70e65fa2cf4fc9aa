"""Train an agent by imitation of an iterative-learning oracle (:mod:`agents.imitation`), in
the layout of ``scripts/train.py``'s runs, so that ``scripts/ship_agent.py`` ships it.

    python scripts/distill.py                      # runs/EVSRM-v1__distill__0 (about 13 min)
    python scripts/distill.py --seeds 120 --rounds 3 --out /tmp/runs

Round 0 runs the oracle on ``--seeds`` training profiles around the base alone and fits the
student; each further round (DAgger) runs the oracle around the last student on
``--round-seeds`` new training profiles and fits a new student on all the data so far. Every
student is scored on the validation split (``agents.callbacks.benchmark_score`` against the
best classical controller per scenario, as the PPO runs are), both in its env and with no
correction at standstill (``torque_correction_standstill=False``), the better of the two
counting; the best student is kept (``best/``, its env arguments those of its better score).
The test split is never read.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=240, help="training profiles of round 0")
    ap.add_argument("--rounds", type=int, default=1,
                    help="rounds (≥ 1): round 0, then DAgger's around the last student")
    ap.add_argument("--round-seeds", type=int, default=80,
                    help="new training profiles per DAgger round")
    ap.add_argument("--iterations", type=int, default=8, help="oracle runs per profile")
    ap.add_argument("--gain", type=float, default=0.3, help="the oracle's learning gain")
    ap.add_argument("--copper-budget", type=float, default=None,
                    help="the oracle's copper budget, a share of its first run's (default none)")
    ap.add_argument("--epochs", type=int, default=20, help="passes of each fit")
    ap.add_argument("--processes", type=int, default=2, help="worker processes of the oracle")
    ap.add_argument("--seed", type=int, default=0, help="the fit's seed (torch, the split)")
    ap.add_argument("--env-kwargs", default=None,
                    help="JSON env arguments (default agents.imitation.ENV_KWARGS)")
    ap.add_argument("--out", type=Path, default=Path("runs"), help="folder of run folders")
    args = ap.parse_args(argv)
    from ev_srm_env.splits import TRAIN_SEED_LIMIT

    if args.rounds < 1 or args.seeds < 1 or (args.rounds > 1 and args.round_seeds < 1):
        ap.error("--rounds and --seeds must be ≥ 1, --round-seeds ≥ 1 with more than one round")
    total = args.seeds + (args.rounds - 1) * args.round_seeds
    if total > TRAIN_SEED_LIMIT:
        ap.error(f"--seeds + rounds × --round-seeds = {total} profiles, past the training "
                 f"split's {TRAIN_SEED_LIMIT} seeds")
    for name in ("iterations", "epochs", "processes"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be ≥ 1")
    if args.seed < 0:
        ap.error(f"--seed must be ≥ 0, got {args.seed}")
    if not 0.0 < args.gain <= 1.0:
        ap.error(f"--gain must be in (0, 1], got {args.gain}")
    if args.copper_budget is not None and not 0.5 <= args.copper_budget <= 2.0:
        ap.error(f"--copper-budget must be a share in [0.5, 2], got {args.copper_budget}")
    import torch

    from agents import imitation as im
    from agents.callbacks import benchmark_score, best_classical, split_metrics
    from agents.evaluate import ENV_ID, SB3Policy
    from ev_srm_env.splits import VALIDATION

    torch.set_num_threads(1)
    try:
        env_kwargs = dict(im.ENV_KWARGS) if args.env_kwargs is None else json.loads(
            args.env_kwargs)
    except json.JSONDecodeError as err:
        ap.error(f"--env-kwargs: not JSON ({err})")
    if not isinstance(env_kwargs, dict):
        ap.error(f"--env-kwargs: a JSON object of env arguments, got {args.env_kwargs}")
    try:  # the env and the oracle's settings, before any work
        im.check_env_kwargs(env_kwargs)
    except (TypeError, ValueError) as err:
        ap.error(f"--env-kwargs: {' '.join(str(err).split())}")
    run = args.out / f"{ENV_ID}__distill__{args.seed}"
    if run.exists():
        ap.error(f"{run} exists: remove it or choose another --seed or --out")
    command = " ".join(["python scripts/distill.py", *(shlex.quote(a) for a in (
        argv if argv is not None else sys.argv[1:]))])
    start = time.perf_counter()

    def minutes() -> float:
        return (time.perf_counter() - start) / 60.0
    print("validation reference (the classical controllers)...", flush=True)
    reference = best_classical(VALIDATION, env_kwargs)
    data_o, data_a, data_g, episodes, scores, steps = [], [], [], [], [], []
    used, env_steps, student, best_score = 0, 0, None, np.inf
    for r in range(args.rounds):
        count = args.seeds if r == 0 else args.round_seeds
        seeds = range(used, used + count)
        used += count
        print(f"round {r}: the oracle on training seeds {seeds.start}–{seeds.stop - 1}"
              f"{' around the student of round ' + str(r - 1) if student else ''}", flush=True)
        data = im.collect(env_kwargs, seeds, args.iterations, args.gain, student,
                          args.processes, args.copper_budget)
        data_o.append(data["obs"])
        data_a.append(data["actions"])
        data_g.append(data["groups"] + seeds.start)  # a profile's label: its seed
        episodes += [{**e, "round": r} for e in data["episodes"]]
        ratio = np.mean([e["rmse_oracle"] / e["rmse_start"] for e in data["episodes"]])
        print(f"  {data['obs'].shape[0]} periods, oracle RMSE ×{ratio:.3f} of its start "
              f"({minutes():.1f} min)", flush=True)
        model, normalizer, fit = im.fit_policy(np.concatenate(data_o), np.concatenate(data_a),
                                               env_kwargs, np.concatenate(data_g),
                                               epochs=args.epochs, seed=args.seed)
        folder = im.save_student(run / "rounds" / str(r), model, normalizer, env_kwargs,
                                 {"round": r, **fit})
        variants: dict[str, dict] = {"in its env": {}}  # and with no correction at rest
        if env_kwargs.get("torque_correction_standstill", True):
            variants["no correction at standstill"] = {"torque_correction_standstill": False}
        scored = {name: benchmark_score(split_metrics(SB3Policy(folder), VALIDATION, change),
                                        reference) for name, change in variants.items()}
        for name, s in scored.items():
            print(f"  {name}: validation score {s['score']:.3f}", flush=True)
        pick = min(scored, key=lambda name: scored[name]["score"])
        result, still = scored[pick], variants[pick]
        result["variants"] = {name: v["score"] for name, v in scored.items()}
        env_steps += data["env_steps"]  # every step of the oracle's runs
        steps.append(env_steps)
        result.update(timesteps=steps[-1], round=r, fit=fit, env_change=still)
        scores.append(result["score"])
        (run / "eval").mkdir(parents=True, exist_ok=True)
        with open(run / "eval" / "validation.jsonl", "a") as f:
            f.write(json.dumps(result) + "\n")
        np.savez(run / "eval" / "evaluations.npz", timesteps=np.array(steps),
                 results=-np.array(scores)[:, None])
        print(f"  fit R² {fit['r2']:.3f}; validation score {result['score']:.3f} "
              f"({', '.join(f'{s} {v:.3f}' for s, v in result['rmse_ratio'].items())}; "
              f"copper {', '.join(f'{v:.4f}' for v in result['copper_ratio'].values())}; "
              f"{result['faults']} faults; {minutes():.1f} min)", flush=True)
        if result["score"] < best_score:
            best_score = result["score"]
            im.save_student(run / "best", model, normalizer, {**env_kwargs, **still},
                            {"round": r, **fit}, model_name="best_model.zip")
        student = folder
    seconds = time.perf_counter() - start
    (run / "final").mkdir(parents=True, exist_ok=True)
    (run / "final" / "timing.json").write_text(json.dumps(
        {"timesteps": steps[-1], "seconds": seconds}))
    (run / "episodes.json").write_text(json.dumps(episodes, indent=1))
    (run / "args.json").write_text(json.dumps({
        "args": {"algo": "ppo", "random_drive": im.TRAINING_PROFILES["random_drive"],
                 "randomize": ",".join(im.TRAINING_PROFILES["randomize"])},
        "method": "distilled from an iterative-learning oracle (agents.imitation)",
        "n_envs": args.processes, "hyperparams": {
            "net_arch": [128, 128], "epochs": args.epochs, "iterations": args.iterations,
            "gain": args.gain, "copper_budget": args.copper_budget, "seeds": args.seeds,
            "rounds": args.rounds, "round_seeds": args.round_seeds}, "command": command}, indent=2))
    print(f"{run}: best validation score {best_score:.3f} (round "
          f"{int(np.argmin(scores))}), {seconds / 60:.1f} min", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
