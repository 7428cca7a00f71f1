#!/usr/bin/env python3
"""The report of a campaign sweep (scripts/paper_campaign.sh): campaign.md with every run's results beside the
study's published numbers and the wall time of every run and of the whole campaign.

usage: /usr/bin/python3 scripts/campaign_report.py SWEEP_DIR --wall-seconds S [--out FILE]

Reads SWEEP_DIR/runs/*/manifest.json (status, summary, wall and preparation times). Figures are linked when
present beside the report (compare_triaxial.png from `grainlab compare`, each run's own figures). Exit 2 with a
message when SWEEP_DIR has no runs; unfinished runs are listed with their status, never silently left out.
"""
import argparse
import json
import os
import sys

# The study's numbers ([P1], Cuxhaven sand, rrlinear in PFC3D): the text gives these targets; its curves are not
# published as data (docs/validation.md).
STUDY = {
    "dense_peak_strain": "≈ 4 %",
    "medium_turn": "≈ 5 % (experiment ≈ 1 %)",
    "table2": "e = 0.48 / 0.55 / 0.65 / 0.79 at μ_pack 0 / 0.1 / 0.23 / 0.5",
}


def fmt(v, spec, scale=1.0, missing="—"):
    if v is None or isinstance(v, str):
        return missing if v is None else v
    return format(v * scale, spec)


def duration(seconds):
    if seconds is None:
        return "—"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h} h {m:02d} min" if h else f"{m} min {s:02d} s"


def load_runs(sweep):
    runs_dir = os.path.join(sweep, "runs")
    if not os.path.isdir(runs_dir):
        raise ValueError(f"{runs_dir}: no such directory (run the campaign's sweep first)")
    runs = []
    for name in sorted(os.listdir(runs_dir)):
        path = os.path.join(runs_dir, name, "manifest.json")
        if not os.path.isfile(path):
            runs.append({"name": name, "status": "not started", "manifest": {}, "moved": False})
            continue
        with open(path) as f:
            m = json.load(f)
        # A run the pool moved onto more CPUs (sweep.rebalance) resumed from its checkpoint: its manifest's
        # times and thread count are those of its last process.
        log = os.path.join(runs_dir, name, "log.txt")
        moved = os.path.isfile(log) and "[sweep] moved onto" in open(log, errors="replace").read()
        runs.append({"name": name, "status": m.get("status", "?"), "manifest": m, "moved": moved})
    if not runs:
        raise ValueError(f"{runs_dir}: no runs")
    return runs


def triaxial_table(runs):
    rows = ["| run | σ3 kPa | grains | e0 cell / interior | peak q kPa | ε_a at peak | φ_peak | φ_cs | ψ_max | "
            "max contraction | contraction → dilation at ε_a | e_cs cell / interior | wall time |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        m = r["manifest"]
        rows.append(
            f"| {r['name']} | {fmt(m.get('confining_stress'), '.0f', 1e-3)} | {m.get('grains', '—')} | "
            f"{fmt(m.get('e0'), '.3f')} / {fmt(m.get('e0_sphere'), '.3f')} | {fmt(m.get('peak_q'), '.0f', 1e-3)} | "
            f"{fmt(m.get('peak_axial_strain'), '.1f', 100)} % | {fmt(m.get('phi_peak_deg'), '.1f')}° | "
            f"{fmt(m.get('phi_cs_deg'), '.1f')}° | {fmt(m.get('dilatancy_angle_deg'), '.1f')}° | "
            f"{fmt(m.get('max_contraction'), '.2f', 100)} % | {fmt(m.get('contraction_to_dilation_axial_strain'), '.1f', 100)} % | "
            f"{fmt(m.get('e_cs'), '.3f')} / {fmt(m.get('e_cs_sphere'), '.3f')} | {duration(m.get('wall_seconds'))} |")
    return rows


def oedometer_table(runs):
    rows = []
    for r in runs:
        m = r["manifest"]
        stages = sorted({int(k[5:].split("_")[0]) for k in m if k.startswith("stage") and k.endswith("_target")})
        rows += [f"**{r['name']}** ({m.get('grains', '—')} grains, wall time {duration(m.get('wall_seconds'))}):", "",
                 "| stage | σ_a target kPa | σ_a kPa | ε_a | e | converged |", "|---|---|---|---|---|---|"]
        for s in stages:
            p = f"stage{s}_"
            rows.append(f"| {s} | {fmt(m.get(p + 'target'), '.1f', 1e-3)} | {fmt(m.get(p + 'sigma_a'), '.1f', 1e-3)} | "
                        f"{fmt(m.get(p + 'eps_a'), '.2f', 100)} % | {fmt(m.get(p + 'e'), '.4f')} | "
                        f"{'yes' if m.get(p + 'converged') else 'no'} |")
        rows.append("")
    return rows


def shear_table(runs):
    rows = ["| run | grains | vertical control | e_tot γ=0 → end | interior | peak τ/σ_v at γ | σ_v0 → end kPa | "
            "γ reached | wall time |", "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        m = r["manifest"]
        rows.append(
            f"| {r['name']} | {m.get('grains', '—')} | {m.get('vertical_control', '—')} | "
            f"{fmt(m.get('e0'), '.3f')} → {fmt(m.get('final_void_ratio'), '.3f')} | "
            f"{fmt(m.get('e0_interior'), '.3f')} → {fmt(m.get('final_void_ratio_interior'), '.3f')} | "
            f"{fmt(m.get('peak_stress_ratio'), '.3f')} at {fmt(m.get('peak_gamma'), '.1f', 100)} % | "
            f"{fmt(m.get('sigma_v0'), '.0f', 1e-3)} → {fmt(m.get('final_sigma_v'), '.0f', 1e-3)} | "
            f"{fmt(m.get('final_gamma'), '.1f', 100)} % | {duration(m.get('wall_seconds'))} |")
    return rows


def report(sweep, wall_seconds, out_dir):
    runs = load_runs(sweep)
    by_job = {}
    for r in runs:
        by_job.setdefault(r["manifest"].get("job", "unknown"), []).append(r)
    lines = ["# Campaign report", "",
             f"Sweep `{os.path.abspath(sweep)}`: {len(runs)} runs, "
             f"{sum(r['status'] == 'finished' for r in runs)} finished. **Total wall time {duration(wall_seconds)}** "
             f"({wall_seconds:.0f} s, sweep start to report).", "",
             "Units SI, compression positive for stresses and strains; e0 and e_cs of the whole cell and of the "
             "interior measurement sphere (docs/validation.md, \"Preparation and Table 2\").", ""]
    unfinished = [r for r in runs if r["status"] != "finished"]
    if unfinished:
        lines += ["**Not finished:** " + ", ".join(f"{r['name']} ({r['status']})" for r in unfinished), ""]
    lines += ["## Wall time per run", "", "| run | job | status | threads | preparation | whole run |",
              "|---|---|---|---|---|---|"]
    for r in runs:
        m = r["manifest"]
        lines.append(f"| {r['name']} | {m.get('job', '—')} | {r['status']} | {m.get('threads', '—')} | "
                     f"{duration(m.get('preparation_seconds', m.get('genesis_seconds')))} | {duration(m.get('wall_seconds'))}"
                     f"{' (after its move onto more CPUs)' if r['moved'] else ''} |")
    if any(r["moved"] for r in runs):
        lines += ["", "A run moved onto freed CPUs (`sweep.rebalance`) resumed from its checkpoint: its threads and "
                  "times are those of the process after the move; its `log.txt` has both."]
    lines.append("")
    if "triaxial" in by_job:
        lines += ["## Triaxial tests", "", f"Study: dense peak at ε_a {STUDY['dense_peak_strain']}; the medium-dense "
                  f"specimen turns from contraction to dilation at ε_a {STUDY['medium_turn']}.", ""]
        lines += triaxial_table(by_job["triaxial"]) + [""]
        if os.path.isfile(os.path.join(out_dir, "compare_triaxial.png")):
            lines += ["![triaxial tests](compare_triaxial.png)", ""]
    if "oedometer" in by_job:
        lines += ["## Oedometer", ""] + oedometer_table(by_job["oedometer"])
        for r in by_job["oedometer"]:
            fig = os.path.join("runs", r["name"], "void_ratio_log_stress.png")
            if os.path.isfile(os.path.join(sweep, fig)):
                lines += [f"![oedometer e - log σ]({os.path.relpath(os.path.join(sweep, fig), out_dir)})", ""]
    if "simple_shear" in by_job:
        lines += ["## Simple shear", ""] + shear_table(by_job["simple_shear"]) + [""]
        for r in by_job["simple_shear"]:
            fig = os.path.join("runs", r["name"], "tau_gamma.png")
            if os.path.isfile(os.path.join(sweep, fig)):
                lines += [f"![simple shear τ - γ]({os.path.relpath(os.path.join(sweep, fig), out_dir)})", ""]
    return "\n".join(lines) + "\n"


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir")
    ap.add_argument("--wall-seconds", type=float, required=True, help="the campaign's wall time, s")
    ap.add_argument("--out", help="report file (default SWEEP_DIR/campaign.md)")
    args = ap.parse_args(argv)
    out = args.out or os.path.join(args.sweep_dir, "campaign.md")
    try:
        text = report(args.sweep_dir, args.wall_seconds, os.path.dirname(os.path.abspath(out)))
    except (ValueError, OSError, json.JSONDecodeError) as e:
        print(f"campaign_report.py: {e}", file=sys.stderr)
        return 2
    with open(out + ".tmp", "w") as f:
        f.write(text)
    os.replace(out + ".tmp", out)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
