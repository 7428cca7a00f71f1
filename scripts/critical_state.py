#!/usr/bin/env python3
"""Critical state line: e at the end of shearing against ln p', from the walls and from the measurement sphere,
for the triaxial runs of a critical-state sweep (assets/triaxial/critical_state*.toml) and optional simple shear runs.

usage: /usr/bin/python3 scripts/critical_state.py SWEEP_DIR [--sweep LABEL=SWEEP_DIR ...] [--shear LABEL=RUN_DIR ...]
                                                 [--out FIGURE_STEM] [--reference CSL_SWEEP_DIR]

Triaxial: e_cs, p_cs (walls) and e_cs_sphere, p_cs_sphere (sphere 2 d50 inside the walls) are the manifest's means
over eps_a >= triaxial.critical_state_from. Simple shear: means over the last tenth of the gamma range; p' of the
sphere is (2 sigma_xx + sigma_zz)/3 of its contact-form stress (the series has no yy column: sigma_yy is taken equal
to sigma_xx), p' of the walls (sigma_v + 2 sigma_xx,sphere)/3. Prints a Markdown table and the least-squares lines
e = Gamma - lambda ln(p'/1 kPa) of each measure with the largest distance of a point from its line, for SWEEP_DIR
("triaxial"), for each --sweep (another triaxial sweep, e.g. another grain curve: "triaxial LABEL"; a group whose
stresses span less than a factor 1.5 gets its mean e instead of a line) and for every point together ("all"); for the
simple shear runs also the end of shearing: the last gamma, de/dgamma and tau/sigma_v over the last tenth (a run
still dilating there is not at critical state). With --out also FIGURE_STEM.png and .svg (Debian's python3-matplotlib).

Then, for the triaxial runs, the state parameter before shearing, psi0 = e0 - e_cs(p0) (Been & Jefferies 1985), from
the walls' and the sphere's line at the isotropic stress p0 (the lines of --reference, a critical-state sweep, if
given: for sweeps whose runs do not reach critical state over a range of p), next to the onset of dilation (the axial strain of the
largest contraction, where d eps_v changes sign: the phase transformation) and the strain at peak q.
"""
import json
import math
import os
import sys

from grainlab_tables import read_table


def manifest(run):
    p = os.path.join(run, "manifest.json")
    if not os.path.isfile(p):
        return None
    with open(p) as f:
        m = json.load(f)
    return m if m.get("status") == "finished" else None



def fit(points):
    xs = [math.log(p / 1e3) for p, _ in points]
    ys = [e for _, e in points]
    n = len(xs)
    if n < 2:
        return math.nan, math.nan, math.nan
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else 0.0
    gamma = my - slope * mx
    worst = max(abs(y - (gamma + slope * x)) for x, y in zip(xs, ys))
    return gamma, -slope, worst


def at_one_stress(points):
    """Whether (p, e) points span less than a factor 1.5 in p: too narrow for a line, reported as a mean."""
    return max(p for p, _ in points) < 1.5 * min(p for p, _ in points)


def triaxial_runs(sweep):
    """(label, manifest) of every finished run of a sweep directory."""
    runs_dir = os.path.join(sweep, "runs")
    out = []
    for name in sorted(os.listdir(runs_dir)):
        m = manifest(os.path.join(runs_dir, name))
        if m:
            out.append((name, m))
    return out


def main(argv):
    if not argv:
        sys.exit(__doc__)
    sweep, shear, out, reference, others = argv[0], [], None, None, []
    k = 1
    while k < len(argv):
        if k + 1 >= len(argv):
            sys.exit(__doc__)
        if argv[k] == "--sweep":
            others.append(argv[k + 1].split("=", 1))
        elif argv[k] == "--shear":
            shear.append(argv[k + 1])
        elif argv[k] == "--out":
            out = argv[k + 1]
        elif argv[k] == "--reference":
            reference = argv[k + 1]
        else:
            sys.exit(__doc__)
        k += 2
    rows = []  # (label, group, p_walls, e_walls, p_sphere, e_sphere)
    onsets = []  # (label, p0, e0 walls, e0 sphere, max contraction, onset of dilation, strain at peak q)
    for name, m in triaxial_runs(sweep):
        rows.append((name, "triaxial", m["p_cs"], m["e_cs"], m["p_cs_sphere"], m["e_cs_sphere"]))
        onsets.append((name, m["mean_stress"], m["e0"], m["e0_sphere"], m["max_contraction"],
                       m["contraction_to_dilation_axial_strain"], m["peak_axial_strain"]))
    groups = ["triaxial"]
    for label, other in others:
        groups.append("triaxial " + label)
        for name, m in triaxial_runs(other):
            rows.append((name, groups[-1], m["p_cs"], m["e_cs"], m["p_cs_sphere"], m["e_cs_sphere"]))
    shear_ends = []  # (label, last gamma, de/dgamma, tau/sigma_v over the last tenth)
    for item in shear:
        label, run = item.split("=", 1)
        s = read_table(run)
        n = len(s["gamma"])
        tail = [i for i in range(n) if s["gamma"][i] >= s["gamma"][-1] - 0.1 * s["gamma"][-1]]
        mean = lambda c: sum(s[c][i] for i in tail) / len(tail)
        sxx, szz = mean("sphere_sigma_xx"), mean("sphere_sigma_zz")
        p_sphere = (2.0 * sxx + szz) / 3.0
        p_walls = (mean("sigma_v") + 2.0 * sxx) / 3.0
        rows.append((label, "simple shear", p_walls, mean("void_ratio"), p_sphere, mean("void_ratio_sphere")))
        g0, g1 = s["gamma"][tail[0]], s["gamma"][tail[-1]]
        rate = (s["void_ratio"][tail[-1]] - s["void_ratio"][tail[0]]) / (g1 - g0) if g1 > g0 else math.nan
        shear_ends.append((label, g1, rate, mean("stress_ratio") if "stress_ratio" in s else math.nan))
    print("| run | test | p' walls (kPa) | e walls | p' sphere (kPa) | e sphere |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print("| {} | {} | {:.0f} | {:.3f} | {:.0f} | {:.3f} |".format(r[0], r[1], r[2] / 1e3, r[3], r[4] / 1e3, r[5]))
    for title, pick in (("walls", lambda r: (r[2], r[3])), ("sphere", lambda r: (r[4], r[5]))):
        for kind in groups + ["all"]:
            pts = [pick(r) for r in rows if kind == "all" or r[1] == kind]
            if not pts:
                continue
            if kind != "all" and at_one_stress(pts):
                es = [e for _, e in pts]
                print("{} ({}): e = {:.3f} at p' = {:.0f} kPa (one stress, spread {:.3f}, {} points)".format(
                    title, kind, sum(es) / len(es), sum(p for p, _ in pts) / len(pts) / 1e3, max(es) - min(es),
                    len(pts)))
                continue
            g, lam, worst = fit(pts)
            print("{} ({}): e = {:.3f} {:+.4f} ln(p'/kPa), largest distance from the line {:.3f} ({} points)".format(
                title, kind, g, -lam, worst, len(pts)))
    if shear_ends:
        print()
        print("| simple shear run | last gamma | de/dgamma, last tenth | tau/sigma_v, last tenth |")
        print("|---|---|---|---|")
        for label, g1, rate, ratio in shear_ends:
            print("| {} | {:.1f} % | {:+.3f} | {:.3f} |".format(label, 100 * g1, rate, ratio))
    if onsets:
        ref = [(m["p_cs"], m["e_cs"], m["p_cs_sphere"], m["e_cs_sphere"]) for _, m in triaxial_runs(reference)] \
            if reference else [r[2:] for r in rows if r[1] == "triaxial"]
        gw, lw, _ = fit([(r[0], r[1]) for r in ref])
        gs, ls, _ = fit([(r[2], r[3]) for r in ref])
        print()
        print("psi0 against e = {:.3f} {:+.4f} ln(p'/kPa) (walls), {:.3f} {:+.4f} ln(p'/kPa) (sphere), from {}".format(
            gw, -lw, gs, -ls, reference or sweep))
        print("| run | p0 (kPa) | e0 walls | psi0 walls | e0 sphere | psi0 sphere | max contraction | "
              "contraction -> dilation (eps_a at max contraction) | eps_a at peak q |")
        print("|---|---|---|---|---|---|---|---|---|")
        for name, p0, e0, e0s, cmax, onset, peak in onsets:
            x = math.log(p0 / 1e3)
            print("| {} | {:.0f} | {:.3f} | {:+.3f} | {:.3f} | {:+.3f} | {:.2f} % | {:.1f} % | {:.1f} % |".format(
                name, p0 / 1e3, e0, e0 - (gw - lw * x), e0s, e0s - (gs - ls * x), 100 * cmax, 100 * onset, 100 * peak))
    if not out:
        return
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.family": "DejaVu Sans", "font.size": 10})
    fig, ax = plt.subplots(figsize=(8.6, 4.6))
    # one colour per group; filled markers: walls (whole cell), open: measurement sphere (interior)
    kinds = groups + ["simple shear"]
    markers = {k: ("^" if k == "simple shear" else ("o", "s", "D", "p")[i % 4]) for i, k in enumerate(kinds)}
    colours = {k: "C{}".format(i) for i, k in enumerate(kinds)}
    for kind in kinds:
        for title, idx in (("walls", (2, 3)), ("sphere", (4, 5))):
            pts = [(r[idx[0]] / 1e3, r[idx[1]]) for r in rows if r[1] == kind]
            if pts:
                c = colours[kind]
                ax.semilogx([p for p, _ in pts], [e for _, e in pts], markers[kind], color=c,
                            mfc="none" if title == "sphere" else c,
                            label="{}, {}".format(kind, "walls" if title == "walls" else "measurement sphere"))
    for r in rows:
        if r[1] == "simple shear":  # several shear runs: name each beside its walls point
            ax.annotate(r[0], (r[2] / 1e3, r[3]), xytext=(4, 2), textcoords="offset points", fontsize=7,
                        color=colours["simple shear"])
    for kind in groups:
        for pick, style in ((lambda r: (r[2], r[3]), "-"), (lambda r: (r[4], r[5]), ":")):
            pts = [pick(r) for r in rows if r[1] == kind]
            if len(pts) < 2 or at_one_stress(pts):
                continue
            g, lam, _ = fit(pts)
            ps = [min(p for p, _ in pts) / 1e3, max(p for p, _ in pts) / 1e3]
            ax.semilogx(ps, [g - lam * math.log(p) for p in ps], style, color=colours[kind], lw=0.8)
    ax.set_xlabel("mean effective stress $p'$ (kPa)")
    ax.set_ylabel("void ratio at the end of shearing $e$ (−)")
    ax.set_title("Critical state line")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(out + "." + ext, dpi=150)


if __name__ == "__main__":
    main(sys.argv[1:])
