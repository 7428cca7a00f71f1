#!/usr/bin/python3
"""Steps per stage of finished runs, from their manifests (no rerun): a Markdown table on stdout.

usage: steps_per_stage.py RUN_DIR [RUN_DIR ...]     (RUN_DIR holds manifest.json; a path to the file works too)

Stages by job kind (docs/config.md):
  genesis, triaxial: steps_rearrangement, steps_contraction, steps_equilibration; triaxial adds shear_steps
  oedometer:         genesis_steps_{rearrangement,contraction,equilibration}, stageK_steps (K = 1, 2, ...)
  simple_shear:      the 'preparation_stages' line ("NAME: converged after N steps"), shear_steps
Each row: run, job, grains, then every stage as NAME N (share of the run's total %), and the total.
--series: also the first and last step of each run's series.tsv (grainlab_tables.read_table), a cross-check of
the manifest's counts where the run wrote one.
--specimen: a second table of the prepared specimen of each run: contraction steps, e0 (oedometer
initial_void_ratio, cube void_ratio and void_ratio_sphere), Z, Z_mechanical, the fabric anisotropy a_z of
vtk/contacts_seated.vtp where the run wrote it (contact_fabric.py), and the first loading stages' e and M.
"""
import argparse
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from grainlab_tables import read_table  # noqa: E402

GENESIS = ("rearrangement", "contraction", "equilibration")


def stages_of(m):
    """[(stage name, steps)] in run order, from one manifest."""
    job = m.get("job")
    out = []
    if job in ("genesis", "triaxial"):
        for s in GENESIS:
            if f"steps_{s}" in m:
                out.append((s, int(m[f"steps_{s}"])))
        if job == "triaxial" and "shear_steps" in m:
            out.append(("shear", int(m["shear_steps"])))
    elif job == "oedometer":
        for s in GENESIS:
            if f"genesis_steps_{s}" in m:
                out.append((s, int(m[f"genesis_steps_{s}"])))
        k = 1
        while f"stage{k}_steps" in m:
            out.append((f"stage{k}", int(m[f"stage{k}_steps"])))
            k += 1
    elif job == "simple_shear":
        for name, n in re.findall(r"([a-z][a-z ]*?): (?:converged|not converged) after (\d+) steps \(",
                                  m.get("preparation_stages", "")):
            out.append((name.strip(), int(n)))
        if "shear_steps" in m:
            out.append(("shear", int(m["shear_steps"])))
    return out


def specimen_row(path, m):
    d = os.path.dirname(path) or "."
    e0 = m.get("initial_void_ratio", m.get("void_ratio"))
    if e0 is None:
        return f"| {d} | {m.get('seed', '')} | no specimen in the manifest (status {m.get('status')}) | | | | | |"
    frame = os.path.join(d, "vtk", "contacts_seated.vtp")
    a_z = ""
    if os.path.isfile(frame):
        from contact_fabric import fabric
        _, F = fabric(frame)
        a_z = f"{F[2][2] - 0.5 * (F[0][0] + F[1][1]):+.4f}"
    steps = m.get("genesis_steps_contraction", m.get("steps_contraction", ""))
    stages = "; ".join(f"{m[f'stage{k}_e']:.4f}, {m[f'stage{k}_M'] / 1e6:.0f} MPa"
                       for k in (1, 2, 3) if f"stage{k}_e" in m and f"stage{k}_M" in m)
    sphere = f" (sphere {m['void_ratio_sphere']:.4f})" if "void_ratio_sphere" in m else ""
    return (f"| {d} | {m.get('seed', '')} | {steps:,} | {e0:.4f}{sphere} | {m.get('Z', float('nan')):.3f} | "
            f"{m.get('Z_mechanical', float('nan')):.3f} | {a_z} | {stages} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--specimen", action="store_true", help="also the table of the prepared specimens (see above)")
    ap.add_argument("--series", action="store_true",
                    help="also the step span of each run's series.tsv (read with grainlab_tables.read_table)")
    a = ap.parse_args()
    print("| run | job | grains | steps per stage (share of the run) | total |")
    print("|---|---|---|---|---|")
    bad = 0
    specimens = []
    for r in a.runs:
        path = r if r.endswith(".json") else os.path.join(r, "manifest.json")
        try:
            with open(path) as f:
                m = json.load(f)
        except (OSError, ValueError) as e:
            print(f"{path}: {e}", file=sys.stderr)
            bad += 1
            continue
        if a.specimen:
            specimens.append(specimen_row(path, m))
        st = stages_of(m)
        total = sum(n for _, n in st)
        if not st:
            print(f"| {os.path.dirname(path) or '.'} | {m.get('job')} | {m.get('grains', '')} | "
                  f"no stage steps in the manifest (status {m.get('status')}) | |")
            continue
        cells = ", ".join(f"{s} {n:,} ({100.0 * n / total:.1f} %)" for s, n in st)
        extra = ""
        if a.series and os.path.isfile(os.path.join(os.path.dirname(path), "series.tsv")):
            t = read_table(os.path.dirname(path))
            if t.get("step"):
                extra = f"; series.tsv steps {int(t['step'][0]):,}–{int(t['step'][-1]):,}"
        print(f"| {os.path.dirname(path) or '.'} | {m.get('job')} | {m.get('grains', '')} | {cells}{extra} | "
              f"{total:,} |")
    if specimens:
        print()
        print("| run | seed | contraction steps | e0 | Z | Z_m | fabric a_z | stages 1-3: e, M |")
        print("|---|---|---|---|---|---|---|---|")
        print("\n".join(specimens))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
