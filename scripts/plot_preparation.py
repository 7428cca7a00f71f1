#!/usr/bin/env python3
"""Preparation sensitivity of the 5 mm cube: e after genesis against the packing friction, per preparation variant,
from the wall-bounded cell (solid) and from the measurement sphere inside it (dashed), beside [P1] Table 2.

usage: /usr/bin/python3 scripts/plot_preparation.py SWEEP_DIR [--out FIGURE_STEM] [--extra LABEL=RUN_DIR ...]

SWEEP_DIR is a finished (or partly finished) `grainlab sweep assets/genesis/preparation_sensitivity.toml`
directory; run names are VARIANT_muX.XX. Prints a Markdown table (e, e_sphere, Z, Z_m, C/N, grains); with --out
also writes FIGURE_STEM.png and FIGURE_STEM.svg (needs Debian's python3-matplotlib).
"""
import json
import os
import re
import sys

TABLE2 = {0.00: 0.48, 0.10: 0.55, 0.23: 0.65, 0.50: 0.79}  # [P1] Table 2: packing friction -> e


def load(run_dir):
    path = os.path.join(run_dir, "manifest.json")
    if not os.path.isfile(path):
        return None
    with open(path) as f:
        m = json.load(f)
    return m if m.get("status") == "finished" else None


def main(argv):
    if not argv:
        sys.exit(__doc__)
    sweep, out, extra = argv[0], None, []
    k = 1
    while k < len(argv):
        if argv[k] == "--out":
            out, k = argv[k + 1], k + 2
        elif argv[k] == "--extra":
            extra.append(argv[k + 1])
            k += 2
        else:
            sys.exit(__doc__)
    runs = []  # (variant, mu, manifest)
    runs_dir = os.path.join(sweep, "runs")
    for name in sorted(os.listdir(runs_dir)):
        m = load(os.path.join(runs_dir, name))
        match = re.match(r"(.+)_mu([0-9.]+)$", name)
        if m and match:
            runs.append((match.group(1), float(match.group(2)), m))
    for item in extra:
        label, path = item.split("=", 1)
        m = load(path)
        match = re.match(r"(.+)_mu([0-9.]+)$", label)
        if m and match:
            runs.append((match.group(1), float(match.group(2)), m))
    print("| variant | μ_pack | grains | e (walls) | e (sphere) | walls − sphere | e (Table 2) | Z | Z_m | C/N | R_avg |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for variant, mu, m in sorted(runs, key=lambda r: (r[0], r[1])):
        e, es = m["void_ratio"], m.get("void_ratio_sphere", float("nan"))
        print("| {} | {:.2f} | {:,} | {:.3f} | {:.3f} | {:+.3f} | {} | {:.2f} | {:.2f} | {:.2f} | {:.1e} |".format(
            variant, mu, m["grains"], e, es, e - es, TABLE2.get(round(mu, 2), "-"), m["Z"], m["Z_mechanical"],
            m["contacts_per_particle"], m["ratio_average"]))
    if not out:
        return
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.family": "DejaVu Sans", "font.size": 10})
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.4), sharey=True)
    variants = sorted({r[0] for r in runs})
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, which, title in ((axes[0], "void_ratio", "whole cell (walls)"),
                             (axes[1], "void_ratio_sphere", "measurement sphere (interior)")):
        for i, v in enumerate(variants):
            pts = sorted((mu, m[which]) for var, mu, m in runs if var == v)
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-" if len(pts) > 2 else "o:",
                    color=colours[i % len(colours)], label=v)
        ax.plot(list(TABLE2), list(TABLE2.values()), "k*", ms=11, label="[P1] Table 2")
        ax.set_xlabel("packing friction $\\mu_{pack}$ (−)")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("void ratio $e$ at 300 kPa (−)")
    axes[1].legend(fontsize=8, loc="upper left")
    fig.suptitle("Preparation sensitivity, 5 mm cube (dotted: two points only)")
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(out + "." + ext, dpi=150)


if __name__ == "__main__":
    main(sys.argv[1:])
