"""Tune an agent's hyperparameters with Ray Tune: trials of :func:`agents.train.train`, an ASHA
scheduler stopping the poor ones early and Optuna's sampler choosing the next.

    ev-srm-tune --samples 8 --timesteps 500000 --eval-freq 100000       # a local Ray
    ev-srm-tune --address auto --samples 64 --storage /shared/tune      # a cluster
    ev-srm-tune --train '{"algo": "ppo", "env_kwargs": {"action_mode": "torque"}}'

(``python scripts/tune.py`` is the same command; it needs ``pip install "ev-srm-env[ray]"``.)
Each trial is a training run (``--train``: the fields of :class:`agents.train.Args`, as
``ev-srm-train`` takes them) with the hyperparameters of the trial sampled from :data:`SPACE`
over the file's; it asks for one CPU, runs one torch and one numba thread, writes no
TensorBoard logs and reports its validation score (the validation split, as every training
does; lower is better) after each validation, which ASHA compares across trials at equal steps.
The best classical controller per validation scenario is computed once, here, and shared.

Without ``--address`` the command starts a local Ray on 127.0.0.1 with ``--cpus`` CPUs and
stops it at the end; with one it joins that cluster (``auto``: the one this node is part of;
the nodes need the package installed, or ``--ship-code``). Before the trials, every node
compiles the kernels once (:func:`agents.distributed.warm_nodes`). Writes, under ``--out``
(``results/tune``): ``trials.csv`` and ``trials.md`` (each trial's hyperparameters, best score
and steps, the best first), ``tune.png`` (each trial's score against steps) and ``runs/`` (each
trial's run folder, named by its trial id); Ray's own records go to ``--storage`` (the out
folder's ``ray/`` by default; on a cluster, a folder every node shares).
"""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path
from typing import Any

from agents.commands.common import add_quiet, kwargs_arg, make_parser, one_line

SPACE: dict[str, tuple[str, Any]] = {
    "learning_rate": ("loguniform", (1e-4, 1e-3)),
    "gamma": ("uniform", (0.95, 0.995)),
    "clip_range": ("uniform", (0.1, 0.3)),
    "n_epochs": ("choice", (5, 10, 20)),
}
"""The search space of PPO's hyperparameters: (kind, bounds or choices) per name."""
TRIAL_FIXED = {"tensorboard": False, "quiet": True, "progress_bar": False, "numba_threads": 1,
               "parallel": False, "threads": 1}
"""What every trial sets: a 1-CPU trial runs one torch and one numba thread, and reports
instead of logging."""


def search_space() -> dict[str, Any]:
    """:data:`SPACE` in Ray Tune's terms."""
    from ray import tune

    make = {"loguniform": lambda b: tune.loguniform(*b), "uniform": lambda b: tune.uniform(*b),
            "choice": lambda b: tune.choice(list(b))}
    return {name: make[kind](bounds) for name, (kind, bounds) in SPACE.items()}


def trial_config(base: dict[str, Any], sampled: dict[str, Any], run_id: str,
                 runs: Path) -> dict[str, Any]:
    """The :func:`agents.train.train` config of a trial: ``base`` (the ``--train`` fields) with
    the sampled hyperparameters over its own, :data:`TRIAL_FIXED`, its run folder."""
    hyperparams = dict(base.get("hyperparams") or {})
    if isinstance(hyperparams, str):
        raise ValueError("--train: hyperparams must be a JSON object here")
    hyperparams.update({k: sampled[k] for k in SPACE})
    return {**base, **TRIAL_FIXED, "hyperparams": hyperparams, "run_id": run_id,
            "out": str(runs)}


def _trial(sampled: dict[str, Any], base: dict[str, Any], runs: str,
           reference: dict[str, dict]) -> None:
    """One Ray Tune trial: :func:`agents.train.train` reporting to Tune after each validation."""
    from ray import tune

    from agents.train import train

    config = trial_config(base, sampled, tune.get_context().get_trial_id(), Path(runs))
    train(config, report=lambda m: tune.report({k: v for k, v in m.items() if k != "run"}),
          reference=reference)


def run(base: dict[str, Any], samples: int, out: Path, address: str | None = None,
        cpus: int | None = None, storage: str | None = None, seed: int = 0,
        grace: int | None = None, ship_code: bool = False) -> tuple[list[dict[str, Any]], int]:
    """Runs ``samples`` trials (:func:`_trial`) under ASHA (steps as time, the first
    validation as grace period by default) and Optuna's TPE sampler (seeded with ``seed``),
    on a local Ray (``address`` None, ``cpus`` CPUs) or the cluster at ``address``. Returns
    one row per trial, the best first (``{"trial", "score", "timesteps", "validations",
    <hyperparameters>}``), and the steps a trial runs unless stopped early."""
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.optuna import OptunaSearch

    from agents import distributed
    from agents.callbacks import best_classical
    from agents.train import check_args
    from ev_srm_env.splits import VALIDATION

    args = check_args({**base, **TRIAL_FIXED})
    if args.algo != "ppo":
        raise ValueError(f"--train: the search space is PPO's, got algo {args.algo!r}")
    from agents.train import run_settings

    _, _, timesteps, env_kwargs = run_settings(args)
    reference = best_classical(VALIDATION, env_kwargs)  # once, for every trial
    out.mkdir(parents=True, exist_ok=True)
    runs = (out / "runs").resolve()
    distributed.start(address, cpus, ship_code)
    try:
        distributed.warm_nodes()
        import optuna

        scheduler = ASHAScheduler(time_attr="timesteps", max_t=timesteps,
                                  grace_period=grace or min(args.eval_freq, timesteps),
                                  reduction_factor=2)
        search = OptunaSearch(sampler=optuna.samplers.TPESampler(seed=seed))
        trainable = tune.with_resources(tune.with_parameters(
            _trial, base=base, runs=str(runs), reference=reference), {"cpu": 1})
        tuner = tune.Tuner(
            trainable, param_space=search_space(),
            tune_config=tune.TuneConfig(metric="score", mode="min", num_samples=samples,
                                        scheduler=scheduler, search_alg=search),
            run_config=tune.RunConfig(name="ev-srm-tune", verbose=0,
                                      storage_path=str(Path(storage or out / "ray").resolve())))
        grid = tuner.fit()
    finally:
        distributed.stop()
    rows = []
    for result in (grid[n] for n in range(len(grid))):
        if result.error is not None:
            raise RuntimeError(f"a trial failed: {one_line(result.error)}")
        history, metrics, config = result.metrics_dataframe, result.metrics, result.config
        assert history is not None and metrics is not None and config is not None
        validations = [(int(t), float(s)) for t, s in zip(history["timesteps"],
                                                           history["score"], strict=True)]
        rows.append({"trial": metrics["trial_id"],
                     "score": min(s for _, s in validations),
                     "timesteps": validations[-1][0], "validations": validations,
                     **{k: config[k] for k in SPACE}})
    return sorted(rows, key=lambda r: r["score"]), timesteps


def write(rows: list[dict[str, Any]], out: Path, timesteps: int) -> None:
    """``trials.csv``, ``trials.md`` and ``tune.png`` of :func:`run`'s rows under ``out``."""
    names = ["trial", "score", "timesteps", *SPACE]
    with open(out / "trials.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for r in rows:
            w.writerow([r[k] for k in names])
    lines = ["| " + " | ".join(names) + " | stopped early |",
             "|" + "---|" * (len(names) + 1)]
    for r in rows:
        cells = [f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]) for k in names]
        early = "yes" if r["timesteps"] < timesteps else ""
        lines.append("| " + " | ".join(cells) + f" | {early} |")
    (out / "trials.md").write_text(
        "Ray Tune trials (`ev-srm-tune`): the validation score of agents.callbacks."
        "benchmark_score (lower is better), the best of each trial's validations.\n\n"
        + "\n".join(lines) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for r in rows:
        t, s = zip(*r["validations"], strict=True)
        ax.plot(t, s, "o-", lw=1, ms=3, label=f"{r['trial']} (lr {r['learning_rate']:.1e})")
    ax.set(xlabel="training steps", ylabel="validation score (lower is better)",
           title=f"Ray Tune: {len(rows)} trials, ASHA and Optuna")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "tune.png", dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = make_parser(__doc__)
    ap.add_argument("--train", default="{}", help="the trials' training arguments (the fields "
                    "of agents.train.Args) as a JSON object, e.g. '{\"timesteps\": 200000}'")
    ap.add_argument("--samples", type=int, default=8, help="trials")
    ap.add_argument("--timesteps", type=int, default=0,
                    help="each trial's steps (0: --train's, else the file's n_timesteps)")
    ap.add_argument("--eval-freq", type=int, default=0,
                    help="steps between a trial's validations (0: --train's)")
    ap.add_argument("--address", default=None,
                    help="a Ray cluster's address (e.g. auto); none: a local Ray on 127.0.0.1")
    ap.add_argument("--cpus", type=int, default=None,
                    help="CPUs of the local Ray (default: all), one per running trial")
    ap.add_argument("--storage", default=None, help="Ray Tune's storage folder (default: "
                    "<out>/ray; on a cluster a folder every node shares)")
    ap.add_argument("--seed", type=int, default=0, help="seed of Optuna's sampler")
    ap.add_argument("--ship-code", action="store_true", help="upload ev_srm_env and agents "
                    "to the workers (without __pycache__) instead of using their install")
    ap.add_argument("--out", type=Path, default=Path("results") / "tune", help="output folder")
    add_quiet(ap)
    args = ap.parse_args(argv)
    base = kwargs_arg(ap, "--train", args.train)
    base.setdefault("algo", "ppo")
    for flag, key in (("--timesteps", "timesteps"), ("--eval-freq", "eval_freq")):
        value = getattr(args, key)
        if value < 0:
            ap.error(f"{flag}: must be ≥ 0, got {value}")
        if value:
            base[key] = value
    if args.samples < 1:
        ap.error(f"--samples: must be ≥ 1, got {args.samples}")
    if args.cpus is not None and (args.cpus < 1 or args.address):
        ap.error("--cpus: ≥ 1, and for a local Ray only (a cluster has its own)")
    for key in ("run_id", "out", *TRIAL_FIXED):
        if key in base:
            ap.error(f"--train: {key!r} is set by the command for each trial")
    try:
        import optuna  # noqa: F401
        import ray  # noqa: F401
    except ImportError as err:
        ap.error(f'Ray Tune and Optuna are needed: pip install "ev-srm-env[ray]" ({err})')
    from agents.train import check_args

    try:
        check_args({**base, **TRIAL_FIXED})
    except (ValueError, TypeError) as err:
        ap.error(f"--train: {one_line(err)}")
    t0 = time.perf_counter()
    rows, timesteps = run(base, args.samples, args.out, args.address, args.cpus, args.storage,
                          args.seed, ship_code=args.ship_code)
    write(rows, args.out, timesteps)
    best = rows[0]
    print(f"{len(rows)} trials in {time.perf_counter() - t0:.0f} s; best {best['trial']}: "
          f"score {best['score']:.4g} with "
          + ", ".join(f"{k} = {best[k]:.4g}" for k in SPACE)
          + f"; wrote {args.out / 'trials.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
