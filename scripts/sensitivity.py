"""The window in which the paper's picture holds: each claim's margin against the bus voltage,
``paper_braking``'s cruise speed, the pole arcs, the assumed drag terms and the current limit,
one at a time around a preset, the default one (``paper_8_6_arcs``) unless told
(:mod:`agents.sensitivity`).

    python scripts/sensitivity.py            # results/sensitivity.{csv,md,png}, about 6 min
    python scripts/sensitivity.py --only u_dc cruise
    python scripts/sensitivity.py --preset paper_1hp_8_6 --out results/sensitivity_paper_1hp_8_6
    python scripts/sensitivity.py --around arcs=8 u_dc=15 --out /tmp/candidate   # a candidate

A claim's margin (:attr:`agents.paper.Claim.margin`) is the smallest share by which its
conditions beat their thresholds: > 0 holds. Where the motor or converter moves, the control
tables are rebuilt for it (about 30 s each). Seed 0, the initial rotor angle of the paper's
tables in the README.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    from agents.sensitivity import BASE, CALIBRATIONS, STUDY
    from ev_srm_env.params import DEFAULT_PRESET

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="+", choices=sorted(STUDY), default=list(STUDY),
                    help="the parameters to study (default: all)")
    ap.add_argument("--around", nargs="+", default=[], metavar="NAME=VALUE",
                    help=f"study around a candidate calibration: these parameters at these "
                         f"values instead of {BASE}'s (e.g. arcs=8 u_dc=15)")
    ap.add_argument("--preset", choices=sorted([BASE, *CALIBRATIONS]), default=None,
                    help=f"study around this calibrated preset (its values of the study's "
                         f"parameters, agents.sensitivity.CALIBRATIONS; default "
                         f"{DEFAULT_PRESET}, without --around)")
    ap.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    args = ap.parse_args(argv)
    if args.preset is not None and args.around:
        ap.error("--preset and --around: give one of them")
    preset = None if args.around else (args.preset or DEFAULT_PRESET)
    around: dict[str, float] = dict(CALIBRATIONS.get(preset, {})) if preset else {}
    for item in args.around:
        name, _, value = item.partition("=")
        if name not in STUDY:
            ap.error(f"--around: unknown parameter {name!r} in {item!r}; use {sorted(STUDY)}")
        try:
            around[name] = float(value)
        except ValueError:
            ap.error(f"--around: {item!r} needs a number after '='")
    from agents.sensitivity import run_variant, study_values

    t0 = time.perf_counter()
    rows = []  # (parameter, value, [margins of claims 1–7])
    for name in args.only:
        for value in study_values(name, around):
            claims = run_variant(name, value, around=around)
            rows.append((name, value, [c.margin for c in claims]))
            print(f"{name} = {value:g}: " + " ".join(f"{c.number}:{c.margin:+.3f}"
                                                      for c in claims), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "sensitivity.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["parameter", "value"] + [f"claim_{n}" for n in range(1, 8)])
        for name, value, margins in rows:
            w.writerow([name, value] + [f"{m:.6g}" for m in margins])
    moved = ", ".join(f"{k} = {v:g}" for k, v in around.items())
    base = (f"the preset {preset}" if preset else "a candidate") + (
        f" ({BASE} with {moved})" if around else "")
    command = " ".join(["python scripts/sensitivity.py"] + (["--around", *args.around]
                                                            if args.around else [])
                       + (["--preset", args.preset] if args.preset else [])
                       + (["--only", *args.only] if args.only != list(STUDY) else []))
    lines = ["# The paper's claims against the calibration", "",
             f"Each claim's margin (%; > 0 holds) with one parameter moved from {base} (its "
             f"value in bold), seed 0. `{command}` ({time.perf_counter() - t0:.0f} s).", ""]
    for name in args.only:
        p = STUDY[name]
        lines += [f"## {p.label}", "", "| value | " + " | ".join(f"claim {n}" for n in range(1, 8))
                  + " | all hold |", "|---" * 9 + "|"]
        held = []
        for n_, value, margins in rows:
            if n_ != name:
                continue
            ok = min(margins) > 0
            held.append((value, ok))
            label = (f"**{value:g}**" if value == around.get(name, p.default)
                     else f"{value:g}")
            lines.append(f"| {label} | " + " | ".join(f"{100 * m:+.1f}" for m in margins)
                         + f" | {'yes' if ok else '**no**'} |")
        holding = [v for v, ok in held if ok]
        lines += ["", "All seven hold at " + (", ".join(f"{v:g}" for v in holding)
                                              if holding else "none of these values") + ".", ""]
    (args.out / "sensitivity.md").write_text("\n".join(lines) + "\n")
    figure(rows, args.only, args.out / "sensitivity.png", around, preset)
    print(f"wrote {args.out}/sensitivity.{{csv,md,png}} in {time.perf_counter() - t0:.0f} s")
    return 0


def figure(rows, names, path: Path, around=None, preset: str | None = None) -> None:
    """One panel per parameter: the seven margins against its value, the preset's (or the
    candidate's, ``around``) marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from agents.sensitivity import STUDY

    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.4), sharey=True,
                             squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        p = STUDY[name]
        pts = [(v, m) for n, v, m in rows if n == name]
        x = [v for v, _ in pts]
        for k in range(7):
            ax.plot(x, [100 * max(min(m[k], 0.6), -0.3) for _, m in pts], marker="o", ms=3,
                    lw=1, label=f"claim {k + 1}")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.axvline((around or {}).get(name, p.default), color="0.6", lw=0.8, ls="--")
        ax.set_ylim(-32.0, 62.0)
        ax.set_xlabel(p.axis, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("margin (%, clipped to −30 … 60)")
    axes[0][-1].legend(fontsize=7, loc="upper right")
    fig.suptitle("The paper's claims against the calibration (> 0: holds; dashed: "
                 + (f"{preset}'s value" if preset else "the candidate's value") + ")",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
