"""The benchmark: the shipped agent against the strongest classical controllers, on the test
split (part of ``scripts/demo.sh``; ``ev-srm-compare`` is ``python scripts/compare_agent.py``).

    python scripts/compare_agent.py                    # the table: results/benchmark.md / .csv
    python scripts/compare_agent.py --pareto           # and the Pareto figure results/pareto.png
    python scripts/compare_agent.py --agent runs/EVSRM-v1__ppo__0/best/best_model.zip \
        --split validation --out results/candidate     # a candidate, on the validation split

Runs the paper's two controllers (``fixed``, ``lut``), the six stronger classical ones
(``lut_preview``, ``lut_2dof``, ``lut_ffp``, tuned on the validation split, ``lut_2dof_rc``,
the 2-DOF one with the torque ripple compensated, ``lut_2dof_sa``, that one detecting an
angle shift and serving through the other window, and ``lut_ffpi_sa``, feed-forward + PI with
that detection in the env's torque interface: the base of runs 17–18) and the agent
(``--agent``, the shipped one by default; repeat it to compare several) through one harness on
every episode of the split (:mod:`ev_srm_env.splits`; the test split by default, which nothing
was tuned on). Per scenario the reference is the classical controller with the least speed RMSE,
and the goal is the issue's: the agent's RMSE at most 0.75 × the reference's, at no more copper
loss, and no fault. Writes ``benchmark.md`` / ``.csv`` (the goal check), ``agent_metrics.md`` /
``.csv`` (every metric of every controller) and ``agent.png`` (speed traces); with ``--pareto``
also ``pareto.png``, ``pareto.csv`` and ``pareto.md`` (the agent against the best classical
setting at no more copper, :func:`pareto_rows`): speed RMSE against copper loss per scenario for the
classical controllers over their preview weight (``lut_preview``) and speed-loop bandwidth
(``lut_2dof``, ``lut_ffp``, ``lut_2dof_rc``), ``lut_2dof_sa`` and ``lut_ffpi_sa`` over their
PI's damping ζ (at their tuned ω_n), the paper's two controllers, the agents, and the first
agent's front: the same network at 0.2–0.8 of its correction range (:data:`AGENT_SHARES`).
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np

from agents.baselines import CLASSICAL, TUNED, make_baseline
from agents.commands.common import add_quiet, make_parser, policy_arg, progress
from agents.evaluate import evaluate_many, evaluate_split, make_env, split_episodes, write_table
from ev_srm_env.splits import SPLITS

LABELS = {"fixed": "normal controller (paper)", "lut": "proposed controller, LUT (paper)",
          "lut_preview": "LUT with preview", "lut_2dof": "LUT with feed-forward (2-DOF)",
          "lut_ffp": "feed-forward + P, torque interface",
          "lut_2dof_rc": "2-DOF with ripple compensation",
          "lut_2dof_sa": "2-DOF, ripple compensation, shift-adaptive",
          "lut_ffpi_sa": "feed-forward + PI, shift-adaptive, torque interface"}
GOAL_RMSE = 0.75
"""The goal: the agent's speed RMSE at most this fraction of the best classical controller's."""
PARETO = {"lut_preview": ("preview", (0.0, 0.1, 0.2, 0.3, 0.4)),
          "lut_2dof": ("omega_n", (10.0, 15.0, 25.0, 40.0, 60.0)),
          "lut_ffp": ("omega_n", (15.0, 25.0, 40.0, 60.0, 100.0)),
          "lut_2dof_rc": ("omega_n", (10.0, 15.0, 25.0, 40.0, 60.0)),
          "lut_2dof_sa": ("zeta", (1.0, 2.4, 4.0, 6.0, 8.0)),
          "lut_ffpi_sa": ("zeta", (1.0, 2.4, 4.0, 6.0))}
"""The settings the Pareto figure sweeps (the others at their tuned values)."""
FRONT = "agent front"
"""The label of the agent's points at the shares of :data:`AGENT_SHARES`."""
AGENT_SHARES = (0.2, 0.4, 0.6, 0.8)
"""The shares of its correction range (``torque_correction``) that the Pareto figure also runs
the agent at: its own front (a correction range of s·0.5 N·m is the shipped network's
correction times s), beside its point at the full range."""


def goal_rows(results: dict, agent: str) -> list[dict]:
    """Per scenario: the best classical controller and the agent's figures against it."""
    rows = []
    for scenario in results[CLASSICAL[0]]:
        best = min(CLASSICAL, key=lambda n: results[n][scenario][0]["rmse"])
        b, a = results[best][scenario][0], results[agent][scenario][0]
        meets = (a["rmse"] <= GOAL_RMSE * b["rmse"] and a["e_cu"] <= b["e_cu"]
                 and not a["faults"])
        rows.append({"scenario": scenario, "best_classical": best, "classical_rmse": b["rmse"],
                     "classical_e_cu": b["e_cu"], "classical_faults": b["faults"],
                     "agent_rmse": a["rmse"], "agent_e_cu": a["e_cu"],
                     "agent_faults": a["faults"], "rmse_ratio": a["rmse"] / b["rmse"],
                     "copper_ratio": a["e_cu"] / b["e_cu"],
                     "agent_sign_changes": a["sign_changes"],
                     "classical_sign_changes": b["sign_changes"], "episodes": a["seeds"],
                     "goal": "meets" if meets else "misses"})
    return rows


def write_goal_table(rows: list[dict], md: Path, csv_path: Path, split: str,
                     agent: str) -> str:
    head = ("| scenario | best classical | its RMSE (m/s) | its copper (J) | agent RMSE (m/s) "
            "| agent copper (J) | RMSE ratio | copper ratio | faults (agent / classical) "
            "| motoring↔braking switches (agent / classical, % of periods) | goal |")
    lines = [f"Split `{split}`, agent `{agent}`; goal: RMSE ≤ {GOAL_RMSE} × the best classical "
             f"controller's, copper loss ≤ its, no fault (`python scripts/compare_agent.py`).",
             "", head, "|" + "---|" * 11]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['best_classical']} | {r['classical_rmse']:.4f} | "
            f"{r['classical_e_cu']:.1f} | {r['agent_rmse']:.4f} | {r['agent_e_cu']:.1f} | "
            f"{r['rmse_ratio']:.2f} | {r['copper_ratio']:.2f} | {r['agent_faults']} / "
            f"{r['classical_faults']} of {r['episodes']} | {r['agent_sign_changes']:.1f} / "
            f"{r['classical_sign_changes']:.1f} | {r['goal']} |")
    text = "\n".join(lines) + "\n"
    md.write_text(text)
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return text


def pareto(split, fixed_points: dict[str, dict], out: Path, quiet: bool = False,
           agent_front: dict[str, dict] | None = None) -> None:
    """The Pareto figure: speed RMSE against copper loss per scenario of ``split``: the swept
    controllers of :data:`PARETO`, ``fixed_points`` (``{label: evaluate_split result}``: the
    controllers without a swept setting, and the agents) and ``agent_front`` (``{setting:
    evaluate_split result}``: the agent at other settings, :data:`AGENT_SHARES`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = make_env("lut")
    points = []  # (controller, setting, scenario, rmse, e_cu, faults)
    bar = progress(sum(len(v) for _, v in PARETO.values()) * split_episodes(split), "pareto",
                   quiet)
    for name, (key, values) in PARETO.items():
        for value in values:
            bar.set_description(f"pareto: {name} {key} = {value}")
            res = evaluate_split(make_baseline(name, env, **{key: value}), split, progress=bar)
            points += [(name, f"{key}={value:g}", s, m["rmse"], m["e_cu"], m["faults"])
                       for s, (m, _) in res.items()]
    for label, res in fixed_points.items():
        points += [(label, "", s, m["rmse"], m["e_cu"], m["faults"]) for s, (m, _) in res.items()]
    for setting, res in (agent_front or {}).items():
        points += [(FRONT, setting, s, m["rmse"], m["e_cu"], m["faults"])
                   for s, (m, _) in res.items()]
    bar.close()
    with open(out / "pareto.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["controller", "setting", "scenario", "rmse", "e_cu", "faults"])
        w.writerows(points)
    write_pareto_table(points, out / "pareto.md", split.name)
    scenarios = [s for s, _, _ in split.jobs()]
    fig, axes = plt.subplots(2, (len(scenarios) + 1) // 2, figsize=(4 * ((len(scenarios) + 1)
                                                                         // 2), 7))
    for ax, scenario in zip(axes.ravel(), scenarios, strict=False):
        for name, style in (("lut_preview", "o-"), ("lut_2dof", "s-"), ("lut_ffp", "D-"),
                            ("lut_2dof_rc", "v-"), ("lut_2dof_sa", "P-"),
                            ("lut_ffpi_sa", "X-")):
            pts = [p for p in points if p[0] == name and p[2] == scenario]
            ax.plot([p[4] for p in pts], [p[3] for p in pts], style, ms=4, lw=1,
                    label=f"{name} ({PARETO[name][0]})")
        pts = [p for p in points if p[0] == FRONT and p[2] == scenario]
        if pts:
            ax.plot([p[4] for p in pts], [p[3] for p in pts], "r.--", ms=6, lw=1,
                    label=f"{FRONT} (correction range)")
        marks = {"fixed": ("bv", 7), "lut": ("k^", 7)}
        for p in points:
            if p[2] == scenario and p[0] not in PARETO and p[0] != FRONT:
                style, size = marks.get(p[0], ("r*", 10))
                ax.plot(p[4], p[3], style, ms=size, label=p[0])
        ax.set(title=scenario, xlabel="copper loss (J)", ylabel="speed RMSE (m/s)")
        ax.grid(alpha=0.3)
    axes.ravel()[0].legend(fontsize=7)
    for ax in axes.ravel()[len(scenarios):]:
        ax.axis("off")
    fig.suptitle(f"Speed RMSE against copper loss, {split.name} split "
                 "(python scripts/compare_agent.py --pareto)")
    fig.tight_layout()
    fig.savefig(out / "pareto.png", dpi=80)
    plt.close(fig)


def pareto_rows(points, agent: str = "agent", setting: str = "") -> list[dict]:
    """Per scenario of ``points`` (the rows of ``pareto.csv``: controller, setting, scenario,
    rmse in m/s, e_cu in J, faults): the point of ``agent`` at ``setting`` and the classical
    setting of least RMSE among those that spend no more copper than it and fault no more often
    (None if none does): the comparison at equal copper that the Pareto figure shows."""
    classical = set(CLASSICAL)
    rows = []
    for scenario in dict.fromkeys(p[2] for p in points):
        mine = [p for p in points if p[0] == agent and p[1] == setting and p[2] == scenario]
        if not mine:
            raise ValueError(f"no point of {agent!r} {setting!r} for {scenario!r}")
        a = mine[0]
        within = [p for p in points if p[0] in classical and p[2] == scenario
                  and p[4] <= a[4] and p[5] <= a[5]]
        best = min(within, key=lambda p: p[3]) if within else None
        rows.append({"scenario": scenario, "setting": setting, "agent_rmse": a[3],
                     "agent_e_cu": a[4],
                     "classical": None if best is None else f"{best[0]} {best[1]}".strip(),
                     "classical_rmse": None if best is None else best[3],
                     "classical_e_cu": None if best is None else best[4],
                     "ratio": None if best is None else a[3] / best[3]})
    return rows


def write_pareto_table(points, md: Path, split: str, agent: str = "agent") -> None:
    """``pareto.md``: :func:`pareto_rows` as a table, of ``agent`` and of each setting of its
    front (:data:`FRONT`'s points, if any)."""
    lines = [f"Split `{split}`: the agent against the best classical setting of the Pareto "
             f"sweep that spends no more copper and faults no more often "
             f"(`python scripts/compare_agent.py --pareto`). The setting is picked on this "
             f"split, so the comparison can only favour the classical side: a report, not a "
             f"choice. The agent's front (its correction range scaled, `{FRONT}`) is a report "
             f"too: the shipped range was not chosen here.", "",
             "| scenario | agent | agent RMSE (m/s) | agent copper (J) | best classical at ≤ that "
             "copper | its RMSE (m/s) | its copper (J) | RMSE ratio |",
             "|---|---|---|---|---|---|---|---|"]
    runs = [(agent, "")] + [(FRONT, setting) for setting in dict.fromkeys(
        p[1] for p in points if p[0] == FRONT)]
    for name, setting in runs:
        for r in pareto_rows(points, name, setting):
            head = f"| {r['scenario']} | {setting or 'shipped'} | {r['agent_rmse']:.5f} | " \
                   f"{r['agent_e_cu']:.1f} | "
            if r["classical"] is None:
                lines.append(head + "none spends as little | – | – | – |")
            else:
                lines.append(head + f"{r['classical']} | {r['classical_rmse']:.5f} | "
                             f"{r['classical_e_cu']:.1f} | {r['ratio']:.2f} |")
    md.write_text("\n".join(lines) + "\n")


def build_parser() -> argparse.ArgumentParser:
    ap = make_parser(__doc__)
    ap.add_argument("--out", type=Path, default=argparse.SUPPRESS,
                    help="output folder (default: results/ for the test split, whose record "
                         "the README shows; results/<split>/ for another)")
    ap.add_argument("--split", default="test", choices=sorted(set(SPLITS) - {"train"}),
                    help="the split to evaluate on")
    ap.add_argument("--agent", action="append", default=None,
                    help="a saved model: a model file or a run folder of train.py or rl-zoo3 "
                         "(agents.evaluate.find_model; repeatable; default: the shipped agent, "
                         "'agent'); the goal table is the first's")
    ap.add_argument("--pareto", action="store_true", help="also sweep the classical "
                    "controllers' settings and draw the Pareto figure (a few minutes)")
    ap.add_argument("--executor", default="local", help="where the evaluations run: local, "
                    "ray (a local Ray on 127.0.0.1) or ray:ADDRESS (a cluster; "
                    "agents.distributed); the Pareto sweep runs here")
    add_quiet(ap)
    return ap


def _ticked(result, bar, episodes: int):
    """``result``, after telling ``bar`` of ``episodes`` more."""
    bar.update(episodes)
    return result


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    from agents.distributed import executor, parse_executor

    try:
        parse_executor(args.executor)
    except ValueError as err:
        ap.error(f"--executor: {err}")
    agents = [(spec, policy_arg(ap, "--agent", spec)) for spec in args.agent or ["agent"]]
    for spec, policy in agents:
        if isinstance(policy, str):
            ap.error(f"--agent: {spec!r} is a baseline, not a saved model")
    split = SPLITS[args.split]
    if getattr(args, "out", None) is None:  # no --out (its default is the split's folder)
        args.out = Path("results") if split.name == "test" else Path("results") / split.name
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    specs: dict[str, str] = {name: name for name in CLASSICAL}
    labels = {}
    for n, (_, policy) in enumerate(agents):
        path = policy.files.model
        label = "agent" if n == 0 else f"agent {n + 1} ({path.parent.name})"
        print(f"{label}: {policy.source}", flush=True)
        specs[label], labels[label] = str(path), path  # each job loads its own copy
    jobs = [(spec, scenario, seeds, kwargs) for spec in specs.values()
            for scenario, seeds, kwargs in split.jobs()]
    front = _front_settings(agents[0][1]) if args.pareto else {}
    jobs += [(str(labels["agent"]), scenario, seeds, {**kwargs, **change})
             for change in front.values() for scenario, seeds, kwargs in split.jobs()]
    bar = progress((len(specs) + len(front)) * split_episodes(split), f"{split.name} split",
                   args.quiet)
    with executor(args.executor) as mapper:
        def mapped(fn, items):
            """The executor's map, with the bar told of each job's episodes."""
            items = list(items)
            if mapper is not map:
                done = mapper(fn, items)
                bar.update(sum(len(job[2]) for job in items))
                return done
            return [_ticked(fn(job), bar, len(job[2])) for job in items]

        done = iter(evaluate_many(jobs, map=mapped))
    bar.close()
    results = {label: {scenario: next(done) for scenario, _, _ in split.jobs()}
               for label in specs}
    front_results = {setting: {scenario: next(done) for scenario, _, _ in split.jobs()}
                     for setting in front}
    rows = [(LABELS.get(name, name), scenario, res[scenario][0])
            for name, res in results.items() for scenario in res]
    write_table(rows, args.out / "agent_metrics.md", args.out / "agent_metrics.csv")
    agent_path = agents[0][1].files.model.resolve()
    shown = (agent_path.relative_to(Path.cwd()) if agent_path.is_relative_to(Path.cwd())
             else agent_path)
    goal = goal_rows(results, "agent")
    print(write_goal_table(goal, args.out / "benchmark.md", args.out / "benchmark.csv",
                           split.name, str(shown)))
    print(f"tuned classical settings: {json.dumps(TUNED)}")
    _traces(results, split, args.out)
    if args.pareto:
        pareto(split, {name: results[name] for name in ("fixed", "lut", *labels)},
               args.out, args.quiet, front_results)
    met = sum(r["goal"] == "meets" for r in goal)
    print(f"goal met on {met} of {len(goal)} scenarios; in {time.perf_counter() - t0:.0f} s")
    return 0


def _front_settings(policy) -> dict[str, dict]:
    """The agent's front (:data:`AGENT_SHARES` of its ``torque_correction``):
    ``{setting: env arguments}``; none for an agent without a correction range."""
    full = policy.env_kwargs.get("torque_correction")
    if full is None:
        print("the agent has no correction range (torque_correction): no front", flush=True)
        return {}
    return {f"torque_correction={share * full:g}": {"torque_correction": share * full}
            for share in AGENT_SHARES}


def _traces(results: dict, split, out: Path) -> None:
    """Speed against reference, first seed, on up to three scenarios of the split."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = [s for s, _, _ in split.jobs()][:3] if split.name != "test" else [
        "us06", "paper_braking", "random"]
    fig, axes = plt.subplots(len(scenarios), 1, figsize=(9, 3 * len(scenarios)))
    for ax, scenario in zip(np.atleast_1d(axes), scenarios, strict=True):
        for name in ("lut", "lut_2dof", "agent"):
            rec = results[name][scenario][1][0]
            ax.plot(rec["time"], rec["v"], lw=1, label=LABELS.get(name, name))
        ax.plot(rec["time"], rec["v_ref"], "k--", lw=1, label="reference")
        ax.set(title=f"{scenario}, first seed", xlabel="time (s)", ylabel="speed (m/s)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "agent.png", dpi=80)
    plt.close(fig)
