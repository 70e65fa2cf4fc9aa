"""Reproduce the paper's experiments with its two controllers (Tables 1 and 2, figs 7–10).

    ev-srm-reproduce                 # the main job of scripts/demo.sh, the default preset
    ev-srm-reproduce --out . --seeds 0   # (= python scripts/reproduce_paper.py …)
    ev-srm-reproduce --preset paper_1hp_8_6 --out results/paper_1hp_8_6   # the first calibration

Runs the normal (fixed-angle) and the proposed (look-up-table) controller of
:mod:`agents.baselines` on ``paper_cycle`` and ``paper_braking`` for three seeds (the initial
rotor angle), then writes under ``--out`` (``results/`` in the current directory by default):

* ``paper_cycle.png``: the panels of figs 7–8, both controllers overlaid;
* ``paper_braking.png``: the panels of figs 9–10;
* ``paper_metrics.md`` / ``.csv``: the evaluation metrics, averaged over the seeds;
* ``paper_claims.md``: the paper's seven claims, each with the numbers that decide it.

``--preset`` runs them on another preset the package ships control tables for. The tables are
the shipped ones (``python scripts/build_lut.py`` rebuilds them). Exits with status 1 if a claim
does not hold.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from agents.commands.common import add_quiet, make_parser, progress
from agents.evaluate import write_table
from agents.paper import POLICIES, SCENARIOS, check_claims, run_experiments, waveform
from ev_srm_env.params import DEFAULT_PRESET, PRESETS, get_preset
from ev_srm_env.plant import Plant
from ev_srm_env.steady_state import envelope, load_control_tables

STYLE = {"fixed": dict(color="tab:blue", label="normal (1°/16°)"),
         "lut": dict(color="tab:red", label="proposed (LUT, 25°)")}


def _time_panels(ax, recs, scenario):
    """Panels (a)–(e): velocity, phase current, turn-on angle, torque, distance."""
    for pol, r in recs.items():
        st = STYLE[pol]
        ax[0].plot(r["time"], r["v"], color=st["color"], label=st["label"])
        ax[1].plot(r["time"], r["i_rms"], color=st["color"], lw=1, label=f"RMS, {pol}")
        ax[1].plot(r["time"], r["i_ref"], color=st["color"], lw=0.6, ls=":",
                   label=f"i_ref, {pol}")
        ax[2].plot(r["time"], r["theta_on_deg"], color=st["color"])
        ax[3].plot(r["time"], r["t_e_mean"], color=st["color"], lw=1)
        ax[4].plot(r["time"], r["distance"], color=st["color"])
    first = next(iter(recs.values()))
    ax[0].plot(first["time"], first["v_ref"], "k--", lw=1, label="reference")
    titles = ["(a) vehicle velocity (m/s)", "(b) phase current (A)", "(c) turn-on angle (deg)",
              "(d) motor torque, period mean (N·m)", "(e) distance (m)"]
    for a, title in zip(ax, titles, strict=True):
        a.set(title=title, xlabel="time (s)")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    ax[1].legend(fontsize=6, ncol=2)
    if scenario == "paper_braking":
        for a in ax:
            for t0, t1, shade in ((4.5, 10, 0.06), (10, 12, 0.12), (12, 14, 0.18)):
                a.axvspan(t0, t1, color="k", alpha=shade, lw=0)


def figure_cycle(recs, tables, path: Path, plant: Plant | None = None) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(5, 2, figsize=(11, 15))
    ax = ax.ravel()
    _time_panels(ax[:5], recs, "paper_cycle")
    for res, pol in ((tables.fixed, "fixed"), (tables.proposed, "lut")):
        torque, power = envelope(res)
        ax[5].plot(res.speed_rpm, torque, color=STYLE[pol]["color"],
                   label=f"torque, {STYLE[pol]['label']}")
        ax[5].plot(res.speed_rpm, power / 25, color=STYLE[pol]["color"], ls="--",
                   label="power / 25 W")
        r = recs[pol]
        ax[5].plot(r["omega_m"] * 30 / np.pi, r["t_e_mean"], ".", ms=1.5,
                   color=STYLE[pol]["color"], alpha=0.4)
    ax[5].set(title=f"(f) motor torque and power vs speed ({tables.fixed.i_ref[-1]:g} A envelope; "
                    "dots: the cycle)",
              xlabel="motor speed (rpm)", ylabel="N·m", ylim=(-0.5, 4.5))
    ax[5].legend(fontsize=6)
    for slot, (t, label) in ((6, (3.0, "low speed, t = 3 s")), (8, (6.0, "high speed, t = 6 s"))):
        for j, pol in enumerate(("fixed", "lut")):
            a = ax[slot + j]
            tr = waveform(recs[pol], t, plant)
            a.plot(tr[:, 0] * 1e3, tr[:, 5], color=STYLE[pol]["color"], label="phase 1 current")
            tw = a.twinx()
            tw.plot(tr[:, 0] * 1e3, tr[:, 9], color="0.5", lw=0.6, label="phase 1 voltage")
            tw.set_ylabel("V")
            a.set(title=f"({'g' if slot == 6 else 'h'}) {label}: {STYLE[pol]['label']}",
                  xlabel="ms", ylabel="A")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def figure_braking(recs, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 2, figsize=(11, 9))
    ax = ax.ravel()
    _time_panels(ax[:5], recs, "paper_braking")
    for pol, r in recs.items():
        ax[5].plot(r["time"], r["e_cu"] / np.diff(r["time"], prepend=0.0), lw=0.8,
                   color=STYLE[pol]["color"], label=STYLE[pol]["label"])
    ax[5].set(title="(f) copper loss (W); shaded: 60 N load, then 20° and 30° shift",
              xlabel="time (s)")
    ax[5].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    ap = make_parser(__doc__)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2],
                    help="env seeds (the initial rotor angle); claims must hold for each, the "
                         "figures show the first")
    ap.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                    help="the plant (default: the default preset); the package must ship its "
                         "control tables")
    ap.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    add_quiet(ap)
    args = ap.parse_args(argv)
    if len(set(args.seeds)) != len(args.seeds) or min(args.seeds) < 0:
        ap.error(f"--seeds: distinct seeds ≥ 0, got {args.seeds}")
    params = get_preset(args.preset)
    plant = Plant(params)
    try:  # the package must ship the preset's tables (the error names the remedy)
        tables = load_control_tables(plant=plant)
    except ValueError as err:
        ap.error(f"--preset {args.preset}: {err}")
    import matplotlib

    matplotlib.use("Agg")
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    bar = progress(len(POLICIES) * len(SCENARIOS) * len(args.seeds) + 2, "paper experiments",
                   args.quiet)
    runs = run_experiments(seeds=args.seeds, progress=bar, params=params, tables=tables)
    t_run = time.perf_counter() - t0
    rows = [(POLICIES[pol], sc, m) for (pol, sc), (m, _) in runs.items()]
    print(write_table(rows, args.out / "paper_metrics.md", args.out / "paper_metrics.csv"))
    per_seed = [check_claims(runs, tables, n, params=params) for n in range(len(args.seeds))]
    claims = [c._replace(holds=all(s[n].holds for s in per_seed),
                         margin=min(s[n].margin for s in per_seed))
              for n, c in enumerate(per_seed[0])]
    lines = [f"| # | claim | holds (all {len(args.seeds)} seeds) | margin (least) | measured, "
             f"seed {args.seeds[0]} (proposed vs normal) |", "|---|---|---|---|---|"]
    lines += [f"| {c.number} | {c.text} | {'yes' if c.holds else '**no**'} | "
              f"{100 * c.margin:+.1f} % | {c.evidence} |" for c in claims]
    (args.out / "paper_claims.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    first = {sc: {pol: recs[0] for (pol, s), (_, recs) in runs.items() if s == sc}
             for sc in ("paper_cycle", "paper_braking")}
    bar.set_description("figures")
    figure_cycle(first["paper_cycle"], tables, args.out / "paper_cycle.png", plant)
    bar.update(1)
    figure_braking(first["paper_braking"], args.out / "paper_braking.png")
    bar.update(1)
    bar.close()
    print(f"\n{len(runs) * len(args.seeds)} episodes in {t_run:.1f} s, "
          f"all in {time.perf_counter() - t0:.1f} s; wrote {args.out}/paper_*")
    failed = [c.number for c in claims if not c.holds]
    if failed:
        print(f"claims that do not hold: {failed}", file=sys.stderr)
        return 1
    return 0
