"""Where the classical controllers' error on the cycles comes from: an iterative-learning oracle
(:mod:`agents.headroom`) on the validation cycles; and with ``--bound`` the least RMSE any
controller could reach with the env's actions (:mod:`agents.bound`) on the validation and test
splits.

    python scripts/headroom.py                       # results/headroom.md
    python scripts/headroom.py --iterations 8 --scenarios ece15
    python scripts/headroom.py --bound               # results/bound.md (about 6 minutes)
    python scripts/headroom.py --serve               # results/serve.md (about 15 minutes)
    python scripts/headroom.py --braking             # results/braking.md (seconds)

For each scenario: the tuned 2-DOF controller's speed RMSE and copper loss (seed 0), the best of
``--iterations`` learning runs (its RMSE and copper as ratios of the controller's), and the
sequence learned for seed 0 replayed on seeds 1 and 2 (other initial rotor angles) beside the
controller alone there. The oracle runs on validation scenarios only. The bound chooses
nothing: it reads the test split's best classical controller and the agent from
``results/benchmark.csv`` (``python scripts/compare_agent.py``) to put them beside it. With
``--serve`` the best classical controller ``lut_2dof_sa``, the shipped agent and the
iterative-learning oracle around ``lut_2dof_sa`` run on the validation cycles (seed 0) with
each period re-served at the angles of least copper (:mod:`agents.period_serve`). With
``--braking`` the steady-state copper of the braking serve's fixed window against the best
mirrored window over θ_on (:func:`ev_srm_env.steady_state.braking_sweep`).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

from ev_srm_env.splits import VALIDATION


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", nargs="+", default=list(VALIDATION.scenarios),
                    help="validation scenarios (default: all three)")
    ap.add_argument("--iterations", type=int, default=None,
                    help="learning runs per scenario (default 15; with --serve 4)")
    ap.add_argument("--gain", type=float, default=0.3, help="learning gain g in (0, 1]")
    ap.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--bound", action="store_true",
                      help="the envelope bound on the validation and test splits instead")
    mode.add_argument("--serve", action="store_true",
                      help="the per-period angle serve on the validation cycles instead")
    mode.add_argument("--braking", action="store_true",
                      help="the braking window's steady-state copper over θ_on instead")
    ap.add_argument("--margin", type=float, default=0.25,
                    help="with --bound: the second column's envelope widened by this share")
    ap.add_argument("--tolerances", type=float, nargs="+", default=[0.002, 0.01],
                    help="with --serve: the tail tolerances (N·m) the controllers run; the "
                         "oracle runs the last")
    ap.add_argument("--processes", type=int, default=2, help="with --serve: worker processes")
    args = ap.parse_args(argv)
    if args.braking:
        return write_braking(args.out)
    if args.bound:
        if not (math.isfinite(args.margin) and args.margin >= 0):
            ap.error(f"--margin must be a share ≥ 0, got {args.margin}")
        return write_bound(args.out, args.margin)
    unknown = [s for s in args.scenarios if s not in VALIDATION.scenarios]
    if unknown:
        ap.error(f"--scenarios takes validation scenarios {list(VALIDATION.scenarios)}, got "
                 f"{unknown}")
    if args.iterations is None:
        args.iterations = 4 if args.serve else 15
    if args.iterations < 1 or not 0.0 < args.gain <= 1.0:
        ap.error("--iterations must be ≥ 1 and --gain in (0, 1]")
    if args.serve:
        bad = [t for t in args.tolerances if not (math.isfinite(t) and t >= 0)]
        if bad:
            ap.error(f"--tolerances must be ≥ 0 N·m, got {bad}")
        if args.processes < 1:
            ap.error(f"--processes must be ≥ 1, got {args.processes}")
        return write_serve(args.out, args.scenarios, args.tolerances, args.iterations,
                           args.gain, args.processes)
    from agents.evaluate import make_env
    from agents.headroom import learn_sequence, replay
    from ev_srm_env.kernels.layout import X_THETA

    env = make_env("lut_2dof", args.scenarios[0])
    plant = env.unwrapped.plant  # type: ignore[attr-defined]
    stroke = plant.params.motor.stroke
    phases = []
    for seed in (0, 1, 2):  # the initial rotor angle's place within a stroke (deg)
        env.reset(seed=seed)
        phases.append(math.degrees(plant.state[X_THETA] % stroke))
    env.close()

    rows = []
    start = time.perf_counter()
    for sc in args.scenarios:
        out = learn_sequence(sc, 0, args.iterations, args.gain)
        h0, hb = out["history"][0], out["history"][out["best"]]
        others = []
        for seed in (1, 2):
            alone = replay(sc, seed, out["sequence"] * 0.0)
            moved = replay(sc, seed, out["sequence"])
            others.append(f"{alone['rmse'] * 1e3:.3f} → {moved['rmse'] * 1e3:.3f}")
        rows.append((sc, h0, hb, out["best"], out["faults"][out["best"]], others))
        print(f"{sc}: {h0['rmse'] * 1e3:.3f} → {hb['rmse'] * 1e3:.3f} mm/s "
              f"(×{hb['rmse'] / h0['rmse']:.2f}, copper ×{hb['e_cu'] / h0['e_cu']:.3f}, run "
              f"{out['best']}); seeds 1, 2 with seed 0's sequence: {'; '.join(others)}",
              flush=True)
    seconds = time.perf_counter() - start
    lines = [
        "# Headroom on the validation cycles: an iterative-learning oracle",
        "",
        f"`python scripts/headroom.py --iterations {args.iterations} --gain {args.gain}` "
        f"({seconds:.0f} s). The tuned 2-DOF controller (`lut_2dof`) plus a torque sequence "
        "learned over repeated runs of the same episode (seed 0), `agents.headroom`. Speed RMSE "
        "in mm/s. The seeds start the rotor at "
        + ", ".join(f"{p:.2f}°" for p in phases)
        + f" within a {math.degrees(stroke):g}° stroke (seeds 0, 1, 2).",
        "",
        "| scenario | lut_2dof RMSE | copper (J) | oracle RMSE | RMSE ratio | copper ratio | "
        "best run | fault | seeds 1, 2: lut_2dof → with seed 0's sequence |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for sc, h0, hb, best, fault, others in rows:
        lines.append(f"| {sc} | {h0['rmse'] * 1e3:.3f} | {h0['e_cu']:.1f} | "
                     f"{hb['rmse'] * 1e3:.3f} | {hb['rmse'] / h0['rmse']:.2f} | "
                     f"{hb['e_cu'] / h0['e_cu']:.3f} | {best} | {fault or 'none'} | "
                     f"{'; '.join(others)} |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "headroom.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out / 'headroom.md'}")
    return 0


def write_bound(out: Path, margin: float) -> int:
    """``results/bound.md``: the envelope bound per scenario of the validation and test splits
    (mean over the split's seeds), beside the test split's best classical controller and agent
    of ``results/benchmark.csv`` when it is there."""
    import numpy as np

    from agents.bound import torque_envelope, tracking_bound, widen
    from agents.evaluate import make_env
    from ev_srm_env.splits import TEST

    start = time.perf_counter()
    envelope = torque_envelope()
    print(f"torque envelope: {time.perf_counter() - start:.0f} s", flush=True)
    wide = widen(envelope, margin)
    measured = {}
    bench = Path("results/benchmark.csv")
    if bench.exists():
        with bench.open(encoding="utf-8") as fh:
            measured = {row["scenario"]: row for row in csv.DictReader(fh)}
    rows = []
    for split in (VALIDATION, TEST):
        for scenario, seeds, kwargs in split.jobs():
            env = make_env(None, scenario, **kwargs)
            # a cycle's bound does not depend on the seed (the initial rotor angle): one episode
            seeds = seeds if scenario == "random" else seeds[:1]
            try:
                tight = [tracking_bound(env, envelope, seed=s)["rmse"] for s in seeds]
                loose = [tracking_bound(env, wide, seed=s)["rmse"] for s in seeds]
            finally:
                env.close()
            rows.append((split.name, scenario, float(np.mean(tight)), float(np.mean(loose)),
                         measured.get(scenario) if split is TEST else None))
            print(f"{split.name} {scenario}: {rows[-1][2] * 1e3:.3f} mm/s "
                  f"({rows[-1][3] * 1e3:.3f} widened)", flush=True)
    seconds = time.perf_counter() - start
    lines = [
        "# The least speed RMSE the drive allows: an envelope bound",
        "",
        f"`python scripts/headroom.py --bound --margin {margin:g}` ({seconds:.0f} s), "
        "`agents.bound`: the best trajectory of the rigid drivetrain driven by any torque "
        "within the steady-state envelope of the env's actions at the episode's speed and angle "
        "shift, found by dynamic programming knowing the whole episode (mean over the split's "
        "random profiles; a cycle's bound does not depend on the seed). Speed RMSE in mm/s. "
        f"'widened': every envelope torque {margin:.0%} larger in magnitude, for the "
        "envelope's error. The best classical controller and the agent are the test split's "
        "of `results/benchmark.csv` (`python scripts/compare_agent.py`).",
        "",
        "| split | scenario | bound | bound, widened | best classical | its RMSE | widened bound "
        "/ its RMSE | the goal's 0.75 × | agent RMSE |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, scenario, bound, widened, row in rows:
        if row:
            best = float(row["classical_rmse"])
            tail = (f"{row['best_classical']} | {best * 1e3:.3f} | {widened / best:.3f} | "
                    f"{0.75 * best * 1e3:.3f} | {float(row['agent_rmse']) * 1e3:.3f}")
        else:
            tail = "– | – | – | – | –"
        lines.append(f"| {name} | {scenario} | {bound * 1e3:.3f} | {widened * 1e3:.3f} | {tail} |")
    out.mkdir(parents=True, exist_ok=True)
    (out / "bound.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out / 'bound.md'}")
    return 0


def _serve_job(job: tuple) -> tuple:
    """One row group of ``results/serve.md``: ``(what, scenario, tolerance, iterations, gain)``
    → ``(what, scenario, tolerance, runs)``, each run a dict of ``rmse`` (m/s), ``e_cu`` (J),
    ``fault`` and, with a tolerance, ``reserved`` (share of the steps) and ``saved`` (J by
    window); a tolerance of None runs the table's serve. ``what`` is a controller (one
    episode, seed 0) or ``"oracle"`` (the iterative-learning runs around ``lut_2dof_sa``)."""
    what, scenario, tolerance, iterations, gain = job
    import torch

    from agents.evaluate import (
        episode_metrics,
        make_benchmark_env,
        make_env,
        make_policy,
        run_episode,
    )
    from agents.imitation import ENV_KWARGS, oracle_episode
    from agents.period_serve import PeriodServe

    torch.set_num_threads(1)
    if what == "oracle":
        env = make_benchmark_env(scenario=scenario, **ENV_KWARGS,
                                 torque_correction_standstill=False)
    elif what == "agent":
        policy = make_policy("agent", None)
        env = make_benchmark_env(scenario=scenario, **policy.env_kwargs)
    else:
        env = make_env(what, scenario)
        policy = make_policy(what, env)
    served = None if tolerance is None else PeriodServe(env, tail_tolerance=tolerance)
    if served is not None:
        env = served
    try:
        if what == "oracle":
            out = oracle_episode(env, 0, iterations, gain)
            runs = [{"rmse": r, "e_cu": e, "fault": f}
                    for r, e, f in zip(out["rmse"], out["e_cu"], out["faults"], strict=True)]
        else:
            m = episode_metrics(run_episode(env, policy, seed=0))
            runs = [{"rmse": m["rmse"], "e_cu": m["e_cu"], "fault": m["fault"]}]
        if served is not None:
            for run, log in zip(runs, served.episodes, strict=True):
                run.update(reserved=log["reserved"] / log["steps"], saved=log["saved"])
    finally:
        env.close()
    return what, scenario, tolerance, runs


def write_serve(out: Path, scenarios, tolerances, iterations: int, gain: float,
                processes: int) -> int:
    """``results/serve.md``: ``lut_2dof_sa``, the agent and the oracle with the table's serve
    and the per-period serve at each tail tolerance, as ratios of ``lut_2dof_sa``'s with the
    table's serve and with the same serve."""
    from agents.imitation import _imap, select_run

    start = time.perf_counter()
    serves = [None, *tolerances]
    jobs = [(what, sc, tol, iterations, gain) for what in ("oracle", "lut_2dof_sa", "agent")
            for sc in scenarios for tol in ([None, tolerances[-1]] if what == "oracle"
                                            else serves)]
    results = {}
    for what, sc, tol, runs in _imap(_serve_job, jobs, processes):
        results[what, sc, tol] = runs
        print(f"{what} {sc} {'table' if tol is None else f'tolerance {tol:g} N·m'}: "
              + "; ".join(f"{r['rmse'] * 1e3:.3f} mm/s {r['e_cu']:.3f} J"
                          f"{' ' + r['fault'] if r['fault'] else ''}" for r in runs), flush=True)
    seconds = time.perf_counter() - start
    tols = " ".join(f"{t:g}" for t in tolerances)
    lines = [
        "# Per-period angles: does the table's serve hold copper back?",
        "",
        f"`python scripts/headroom.py --serve --tolerances {tols} --iterations {iterations} "
        f"--gain {gain:g}` ({seconds:.0f} s), `agents.period_serve`: each period re-served at "
        "the θ_on (1° grid, θ_off kept) and i_ref of least copper that deliver the table "
        "serve's mean torque from the same plant state (within 0.1 % + 0.1 mN·m), the next "
        "period's demagnetising torque within the tolerance of the table serve's. Validation "
        "cycles, seed 0. Ratios to `lut_2dof_sa` with the table's serve, and with the same "
        "serve (the like-for-like comparison: the serve is open to any controller). The oracle "
        "is the distillation's iterative learning around `lut_2dof_sa` "
        f"(`agents.imitation.oracle_episode`, {iterations} runs, the first with no correction):"
        " its run that `select_run` picks within `lut_2dof_sa`'s copper with the same serve "
        "(else its least-copper run), and its run of least RMSE. Re-served: the share of "
        "periods whose serve changed; saved: the copper those serves saved, each over its "
        "period and the next, in the motoring / braking window.",
        "",
        "| scenario | controller | serve | RMSE (mm/s) | copper (J) | RMSE ratio | "
        "copper ratio | same serve: RMSE ratio | copper ratio | re-served | saved (J) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for sc in scenarios:
        ref = results["lut_2dof_sa", sc, None][0]
        for what in ("lut_2dof_sa", "agent", "oracle"):
            for tol in serves:
                if (what, sc, tol) not in results:
                    continue
                runs = results[what, sc, tol]
                same = results["lut_2dof_sa", sc, tol][0]
                serve = "table" if tol is None else f"per period, tail ±{tol:g} N·m"
                picks = [("", runs[0])]
                if what == "oracle":
                    picks = [("within copper", runs[select_run(runs, same["e_cu"])]),
                             ("least RMSE", min(runs, key=lambda r: r["rmse"]))]
                for label, run in picks:
                    name = f"{what} ({label})" if label else what
                    served = (f"{run['reserved']:.0%} | {run['saved']['motoring']:.3f} / "
                              f"{run['saved']['braking']:.3f}" if "reserved" in run else "– | –")
                    lines.append(
                        f"| {sc} | {name} | {serve} | {run['rmse'] * 1e3:.3f} | "
                        f"{run['e_cu']:.2f} | {run['rmse'] / ref['rmse']:.3f} | "
                        f"{run['e_cu'] / ref['e_cu']:.4f} | {run['rmse'] / same['rmse']:.3f} | "
                        f"{run['e_cu'] / same['e_cu']:.4f} | {served}"
                        f"{' (fault ' + run['fault'] + ')' if run['fault'] else ''} |")
    out.mkdir(parents=True, exist_ok=True)
    (out / "serve.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out / 'serve.md'}")
    return 0


def write_braking(out: Path) -> int:
    """``results/braking.md``: per motor speed and braking torque, the steady-state RMS current
    squared (∝ copper) of the least-current braking window over the θ_on grid, as a ratio of the
    braking serve's own window (θ_on = 1°, [35°, 59°)), and the θ_on it mirrors."""
    import numpy as np

    from ev_srm_env.params import paper_1hp_8_6
    from ev_srm_env.plant import Plant
    from ev_srm_env.steady_state import (
        BRAKE_THETA_ON_DEG,
        DEFAULT_THETA_ON_DEG,
        braking_sweep,
        braking_table,
        currents_to_limit,
    )

    start = time.perf_counter()
    plant = Plant(paper_1hp_8_6())
    speeds = (50.0, 100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0)
    torques = (0.1, 0.2, 0.3, 0.5, 0.75, 1.0)
    res = braking_sweep(plant, speeds, DEFAULT_THETA_ON_DEG,
                        currents_to_limit(plant.params.converter.i_max))
    fixed = DEFAULT_THETA_ON_DEG.index(BRAKE_THETA_ON_DEG)
    every = braking_table(res, (0.0, *torques))  # the least current over all windows
    own = braking_table(res._replace(theta_on_deg=res.theta_on_deg[fixed:fixed + 1],
                                     **{f: getattr(res, f)[:, fixed:fixed + 1]
                                        for f in ("torque", "ripple", "i_rms", "i_peak")}),
                        (0.0, *torques))
    lines = [
        "# The braking window: does the braking serve's fixed θ_on cost copper?",
        "",
        f"`python scripts/headroom.py --braking` ({time.perf_counter() - start:.0f} s), "
        "`ev_srm_env.steady_state.braking_sweep` on `paper_1hp_8_6`: steady state (one period "
        "settled, one measured) in the mirrored windows [35°, 60° − θ_on) for θ_on −15°…10°. "
        "Each cell: the RMS current squared (∝ copper) of the least-current window for that "
        "braking torque, as a ratio of the braking serve's own window (θ_on = 1°, [35°, 59°)), "
        "and the θ_on it mirrors; – where the serve's window cannot brake that hard.",
        "",
        "| motor speed (rpm) | " + " | ".join(f"{t:g} N·m" for t in torques) + " |",
        "|---|" + "---|" * len(torques),
    ]
    ratios = []
    for s, speed in enumerate(speeds):
        cells = []
        for k, torque in enumerate(torques, start=1):
            if own.torque[s, k] < torque - 1e-9:
                cells.append("–")
                continue
            ratio = (every.i_rms[s, k] / own.i_rms[s, k]) ** 2
            ratios.append(ratio)
            cells.append(f"×{ratio:.3f} ({every.theta_on_deg[s, k]:+g}°)")
        lines.append(f"| {speed:g} | " + " | ".join(cells) + " |")
    lines += ["", f"Over the {len(ratios)} cells: ×{min(ratios):.3f}–{max(ratios):.3f}, median "
              f"×{float(np.median(ratios)):.3f}."]
    out.mkdir(parents=True, exist_ok=True)
    (out / "braking.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines[-len(speeds) - 4:]))
    print(f"wrote {out / 'braking.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
