"""Scaling of a design sweep on Ray: the same sweep on a local Ray of 1 and of 2 worker CPUs,
in wall and CPU time, beside the serial path, and what that means for a cluster.

    python scripts/scaling.py                  # 4 designs; results/scaling.md, scaling.png
    python scripts/scaling.py --designs 8 --nodes 100 --cpus-per-node 16

Each task builds one design's control tables (:func:`ev_srm_env.steady_state.
build_control_tables_many` through :func:`agents.distributed.ray_map`) on the shipped tables'
grid (:data:`GRID`: a few seconds per design), and returns its CPU time beside the tables. The
designs are the preset ``paper_1hp_8_6`` with the phase resistance scaled from 1.0 to 1.5. For each
CPU count the run starts a fresh local Ray on 127.0.0.1, warms its node
(:func:`agents.distributed.warm_nodes`), times a first round of one task per CPU on the fresh
workers (the task and the workers' start: their imports, the kernels loaded from the cache),
then the whole sweep on the started workers, and stops Ray; the tables must equal the serial
ones. From the measured seconds per task and bytes per task (the pickled job and result, what
Ray moves) it works out, on paper, the tasks per second and the bandwidth of ``--nodes`` nodes
of ``--cpus-per-node`` CPUs.
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

GRID: dict[str, tuple[float, ...]] = {}
"""The sweep grid of each task: build_control_tables' own (the shipped tables' grid)."""


def timed_build(job):
    """One design's tables and the CPU seconds of the process that built them."""
    from ev_srm_env.steady_state import _build_one

    c0 = time.process_time()
    tables = _build_one(job)
    return tables, time.process_time() - c0


def same(a, b) -> bool:
    """Every array of two ControlTables equal."""
    parts = [(x, y) for x, y in zip(a, b, strict=True)]
    ok = all(np.array_equal(np.asarray(u), np.asarray(v)) for x, y in parts
             if not isinstance(x, np.ndarray) for u, v in zip(x, y, strict=True))
    return ok and np.array_equal(a.fingerprint, b.fingerprint)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--designs", type=int, default=4, help="designs in the sweep (≥ 2)")
    ap.add_argument("--nodes", type=int, default=100, help="cluster nodes, on paper")
    ap.add_argument("--cpus-per-node", type=int, default=16, help="CPUs per node, on paper")
    ap.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    args = ap.parse_args(argv)
    if args.designs < 2 or args.nodes < 1 or args.cpus_per_node < 1:
        ap.error("--designs ≥ 2, --nodes ≥ 1 and --cpus-per-node ≥ 1")
    from agents import distributed
    from ev_srm_env import warmup
    from ev_srm_env.params import paper_1hp_8_6

    base = paper_1hp_8_6()
    designs = [base._replace(motor=base.motor._replace(r_s=base.motor.r_s * f))
               for f in np.linspace(1.0, 1.5, args.designs)]
    jobs = [(p.check(), dict(GRID)) for p in designs]
    warmup()
    t0, c0 = time.perf_counter(), time.process_time()
    serial = [timed_build(j) for j in jobs]
    rows: list[dict[str, Any]] = [{"cpus": "serial", "wall": time.perf_counter() - t0,
                                   "cpu": time.process_time() - c0, "start": 0.0}]
    for cpus in (1, 2):
        distributed.start(num_cpus=cpus)
        try:
            distributed.warm_nodes()
            t0 = time.perf_counter()
            distributed.ray_map(timed_build, jobs[:cpus])  # the workers' start
            start = time.perf_counter() - t0
            t0 = time.perf_counter()
            got = distributed.ray_map(timed_build, jobs)
            wall = time.perf_counter() - t0
        finally:
            distributed.stop()
        if not all(same(g, s) for (g, _), (s, _) in zip(got, serial, strict=True)):
            raise SystemExit(f"the tables of {cpus} Ray CPUs differ from the serial ones")
        rows.append({"cpus": cpus, "wall": wall, "cpu": sum(c for _, c in got), "start": start})
    task_s = float(np.mean([c for _, c in serial]))
    job_bytes = float(np.mean([len(pickle.dumps(j)) for j in jobs]))
    result_bytes = float(np.mean([len(pickle.dumps(t)) for t, _ in serial]))
    cluster = args.nodes * args.cpus_per_node
    rate = cluster / task_s
    lines = [f"Design sweep of {args.designs} designs on a local Ray (`python scripts/scaling.py"
             f"{' ' + ' '.join(argv) if argv else ''}`; one machine of 2 cores, tasks of one "
             "CPU each, the node warmed first):", "",
             "| run | wall time (s) | CPU time of the tasks (s) | speed-up over 1 CPU (wall) "
             "| first round, one task per fresh worker (s) |", "|---|---|---|---|---|"]
    one = rows[1]["wall"]
    for r in rows:
        name = "serial, this process" if r["cpus"] == "serial" else f"Ray, {r['cpus']} CPU"
        lines.append(f"| {name} | {r['wall']:.2f} | {r['cpu']:.2f} | {one / r['wall']:.2f} "
                     f"| {r['start']:.2f} |")
    lines += ["", f"Per task: {task_s:.2f} s of CPU, {job_bytes / 1e3:.1f} kB sent and "
              f"{result_bytes / 1e3:.1f} kB returned. On paper, {args.nodes} nodes of "
              f"{args.cpus_per_node} CPUs ({cluster} tasks at a time) finish {rate:.0f} tasks/s "
              f"and move {rate * (job_bytes + result_bytes) / 1e6:.1f} MB/s through the driver "
              f"(Ray's own scheduling cost, about a millisecond per task, is "
              f"{'negligible' if task_s > 0.1 else 'not negligible'} beside {task_s:.2f} s)."]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "scaling.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    names = ["serial" if r["cpus"] == "serial" else f"Ray, {r['cpus']} CPU" for r in rows]
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [r["wall"] for r in rows], 0.4, label="wall time")
    ax.bar(x + 0.2, [r["cpu"] for r in rows], 0.4, label="CPU time of the tasks")
    ax.set(xticks=x, xticklabels=names, ylabel="seconds",
           title=f"{args.designs}-design sweep (python scripts/scaling.py)")
    ax.set_ylim(0, 1.35 * max(max(r["wall"], r["cpu"]) for r in rows))  # room for the legend
    ax.legend(loc="upper left", ncols=2)
    fig.tight_layout()
    fig.savefig(args.out / "scaling.png", dpi=90)
    plt.close(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main())
