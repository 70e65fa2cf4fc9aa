"""The benchmark's splits: what trains, what selects, what is reported. Written down once.

* :data:`TRAIN`: the ``random`` scenario with all five randomisations (grade, extra load,
  angle shift, mass, wind), from seeds below :data:`TRAIN_SEED_LIMIT`. ``scripts/train.py``
  refuses a seed whose sub-env seeds reach past it. A run may train on less of it (``--randomize``
  a subset or none, ``--random-drive`` for the profiles' make-up), recorded with the model
  (``training.json``); the shipped agent trained on regulation-like drives with no
  randomisation.
* :data:`VALIDATION`: ``paper_cycle``, ``ece15`` and ``eudc``, and a block of random profiles
  (seeds 20 000 …, all five randomisations). Everything chosen (the training's model
  selection, checkpoints, reward weights and budgets, hyperparameters, the classical
  controllers' gains and previews) is chosen on it.
* :data:`TEST`: ``udds``, ``hwfet``, ``us06``, ``wltc3b``, ``nedc``, ``paper_braking``, and
  another block of random profiles (seeds 30 000 …, all five randomisations). Reported, never
  tuned on.

A named scenario is one profile; its seeds set the initial rotor angle only. A random profile is
drawn by the env's first reset with its seed (``env.reset(seed=s)``); the training envs start
from seeds below :data:`TRAIN_SEED_LIMIT` and draw their later episodes from the continued
streams, so their profiles never coincide with the blocks'. ``nedc`` contains ECE-15 four times
and EUDC once, both validation cycles: as a test cycle it measures the long (21 s scaled)
combination, not unseen shapes; the US and WLTC cycles are the unseen ones.
"""

from __future__ import annotations

from dataclasses import dataclass

from .reference import DISTURBANCES

TRAIN_SEED_LIMIT = 10_000
"""Training env seeds (seed + sub-env index) stay below this."""


@dataclass(frozen=True)
class Split:
    """Named scenarios (each for ``scenario_seeds``) and random profiles (``random_seeds``,
    with ``randomize``)."""

    name: str
    scenarios: tuple[str, ...]
    scenario_seeds: tuple[int, ...]
    random_seeds: tuple[int, ...]
    randomize: tuple[str, ...] = DISTURBANCES

    def jobs(self) -> list[tuple[str, tuple[int, ...], dict]]:
        """``(scenario, seeds, env_kwargs)`` per scenario, the random profiles last, as
        :func:`agents.evaluate.evaluate` takes them."""
        jobs: list[tuple[str, tuple[int, ...], dict]] = [
            (s, self.scenario_seeds, {}) for s in self.scenarios]
        if self.random_seeds:
            jobs.append(("random", self.random_seeds, {"randomize": self.randomize}))
        return jobs

    def episodes(self) -> list[tuple[str, int, dict]]:
        """Every episode of the split: ``(scenario, seed, env_kwargs)``."""
        return [(s, seed, kw) for s, seeds, kw in self.jobs() for seed in seeds]


TRAIN = Split("train", (), (), tuple(range(TRAIN_SEED_LIMIT)))
VALIDATION = Split("validation", ("paper_cycle", "ece15", "eudc"), (0, 1, 2),
                   tuple(range(20_000, 20_008)))
TEST = Split("test", ("udds", "hwfet", "us06", "wltc3b", "nedc", "paper_braking"), (0, 1, 2),
             tuple(range(30_000, 30_020)))
SPLITS = {s.name: s for s in (TRAIN, VALIDATION, TEST)}


def get_split(name: str) -> Split:
    """The split called ``name`` (``train``, ``validation`` or ``test``)."""
    try:
        return SPLITS[name]
    except KeyError:
        raise ValueError(f"unknown split {name!r}; choose one of {sorted(SPLITS)}") from None
