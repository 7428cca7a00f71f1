#!/usr/bin/env python3
"""scripts/critical_state.py on made-up sweeps whose end points lie on known lines: the fitted Gamma and lambda, a
point's distance from its line, and the state parameter psi0 = e0 - e_cs(p0) of the onset table, against the line
of the sweep itself and of a --reference sweep; a made-up simple shear run (--shear): its p' and e from the last
tenth of gamma; and scripts/simple_shear_table.py's interpolation between records on the same run.

usage: /usr/bin/python3 tests/scripts/critical_state_test.py --work DIR
"""
import json
import math
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "critical_state.py")
TABLE = os.path.join(ROOT, "scripts", "simple_shear_table.py")


def make_sweep(path, runs):
    """runs: (name, p_cs, e_cs, p_cs_sphere, e_cs_sphere, p0, e0, e0_sphere)."""
    for name, p, e, ps, es, p0, e0, e0s in runs:
        d = os.path.join(path, "runs", name)
        os.makedirs(d, exist_ok=True)
        m = {"status": "finished", "job": "triaxial", "p_cs": p, "e_cs": e, "p_cs_sphere": ps, "e_cs_sphere": es,
             "mean_stress": p0, "e0": e0, "e0_sphere": e0s, "max_contraction": 0.004,
             "contraction_to_dilation_axial_strain": 0.02, "peak_axial_strain": 0.05}
        with open(os.path.join(d, "manifest.json"), "w") as f:
            json.dump(m, f)
    # a run still going is left out
    d = os.path.join(path, "runs", "zz_running")
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "manifest.json"), "w") as f:
        json.dump({"status": "running", "p_cs": 1.0, "e_cs": 9.0}, f)


def make_shear_run(path):
    """A series.tsv in grainlab's format (tab names line, '#' units line): gamma 0..0.4 every 0.01, e rising
    linearly to 0.70 at 0.36 then flat, sigma_v 200 kPa, sphere sigma_xx 100 kPa, sigma_zz 250 kPa, e sphere 0.05
    below e_tot."""
    os.makedirs(path, exist_ok=True)
    cols = ["step", "gamma", "sigma_v", "void_ratio", "void_ratio_sphere", "sphere_sigma_xx", "sphere_sigma_zz", "tau", "stress_ratio"]
    with open(os.path.join(path, "series.tsv"), "w") as f:
        f.write("\t".join(cols) + "\n# units: - - Pa - - Pa Pa Pa -\n")
        for k in range(41):
            g = 0.01 * k
            e = 0.60 + 0.10 * min(g, 0.36) / 0.36
            f.write("\t".join(str(v) for v in (k, g, 200e3, e, e - 0.05, 100e3, 250e3, 1e3 * k, k / 200.0)) + "\n")


def run(*args, script=SCRIPT):
    r = subprocess.run(["/usr/bin/python3", script, *args], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("critical_state.py failed:\n" + r.stdout + r.stderr)
    return r.stdout


def line(out, title, kind):
    m = re.search(r"^{} \({}\): e = ([-0-9.]+) ([-+0-9.]+) ln\(p'/kPa\), largest distance from the line ([0-9.]+) "
                  r"\((\d+) points\)".format(title, kind), out, re.M)
    if not m:
        sys.exit("no {} ({}) line in:\n{}".format(title, kind, out))
    return float(m.group(1)), float(m.group(2)), float(m.group(3)), int(m.group(4))


def psi_rows(out):
    rows = {}
    for l in out.splitlines():
        c = [x.strip() for x in l.strip().strip("|").split("|")]
        if len(c) == 9 and c[1].replace(".", "").isdigit():
            rows[c[0]] = (float(c[3]), float(c[5]))
    return rows


def main():
    work = sys.argv[sys.argv.index("--work") + 1]
    os.makedirs(work, exist_ok=True)
    # walls: e = 0.80 - 0.010 ln p; sphere: e = 0.70 - 0.005 ln p, with one sphere point 0.004 off its line
    walls = lambda p: 0.80 - 0.010 * math.log(p / 1e3)
    sphere = lambda p: 0.70 - 0.005 * math.log(p / 1e3)
    ps = [50e3, 200e3, 800e3]
    csl = os.path.join(work, "csl")
    make_sweep(csl, [("r{}".format(i), p, walls(p), p, sphere(p) + (0.004 if i == 1 else 0.0), p / 1.7,
                      walls(p / 1.7) - 0.05, sphere(p / 1.7) + 0.02) for i, p in enumerate(ps)])
    out = run(csl)
    g, slope, worst, n = line(out, "walls", "triaxial")
    assert (abs(g - 0.800) <= 1e-3 and abs(slope + 0.0100) <= 1e-4 and worst <= 1e-3 and n == 3), out
    g, slope, worst, n = line(out, "sphere", "triaxial")
    assert abs(g - 0.700) <= 3e-3 and abs(slope + 0.005) <= 1e-3 and 0.001 <= worst <= 0.004, out
    rows = psi_rows(out)
    assert len(rows) == 3, out
    for name, (psi_w, psi_s) in rows.items():
        assert abs(psi_w + 0.05) <= 1.5e-3 and abs(psi_s - 0.02) <= 4e-3, (name, psi_w, psi_s, out)
    # Another sweep at one stress, psi0 against the reference's line: +0.03 and -0.03 from the walls' line.
    other = os.path.join(work, "onset")
    make_sweep(other, [("a", 400e3, 0.7, 400e3, 0.6, 300e3, walls(300e3) + 0.03, sphere(300e3)),
                       ("b", 500e3, 0.7, 500e3, 0.6, 300e3, walls(300e3) - 0.03, sphere(300e3) - 0.01)])
    rows = psi_rows(run(other, "--reference", csl))
    assert abs(rows["a"][0] - 0.03) <= 1.5e-3 and abs(rows["b"][0] + 0.03) <= 1.5e-3, rows
    assert abs(rows["a"][1]) <= 4e-3 and abs(rows["b"][1] + 0.01) <= 4e-3, rows
    # A simple shear run beside the sweep: p' sphere (2*100 + 250)/3 = 150 kPa, p' walls (200 + 2*100)/3 = 133 kPa,
    # e the flat end (0.700, sphere 0.650): a mean over the whole run or over sigma_v alone would differ.
    shear = os.path.join(work, "shear")
    make_shear_run(shear)
    out = run(csl, "--shear", "ss=" + shear)
    m = re.search(r"^\| ss \| simple shear \| (\d+) \| ([0-9.]+) \| (\d+) \| ([0-9.]+) \|$", out, re.M)
    assert m and (int(m.group(1)), float(m.group(2)), int(m.group(3)), float(m.group(4))) == (133, 0.700, 150, 0.650), out
    assert line(out, "walls", "all")[3] == 4 and line(out, "walls", "triaxial")[3] == 3, out
    # its end: flat over the last tenth (gamma 0.36-0.40), tau/sigma_v = (1 kPa k)/(200 kPa) averaged over k = 36..40
    m = re.search(r"^\| ss \| 40\.0 % \| ([-+0-9.]+) \| ([0-9.]+) \|$", out, re.M)
    assert m and float(m.group(1)) == 0.0 and m.group(2) == "0.190", out
    # another triaxial sweep at one stress: its mean e, not a line; the lines of the first sweep unchanged
    d20 = os.path.join(work, "d20")
    make_sweep(d20, [("a", 300e3, 0.82, 300e3, 0.80, 300e3, 0.7, 0.7), ("b", 320e3, 0.83, 310e3, 0.78, 300e3, 0.8, 0.8)])
    out = run(csl, "--sweep", "cut=" + d20)
    m = re.search(r"^walls \(triaxial cut\): e = ([0-9.]+) at p' = (\d+) kPa \(one stress, spread ([0-9.]+), 2 points\)",
                  out, re.M)
    assert m and (m.group(1), m.group(2), m.group(3)) == ("0.825", "310", "0.010"), out
    assert line(out, "walls", "triaxial")[:2] == (0.8, -0.01) and line(out, "walls", "all")[3] == 5, out
    # simple_shear_table.py: gamma 0.125 lies between the records 0.12 and 0.13: tau 12.5 kPa, e 0.6347
    out = run("--strains", "0,0.125,0.5", "ss=" + shear, script=TABLE)
    rows = [[c.strip() for c in l.strip().strip("|").split("|")] for l in out.splitlines() if l.startswith("| ss")]
    assert [r[1] for r in rows] == ["0 %", "12 %"], out  # 0.5 is past the last record: no row
    head = [c.strip() for c in out.splitlines()[0].strip().strip("|").split("|")]
    r = dict(zip(head, rows[1]))
    assert r["e_tot"] == "0.635" and r["τ kPa"] == "12" and r["e sphere"] == "0.585" and r["Z"] == "-", out
    print("critical_state.py: lines, distances, psi0 and the shear point as constructed; simple_shear_table.py "
          "interpolates")


if __name__ == "__main__":
    main()
