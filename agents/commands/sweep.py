"""Sweep motor designs: the control tables of each, serially or on Ray.

    ev-srm-sweep --vary motor.r_s=1,1.25,1.5                    # 3 designs, this process
    ev-srm-sweep --vary motor.r_s=1,1.5 --vary converter.v_dc=0.9,1.1 --executor ray
    ev-srm-sweep --vary motor.r_s=1,1.5 --executor ray:auto     # on a Ray cluster

(``python scripts/sweep.py`` is the same command.) Each design is the ``--preset``'s parameters
with the fields of ``--vary`` (``<part>.<field>=<factor>,…``: a part of
:class:`ev_srm_env.params.PlantParams` and one of its numeric fields) multiplied by one of their
factors; several ``--vary`` give every combination. Each design's tables are built by
:func:`ev_srm_env.steady_state.build_control_tables_many` through the executor's map
(``--executor``: ``local``, ``ray`` for a local Ray on 127.0.0.1, ``ray:ADDRESS`` for a
cluster; :mod:`agents.distributed`), equal to the serial path's. ``--grid coarse`` sweeps a
small grid (a quick look, and the tests). Writes, under ``--out`` (``results/sweep``): one
``design_<n>.npz`` per design (:func:`ev_srm_env.steady_state.save_control_tables`), and
``sweep.csv`` / ``sweep.md``: each design's factors, its peak torque and power at the current
limit (:func:`ev_srm_env.steady_state.envelope` of the proposed angles) and the least RMS
current of 1 N·m at 300 rpm.
"""

from __future__ import annotations

import csv
import itertools
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.commands.common import add_quiet, make_parser, one_line
from ev_srm_env.params import DEFAULT_PRESET, PRESETS, PlantParams, get_preset
from ev_srm_env.steady_state import (
    build_control_tables_many,
    envelope,
    save_control_tables,
)

GRIDS: dict[str, dict[str, tuple[float, ...]]] = {
    "default": {},
    "coarse": {"speed_rpm": (100.0, 300.0, 600.0), "theta_on_deg": (-10.0, -5.0, 0.0, 5.0),
               "i_ref": (2.0, 4.0, 6.0), "torque_cmd": (0.0, 0.5, 1.0, 2.0)},
}
"""``--grid``: the sweep grids (``default``: build_control_tables' own)."""
PARTS = ("motor", "converter", "drivetrain", "vehicle", "sim")


def parse_vary(text: str) -> tuple[str, str, tuple[float, ...]]:
    """``("motor", "r_s", (1.0, 1.5))`` from ``"motor.r_s=1,1.5"``; ValueError saying what is
    wrong."""
    name, sep, values = text.partition("=")
    part, dot, field = name.strip().partition(".")
    if not (sep and dot):
        raise ValueError(f"{text!r} is not <part>.<field>=<factor>,…")
    base = get_preset()
    if part not in PARTS or not hasattr(getattr(base, part), "_fields"):
        raise ValueError(f"{part!r} is no part of PlantParams; use one of {', '.join(PARTS)}")
    fields = getattr(base, part)._fields
    if field not in fields:
        raise ValueError(f"{field!r} is no field of {part}; its fields: {', '.join(fields)}")
    try:
        factors = tuple(float(v) for v in values.split(","))
    except ValueError:
        raise ValueError(f"{text!r}: the factors must be numbers") from None
    if not factors or not all(np.isfinite(f) and f > 0 for f in factors):
        raise ValueError(f"{text!r}: the factors must be finite and > 0")
    return part, field, factors


def designs(preset: str, varies: list[tuple[str, str, tuple[float, ...]]]
            ) -> list[tuple[dict[str, float], PlantParams]]:
    """Each combination of the ``varies`` factors applied to the preset: ``(factors,
    params)``, the parameters checked."""
    base = get_preset(preset)
    out = []
    for combo in itertools.product(*(factors for _, _, factors in varies)):
        params = base
        label = {}
        for (part, field, _), factor in zip(varies, combo, strict=True):
            group = getattr(params, part)
            value = getattr(group, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{part}.{field} is not a number ({value!r})")
            params = params._replace(**{part: group._replace(**{field: value * factor})})
            label[f"{part}.{field}"] = factor
        try:
            out.append((label, params.check()))
        except ValueError as err:
            raise ValueError(f"the design {label}: {one_line(err)}") from None
    return out


def summary(tables) -> dict[str, float]:
    """Peak torque (N·m) and power (W) of the proposed angles at the current limit, and the
    least RMS current (A) of the table's command nearest 1 N·m at its speed nearest 300 rpm."""
    torque, power = envelope(tables.proposed)
    lut = tables.lut
    s = int(np.argmin(np.abs(lut.speed_rpm - 300.0)))
    k = int(np.argmin(np.abs(lut.torque_cmd - 1.0)))
    return {"peak_torque": float(torque.max()), "peak_power": float(power.max()),
            "i_rms_1nm_300rpm": float(lut.i_rms[s, k])}


def main(argv=None) -> int:
    ap = make_parser(__doc__)
    ap.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                    help="the design the factors apply to")
    ap.add_argument("--vary", action="append", default=[],
                    help="<part>.<field>=<factor>,… (repeatable: every combination)")
    ap.add_argument("--grid", default="default", choices=sorted(GRIDS), help="sweep grid")
    ap.add_argument("--executor", default="local",
                    help="local, ray (a local Ray on 127.0.0.1) or ray:ADDRESS (a cluster)")
    ap.add_argument("--cpus", type=int, default=None, help="CPUs of a local Ray (default: all)")
    ap.add_argument("--out", type=Path, default=Path("results") / "sweep", help="output folder")
    add_quiet(ap)
    args = ap.parse_args(argv)
    from agents.distributed import executor, parse_executor

    try:
        kind, address = parse_executor(args.executor)
    except ValueError as err:
        ap.error(f"--executor: {err}")
    if args.cpus is not None and (args.cpus < 1 or kind != "ray" or address):
        ap.error("--cpus: ≥ 1, and for a local Ray only (--executor ray)")
    if not args.vary:
        ap.error("--vary: name at least one <part>.<field>=<factor>,…")
    try:
        varies = [parse_vary(v) for v in args.vary]
        todo = designs(args.preset, varies)
    except ValueError as err:
        ap.error(f"--vary: {one_line(err)}")
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        with executor(args.executor, num_cpus=args.cpus) as mapper:
            t1 = time.perf_counter()
            tables = build_control_tables_many([p for _, p in todo], map=mapper,
                                               **GRIDS[args.grid])
    except ValueError as err:
        ap.error(f"--executor: {one_line(err)}")
    elapsed, started = time.perf_counter() - t1, t1 - t0
    args.out.mkdir(parents=True, exist_ok=True)
    command = "python scripts/sweep.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    rows: list[dict[str, Any]] = []
    for n, ((label, _), table) in enumerate(zip(todo, tables, strict=True)):
        save_control_tables(args.out / f"design_{n}.npz", table, command=command.strip())
        rows.append({"design": n, **label, **summary(table)})
    names = list(rows[0])
    with open(args.out / "sweep.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=names)
        w.writeheader()
        w.writerows(rows)
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    lines += ["| " + " | ".join(f"{r[k]:.4g}" for k in names) + " |" for r in rows]
    (args.out / "sweep.md").write_text(
        f"Design sweep (`{command.strip()}`): factors over the {args.preset} preset; peak "
        "torque (N·m) and power (W) of the proposed angles at the current limit; RMS current "
        "(A) of 1 N·m at 300 rpm.\n\n" + "\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"{len(rows)} designs in {elapsed:.1f} s on {args.executor} (its start and warm-up: "
          f"{started:.1f} s; this process's CPU: {time.process_time() - c0:.1f} s); wrote "
          f"{args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
