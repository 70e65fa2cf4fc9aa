"""Ship a trained run's best model (``scripts/train.py``'s or ``scripts/distill.py``'s) as the
project's agent (``agents/trained/EVSRM-v1``).

    python scripts/ship_agent.py runs/EVSRM-v1__ppo__0

Copies ``best/best_model.zip`` with its ``vecnormalize.pkl``, ``env_kwargs.json`` and, for a
residual agent, ``residual.json``, and writes ``training.json`` (with ``lagrangian.json``, the
copper multiplier's history, and ``validation.jsonl``, every validation of the run): the
algorithm, the steps and wall time of the training, the step of the best validation (the model
selection's, on the validation split), the domain randomisation and the command that trained it.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np

from agents.evaluate import SHIPPED_AGENT
from agents.residual import FILE_NAME, Residual
from agents.train import Args, command_line


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path,
                    help="a run folder of scripts/train.py or scripts/distill.py")
    ap.add_argument("--out", type=Path, default=SHIPPED_AGENT.parent,
                    help="the shipped agent's folder (in the package)")
    args = ap.parse_args(argv)
    needed = [args.run / n for n in ("args.json", "final/timing.json", "eval/evaluations.npz",
                                     "best/best_model.zip", "best/env_kwargs.json")]
    missing = [str(p) for p in needed if not p.is_file()]
    if missing:  # checked before anything is copied: the shipped agent stays whole
        ap.error(f"run: {args.run} lacks {', '.join(missing)}")
    saved = json.loads((args.run / "args.json").read_text())
    timing = json.loads((args.run / "final" / "timing.json").read_text())
    evals = np.load(args.run / "eval" / "evaluations.npz")
    best = int(np.argmax(evals["results"].mean(axis=1)))
    if "command" in saved:
        command = saved["command"]
    else:  # runs made before train.py recorded its command
        command = command_line(Args(**saved["args"]))
    args.out.mkdir(parents=True, exist_ok=True)
    shutil.copy(args.run / "best" / "best_model.zip", args.out / "model.zip")
    shutil.copy(args.run / "best" / "env_kwargs.json", args.out / "env_kwargs.json")
    if (args.run / "best" / "vecnormalize.pkl").is_file():
        shutil.copy(args.run / "best" / "vecnormalize.pkl", args.out / "vecnormalize.pkl")
    else:  # a run without normalisation: no stale statistics may stay beside the model
        (args.out / "vecnormalize.pkl").unlink(missing_ok=True)
    for name, source in (("lagrangian.json", "final/lagrangian.json"),
                         ("validation.jsonl", "eval/validation.jsonl")):  # the run's record
        if (args.run / source).is_file():
            shutil.copy(args.run / source, args.out / name)
        else:  # e.g. a distilled run has no multiplier: no stale record may stay
            (args.out / name).unlink(missing_ok=True)
    residual = Residual.load(args.run / "best")
    if residual is not None:
        residual.save(args.out)
    else:  # a plain agent replacing a residual one
        (args.out / FILE_NAME).unlink(missing_ok=True)
    training = {"algo": saved["args"]["algo"], "timesteps": timing["timesteps"],
                "random_drive": saved["args"].get("random_drive", 0.0),
                "minutes": round(timing["seconds"] / 60, 1),
                "best_at_step": int(evals["timesteps"][best]),
                "best_validation_score": -float(evals["results"][best].mean()),
                "env_id": "EVSRM-v1",
                "randomize": [r for r in saved["args"]["randomize"].split(",") if r],
                "n_envs": saved["n_envs"], "hyperparams": saved["hyperparams"],
                "command": command,
                "machine": "2 CPU cores, one torch thread, no GPU"}
    if "method" in saved:  # e.g. scripts/distill.py's: how a model not trained by RL was made
        training["method"] = saved["method"]
    (args.out / "training.json").write_text(json.dumps(training, indent=2) + "\n")
    print(json.dumps(training, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
