#!/usr/bin/env python3
"""Side-by-side table of simple shear runs at given shear strains (Markdown), read from each run's series.tsv.

usage: /usr/bin/python3 scripts/simple_shear_table.py [--strains 0,0.05,0.1] LABEL=RUN_DIR [LABEL=RUN_DIR ...]

Every quantity is interpolated linearly in gamma between the two records around each strain (a strain past
the last record prints "-"). Angles in degrees (from +z towards +x), stresses in kPa, compression positive.
"""
import math
import sys

from grainlab_tables import read_table

QUANTITIES = [  # (column, heading, scale, format)
    ("void_ratio", "e_tot", 1.0, "{:.3f}"),
    ("void_ratio_interior", "e zones 2-5", 1.0, "{:.3f}"),
    ("void_ratio_sphere", "e sphere", 1.0, "{:.3f}"),
    ("Z", "Z", 1.0, "{:.2f}"),
    ("Z_mechanical", "Z_m", 1.0, "{:.2f}"),
    ("Z_walls", "Z_w", 1.0, "{:.2f}"),
    ("contacts_per_grain", "C/N", 1.0, "{:.2f}"),
    ("theta_sigma", "θσ", 1.0, "{:.1f}"),
    ("theta_strain_increment", "θΔε", 1.0, "{:.1f}"),
    ("non_coaxiality", "Δθ", 1.0, "{:.1f}"),
    ("stress_ratio", "τ/σv", 1.0, "{:.3f}"),
    ("sigma_v", "σv kPa", 1e-3, "{:.0f}"),
    ("tau", "τ kPa", 1e-3, "{:.0f}"),
]



def at(series, column, gamma):
    g, y = series["gamma"], series[column]
    if gamma > g[-1] + 1e-9:
        return math.nan
    if gamma <= g[0]:
        return y[0]
    for k in range(1, len(g)):
        if g[k] >= gamma:
            a, b = g[k - 1], g[k]
            w = 0.0 if b == a else (gamma - a) / (b - a)
            ya, yb = y[k - 1], y[k]
            if math.isnan(ya):
                return yb
            return ya + w * (yb - ya)
    return y[0]


def main(argv):
    strains = [0.0, 0.05, 0.10, 0.15, 0.20, 0.40]
    runs = []
    args = list(argv)
    while args:
        a = args.pop(0)
        if a == "--strains":
            strains = [float(x) for x in args.pop(0).split(",")]
        elif "=" in a:
            label, path = a.split("=", 1)
            runs.append((label, read_table(path)))
        else:
            sys.exit(__doc__)
    if not runs:
        sys.exit(__doc__)
    print("| run | γ | " + " | ".join(q[1] for q in QUANTITIES) + " |")
    print("|---|---|" + "---|" * len(QUANTITIES))
    for label, s in runs:
        for gamma in strains:
            if gamma > s["gamma"][-1] + 1e-9:
                continue
            cells = []
            for col, _, scale, fmt in QUANTITIES:
                v = at(s, col, gamma) * scale if col in s else math.nan
                cells.append("-" if math.isnan(v) else fmt.format(v))
            print("| {} | {:.0f} % | {} |".format(label, 100 * gamma, " | ".join(cells)))


if __name__ == "__main__":
    main(sys.argv[1:])
