#!/usr/bin/python3
"""Differential test of grainlab's box job against LAMMPS (GRANULAR package), issue 20 item 5.

The same packing and the same wall motion run in both codes (physics of assets/bench/dense_box.toml:
linear springs kn, ks, Coulomb μ, rolling resistance kr = ks R̄² with limit μr R̄ Fn; frictionless walls;
no damping; fixed Δt), and the wall stress curves σ_xx, σ_yy, σ_zz and p = (σ_xx + σ_yy + σ_zz)/3 are
compared in two phases:

1. exact phase: frictionless (μ = μr = 0 in both codes), short; no tangential or rolling law, so the codes
   differ only by round-off and the curves must agree to --exact-tolerance of the peak pressure;
2. statistical phase: full physics, long enough to slide and roll. DEM is chaotic and the codes differ
   legitimately (LAMMPS: full radius in the tangential velocity, histories projected, not rotated), so
   both codes run the same ensemble of packings (the given one and copies with every sphere moved by up
   to 1e-9 m); the spread of the LAMMPS ensemble is the chaos spread, and the mean curves of the two
   ensembles must agree within max(3 × their standard error, floor), curve by curve. With --two-ranks,
   LAMMPS on 2 MPI ranks runs packing 0 as well and its difference to 1 rank is reported.

Exit status: 0 pass, 1 fail (the numbers are printed), 2 usage or run error, 77 skipped (no lmp binary).
Standard library only (Debian's /usr/bin/python3). See docs/lammps_differential.md.
"""
import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

try:
    import tomllib  # Python 3.11 (Debian 12)
except ImportError:  # pragma: no cover
    tomllib = None

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SKIP = 77
SKIP_MESSAGE = "lmp not found: install lammps (scripts/install-deps.sh)"


class DriverError(Exception):
    """A usage or run error (exit status 2), as opposed to a failed comparison (exit status 1)."""


def log(msg):
    print(msg, flush=True)


# ---------------------------------------------------------------------------------------------- physics
def load_config(preset, sets):
    """The preset as a dict with grainlab's `--set key=value` overrides applied (value in TOML syntax)."""
    if tomllib is None:
        raise DriverError("python3 >= 3.11 (tomllib) is needed to read " + preset)
    with open(preset, "rb") as f:
        cfg = tomllib.load(f)
    for kv in sets:
        key, _, value = kv.partition("=")
        node = cfg
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        try:
            node[parts[-1]] = tomllib.loads("v = " + value)["v"]
        except tomllib.TOMLDecodeError:
            node[parts[-1]] = value  # a bare string, as grainlab's --set takes it (a file name)
    return cfg


def read_physics(preset, sets):
    """The physics of the box preset (plus the --physics-set overrides, which apply to BOTH codes)."""
    cfg = load_config(preset, sets)
    bb, bw = cfg["contact"]["ball_ball"], cfg["contact"]["ball_wall"]
    ph = {
        "density": float(cfg["packing"]["density"]),
        "wall_speed": float(cfg["box"]["wall_speed"]),
        "dt": float(cfg["timestep"]["value"]),
        "skin": float(cfg["neighbor"]["skin"]),
        "kn": float(bb["kn"]), "ks": float(bb["ks"]), "mu": float(bb.get("friction", 0.0)),
        "mu_r": float(bb.get("rolling_friction", 0.0)),
        "wall_kn": float(bw["kn"]), "wall_ks": float(bw["ks"]), "wall_mu": float(bw.get("friction", 0.0)),
    }
    # What the mapping below covers; anything else would silently differ between the codes.
    problems = []
    if cfg["timestep"].get("mode") != "fixed": problems.append("timestep.mode must be 'fixed'")
    if float(cfg.get("damping", {}).get("local", 0.7)) != 0.0: problems.append("damping.local must be 0")
    if any(float(cfg.get("simulation", {}).get("gravity", [0, 0, 0])[k]) != 0.0 for k in range(3)):
        problems.append("gravity must be 0")
    for name, c in (("ball_ball", bb), ("ball_wall", bw)):
        for k in ("normal_damping_ratio", "shear_damping_ratio"):
            if float(c.get(k, 0.0)) != 0.0: problems.append(f"contact.{name}.{k} must be 0")
        if "emod" in c: problems.append(f"contact.{name}: give kn/ks, not emod")
    if bb.get("model", "rrlinear") != "rrlinear" and ph["mu_r"] != 0.0: problems.append("ball_ball model")
    if bw.get("model", "linear") != "linear" or float(bw.get("rolling_friction", 0.0)) != 0.0:
        problems.append("ball_wall must be linear without rolling resistance")
    if problems:
        raise DriverError(preset + ": not covered by the LAMMPS mapping: " + "; ".join(problems))
    return ph


def read_packing(path):
    with open(path) as f:
        head = f.readline().split()
        edge = float(head[2])
        spheres = [[float(v) for v in line.split()] for line in f if line.strip()]
    return edge, spheres


def write_packing(path, edge, spheres):
    with open(path, "w") as f:
        f.write(f"# {len(spheres)} {edge!r}\n")
        for s in spheres:
            f.write(" ".join(repr(v) for v in s) + "\n")


# ---------------------------------------------------------------------------------------------- LAMMPS
LAMMPS_INPUT = """# generated by tests/lammps/lammps_differential.py: grainlab box job physics in LAMMPS
units           si
atom_style      sphere
# no sorting: with sorting the 'rolling sds' history flips sign when a pair swaps order (bench/README.md)
atom_modify     map array sort 0 0.0
boundary        f f f
comm_modify     vel yes
read_data       {data}
neighbor        {skin!r} bin
neigh_modify    delay 0 every 1 check yes
# ball-ball: Fn = kn delta (damping velocity: eta_n = eta_n0 = 0, so no normal and, via x_gamma,t, no tangential
# dashpot), incremental tangential spring kt with Coulomb limit mu Fn, rolling spring k_roll = ks (torque stiffness
# k_roll Reff^2, limit mu_r Reff Fn), no rolling damping, no twisting model
pair_style      granular
pair_coeff      * * hooke {kn!r} 0.0 tangential linear_history {ks!r} 0.0 {mu!r} rolling sds {ks!r} 0.0 {mu_r!r} damping velocity
timestep        {dt!r}
# LAMMPS step n <-> grainlab series row n: the forces of LAMMPS step n are those of grainlab's step n
# (positions x((n-1) dt), walls displaced by v (n-1) dt), hence reset_timestep 1 and (step-1).
reset_timestep  1
variable        din  equal  {wall_speed!r}*{dt!r}*(step-1)
variable        dout equal -v_din
region          xlo plane 0 0 0  1 0 0 move v_din NULL NULL units box
region          xhi plane {L!r} 0 0 -1 0 0 move v_dout NULL NULL units box
region          ylo plane 0 0 0 0  1 0 move NULL v_din NULL units box
region          yhi plane 0 {L!r} 0 0 -1 0 move NULL v_dout NULL units box
region          zlo plane 0 0 0 0 0  1 move NULL NULL v_din units box
region          zhi plane 0 0 {L!r} 0 0 -1 move NULL NULL v_dout units box
{wall_fixes}
fix             nve all nve/sphere
{wall_computes}
compute         cn all contact/atom
compute         z all reduce sum c_cn
# grainlab: sigma_a = 0.5 (F_lower + F_upper)/A_a, compression positive, A_a the product of the other two
# current wall gaps after the step's wall move, L(n) = L - 2 v n dt
variable        gap  equal {L!r}-2.0*{wall_speed!r}*{dt!r}*step
variable        sxx  equal 0.5*(c_fxlo-c_fxhi)/(v_gap*v_gap)
variable        syy  equal 0.5*(c_fylo-c_fyhi)/(v_gap*v_gap)
variable        szz  equal 0.5*(c_fzlo-c_fzhi)/(v_gap*v_gap)
variable        Z    equal c_z/atoms
thermo_style    custom step v_sxx v_syy v_szz ke
thermo_modify   norm no
thermo          {thermo}
# grainlab's velocities live at half steps: start with v(0) = (dt/2) a(0), so both codes take the same first
# step x(dt) = x(0) + a(0) dt^2 (initial torques are zero: no shear or rolling history yet)
run             0
variable        vx0 atom 0.5*{dt!r}*fx/mass
variable        vy0 atom 0.5*{dt!r}*fy/mass
variable        vz0 atom 0.5*{dt!r}*fz/mass
velocity        all set v_vx0 v_vy0 v_vz0 units box
fix             out all ave/time {interval} 1 {interval} v_sxx v_syy v_szz v_Z file {series} format " %.16g"
{slip_dump}
{extra}
run             {steps_run}
"""

SLIP_DUMP = """compute         pl all pair/local dist p4 p8
compute         pp all property/local patom1 patom2
dump            slip all local {every} {file} c_pp[1] c_pp[2] c_pl[1] c_pl[2] c_pl[3]
dump_modify     slip format float %.16g"""


def lammps_input(ph, L, data, series, steps, interval, slip_file=None, slip_every=0, extra=()):
    walls, computes = [], []
    for w in ("xlo", "xhi", "ylo", "yhi", "zlo", "zhi"):
        walls.append(f"fix             w{w} all wall/gran/region granular hooke {ph['wall_kn']!r} 0.0 "
                     f"tangential linear_history {ph['wall_ks']!r} 0.0 {ph['wall_mu']!r} damping velocity "
                     f"region {w} contacts")
        axis = {"x": 2, "y": 3, "z": 4}[w[0]]  # contacts array: 1 flag, 2-4 force on the atom
        computes.append(f"compute         f{w} all reduce sum f_w{w}[{axis}]")
    slip = SLIP_DUMP.format(every=slip_every, file=slip_file) if slip_file else ""
    # steps 1 .. steps: the run starts at step 1 (reset_timestep 1), so run steps-1 more
    return LAMMPS_INPUT.format(data=data, L=L, wall_fixes="\n".join(walls), wall_computes="\n".join(computes),
                               series=series, interval=interval, thermo=max(interval, steps // 10),
                               steps_run=steps - 1, slip_dump=slip, extra="\n".join(extra), **ph)


def write_lammps_data(path, L, spheres, density):
    m = 0.1 * L
    with open(path, "w") as f:
        f.write("grainlab packing for the LAMMPS differential test\n\n")
        f.write(f"{len(spheres)} atoms\n1 atom types\n\n")
        for a in "xyz":
            f.write(f"{-m!r} {L + m!r} {a}lo {a}hi\n")
        f.write("\nAtoms # sphere\n\n")
        for i, (x, y, z, r) in enumerate(spheres):
            f.write(f"{i + 1} 1 {2.0 * r!r} {density!r} {x!r} {y!r} {z!r}\n")


def perturbed(spheres, amp, seed):
    """Every centre moved by a pseudo-random vector in [-amp, amp]^3 (64-bit LCG, fixed per seed)."""
    moved = [list(s) for s in spheres]
    state = 12345 + 977 * seed
    for s in moved:
        for a in range(3):
            state = (state * 6364136223846793005 + 1442695040888963407) % (1 << 64)
            s[a] += amp * (2.0 * (state >> 11) / float(1 << 53) - 1.0)
    return moved


def run_lammps(args, ph, L, spheres, work, name, ranks, steps, interval, slip=False):
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    data = os.path.join(work, "packing.data")
    write_lammps_data(data, L, spheres, ph["density"])
    series = os.path.join(work, "series.txt")
    slip_file = os.path.join(work, "slip.dump") if slip else None
    slip_every = interval * max(1, args.slip_stride)
    with open(os.path.join(work, "in.lammps"), "w") as f:
        f.write(lammps_input(ph, L, "packing.data", "series.txt", steps, interval,
                             "slip.dump" if slip else None, slip_every, args.lammps_command))
    cmd = [args.lmp, "-in", "in.lammps", "-log", "log.lammps", "-screen", "none", "-nocite"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if ranks > 1:
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
        cmd = [args.mpirun, "-np", str(ranks), "--oversubscribe"] + cmd
    t0 = time.time()
    r = subprocess.run(cmd, cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seconds = time.time() - t0
    if r.returncode != 0:
        tail = ""
        lp = os.path.join(work, "log.lammps")
        if os.path.exists(lp):
            with open(lp) as f:
                tail = "".join(f.readlines()[-15:])
        raise RuntimeError(f"LAMMPS run '{name}' failed (exit {r.returncode}): {' '.join(cmd)}\n{r.stdout[-2000:]}\n{tail}")
    rows = {}
    with open(series) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = line.split()
            rows[int(v[0])] = [float(x) for x in v[1:5]]
    out = {"name": name, "rows": rows, "seconds": seconds, "command": " ".join(cmd)}
    if slip:
        out["slip"] = slip_statistics(slip_file, spheres, ph)
    return out


def slip_statistics(path, spheres, ph):
    """Fraction of active ball-ball contacts at the Coulomb limit |Fs| = mu Fn and at the rolling limit
    |Fr| = mu_r Fn (LAMMPS pair granular single(): p4 = |Fs|, p8 = |Fr|), over the dumped frames."""
    radius = [s[3] for s in spheres]
    frames, contacts, sliding, rolling = 0, 0, 0, 0
    with open(path) as f:
        lines = iter(f)
        for line in lines:
            if not line.startswith("ITEM: ENTRIES"):
                continue
            frames += 1
            for line in lines:
                if line.startswith("ITEM:"):
                    break
                i, j, dist, fs, fr = line.split()
                delta = radius[int(float(i)) - 1] + radius[int(float(j)) - 1] - float(dist)
                if delta <= 0.0:
                    continue
                fn = ph["kn"] * delta
                contacts += 1
                if ph["mu"] > 0 and float(fs) >= (1.0 - 1e-9) * ph["mu"] * fn:
                    sliding += 1
                if ph["mu_r"] > 0 and float(fr) >= (1.0 - 1e-9) * ph["mu_r"] * fn:
                    rolling += 1
    return {"frames": frames, "contact_frames": contacts,
            "sliding_fraction": sliding / contacts if contacts else 0.0,
            "rolling_limit_fraction": rolling / contacts if contacts else 0.0}


# ---------------------------------------------------------------------------------------------- grainlab
def run_grainlab(args, packing, work, steps, interval, physics_sets, extra_sets):
    """grainlab's box job on the preset, with the shared physics overrides and then grainlab-only ones."""
    cmd = [args.grainlab, "run", args.preset, "--set", f"packing.file={packing}", "--set", f"job.steps={steps}",
           "--set", "job.warmup_steps=0", "--set", f"output.series_interval={interval}"]
    for kv in physics_sets + extra_sets:
        cmd += ["--set", kv]
    cmd += ["--out", work, "--threads", str(args.threads), "--quiet"]
    shutil.rmtree(work, ignore_errors=True)  # a finished run directory would make grainlab skip the run
    t0 = time.time()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seconds = time.time() - t0
    if r.returncode != 0:
        raise RuntimeError(f"grainlab failed (exit {r.returncode}): {' '.join(cmd)}\n{r.stdout[-3000:]}")
    rows = {}
    with open(os.path.join(work, "series.tsv")) as f:
        header = f.readline().lstrip("#").split()  # the names line (docs/config.md "Output tables")
        col = {c: k for k, c in enumerate(header)}
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = line.split()
            rows[int(float(v[col["step"]]))] = [float(v[col[c]]) for c in ("sigma_xx", "sigma_yy", "sigma_zz", "Z")]
    return {"name": "grainlab" + ("" if not extra_sets else " " + " ".join(extra_sets)), "rows": rows,
            "seconds": seconds, "command": " ".join(cmd)}


# ---------------------------------------------------------------------------------------------- comparison
CURVES = ("sigma_xx", "sigma_yy", "sigma_zz", "p")


def curves(run, steps):
    out = {c: [] for c in CURVES}
    for n in steps:
        sxx, syy, szz = run["rows"][n][:3]
        for c, v in zip(CURVES, (sxx, syy, szz, (sxx + syy + szz) / 3.0)):
            out[c].append(v)
    return out


def difference(a, b, scale):
    """RMS and max of a - b over the rows, divided by `scale` (the peak LAMMPS pressure)."""
    d = [x - y for x, y in zip(a, b)]
    return math.sqrt(sum(v * v for v in d) / len(d)) / scale, max(abs(v) for v in d) / scale


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grainlab", required=True, help="grainlab binary")
    ap.add_argument("--lmp", default=None, help="LAMMPS binary (default: lmp on PATH)")
    ap.add_argument("--mpirun", default=None, help="mpirun for the 2-rank run (default: mpirun on PATH)")
    ap.add_argument("--work", required=True, help="work folder (created; old runs in it are replaced)")
    ap.add_argument("--preset", default=os.path.join(ROOT, "assets", "bench", "dense_box.toml"),
                    help="box-job preset whose physics both codes run")
    ap.add_argument("--packing", default=None, help="packing file ('# N L', 'x y z r'); default: cut one with "
                    "make_packing.py from assets/bench/dense_10000.txt (--count, --radius-factor)")
    ap.add_argument("--count", type=int, default=1500, help="spheres of the generated packing")
    ap.add_argument("--radius-factor", type=float, default=0.98, help="radius factor of the generated packing")
    ap.add_argument("--wall-speed", type=float, default=0.5,
                    help="box.wall_speed of both codes, m/s (0: keep the preset's)")
    ap.add_argument("--volumetric-strain", type=float, default=0.0,
                    help="run until the walls have compressed the box by this volumetric strain (sets the steps)")
    ap.add_argument("--steps", type=int, default=3500, help="steps of the statistical phase (0: from "
                    "--volumetric-strain)")
    ap.add_argument("--interval", type=int, default=100, help="steps between compared rows")
    ap.add_argument("--physics-set", action="append", default=[], metavar="KEY=VALUE",
                    help="change the preset's physics in BOTH codes (e.g. contact.ball_ball.friction=0.3)")
    ap.add_argument("--grainlab-set", action="append", default=[], metavar="KEY=VALUE",
                    help="extra --set for grainlab ONLY (error injection: the test must then fail)")
    ap.add_argument("--lammps-command", action="append", default=[], metavar="CMD",
                    help="extra LAMMPS command before the run, in every LAMMPS run (error injection on the LAMMPS "
                         "side, e.g. 'atom_modify sort 100 0.0', which flips rolling histories on re-sorts)")
    ap.add_argument("--realisations", type=int, default=6,
                    help="statistical phase: packings run by BOTH codes, the given one and realisations-1 copies "
                         "with every sphere moved by a pseudo-random vector in [-a, a]^3 (a = --perturbation)")
    ap.add_argument("--perturbation", type=float, default=1e-9, help="a of --realisations, m")
    ap.add_argument("--two-ranks", action="store_true",
                    help="also run packing 0 in LAMMPS on 2 MPI ranks and report its difference to 1 rank (the "
                         "decomposition-only spread; off by default to keep the suite test short)")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time")
    ap.add_argument("--threads", type=int, default=1, help="grainlab threads per run")
    ap.add_argument("--sigmas", type=float, default=3.0,
                    help="tolerance = max(sigmas x standard error of the difference of the mean curves, floor)")
    ap.add_argument("--floor", type=float, default=0.01,
                    help="tolerance floor (legitimate formulation differences), fraction of the peak pressure")
    ap.add_argument("--max-tolerance", type=float, default=0.03,
                    help="fail when sigmas x standard error exceeds this (the case would no longer detect a "
                         "factor-2 error of a contact parameter); 0: no limit")
    ap.add_argument("--min-sliding", type=float, default=0.05,
                    help="fail unless at least this fraction of LAMMPS contact-frames is at the Coulomb limit "
                         "(0: report only)")
    ap.add_argument("--slip-stride", type=int, default=5, help="dump LAMMPS contacts every this many rows")
    ap.add_argument("--exact-steps", type=int, default=1000,
                    help="steps of the frictionless exact phase (0: skip it)")
    ap.add_argument("--no-statistical", action="store_true", help="run the exact phase only")
    ap.add_argument("--exact-interval", type=int, default=50, help="steps between rows of the exact phase")
    ap.add_argument("--exact-tolerance", type=float, default=1e-7,
                    help="exact phase: largest allowed stress difference, fraction of the peak pressure")
    ap.add_argument("--json", default=None, help="write the numbers to this file")
    args = ap.parse_args()

    args.lmp = args.lmp or shutil.which("lmp")
    if not args.lmp or not os.access(args.lmp, os.X_OK):
        print(SKIP_MESSAGE, flush=True)
        return SKIP
    args.mpirun = args.mpirun or shutil.which("mpirun")
    if not os.access(args.grainlab, os.X_OK):
        print(f"grainlab binary not found: {args.grainlab}", file=sys.stderr)
        return 2
    if args.realisations < 2:
        raise DriverError("--realisations must be at least 2 (the spread needs two runs per code)")
    args.work = os.path.abspath(args.work)  # grainlab resolves packing.file against the preset's folder
    os.makedirs(args.work, exist_ok=True)
    t_start = time.time()
    if args.wall_speed:
        args.physics_set = [f"box.wall_speed={args.wall_speed!r}"] + args.physics_set
    ph = read_physics(args.preset, args.physics_set)

    packing = args.packing
    if packing is None:
        packing = os.path.join(args.work, "packing.txt")
        subprocess.run([sys.executable, os.path.join(HERE, "make_packing.py"), "--source",
                        os.path.join(ROOT, "assets", "bench", "dense_10000.txt"), "--out", packing,
                        "--count", str(args.count), "--radius-factor", repr(args.radius_factor)], check=True)
    packing = os.path.abspath(packing)
    L, spheres = read_packing(packing)
    if args.steps > 0:
        steps = args.steps
    else:
        if not args.volumetric_strain > 0:
            raise DriverError("give --steps or --volumetric-strain")
        gap = L * (1.0 - (1.0 - args.volumetric_strain) ** (1.0 / 3.0))  # per axis
        steps = math.ceil(gap / (2.0 * abs(ph["wall_speed"]) * ph["dt"]))
    steps = args.interval * math.ceil(steps / args.interval)
    log(f"lammps_differential: {len(spheres)} spheres, edge {L:.6e} m, wall speed {ph['wall_speed']} m/s, "
        f"dt {ph['dt']:g} s, kn {ph['kn']:g}, ks {ph['ks']:g} N/m, mu {ph['mu']:g}, mu_r {ph['mu_r']:g}"
        + (f"; grainlab only: {' '.join(args.grainlab_set)}" if args.grainlab_set else ""))

    ok = True
    result = {"spheres": len(spheres), "edge_m": L, "grainlab_set": args.grainlab_set,
              "lammps_command": args.lammps_command}
    if args.exact_steps > 0:
        ok = exact_phase(args, packing, L, spheres, result) and ok
    if not args.no_statistical:
        ok = statistical_phase(args, ph, L, spheres, steps, result) and ok
    result["pass"] = ok
    result["wall_seconds"] = time.time() - t_start
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    log(f"lammps_differential: {'PASS' if ok else 'FAIL'} ({result['wall_seconds']:.1f} s)")
    return 0 if ok else 1


FRICTIONLESS = ["contact.ball_ball.friction=0.0", "contact.ball_ball.rolling_friction=0.0"]


def exact_phase(args, packing, L, spheres, result):
    """Frictionless (mu = mu_r = 0 in both codes): no tangential or rolling law, so none of their
    legitimate formulation differences; the codes differ only by round-off, which chaos needs a long time
    to amplify. The wall stress curves must agree to --exact-tolerance of the peak pressure."""
    sets = args.physics_set + FRICTIONLESS
    ph = read_physics(args.preset, sets)
    steps, interval = args.exact_steps, args.exact_interval
    log(f"exact phase: frictionless, {steps} steps, rows every {interval}")
    with ThreadPoolExecutor(max(1, args.jobs)) as pool:
        fg = pool.submit(run_grainlab, args, packing, os.path.join(args.work, "exact_grainlab"), steps, interval,
                         sets, args.grainlab_set)
        fl = pool.submit(run_lammps, args, ph, L, spheres, os.path.join(args.work, "exact_lammps"), "LAMMPS 1 rank",
                         1, steps, interval)
        g, l1 = fg.result(), fl.result()
    for r in (g, l1):
        log(f"  {r['name']}: {r['seconds']:.1f} s   ({r['command']})")
    rows = list(range(interval, steps + 1, interval))
    cg, cl = curves(g, rows), curves(l1, rows)
    scale = max(abs(v) for v in cl["p"])
    if not scale > 0:
        raise DriverError("exact phase: LAMMPS wall pressure stays zero (longer --exact-steps)")
    worst = max(difference(cg[c], cl[c], scale)[1] for c in CURVES)
    passed = worst <= args.exact_tolerance
    result["exact"] = {"steps": steps, "peak_pressure_Pa": scale, "max_difference": worst,
                       "tolerance": args.exact_tolerance, "pass": passed,
                       "seconds": {r["name"]: r["seconds"] for r in (g, l1)}}
    log(f"  peak LAMMPS pressure {scale:.6g} Pa; largest difference of sigma_xx, sigma_yy, sigma_zz, p over the "
        f"rows: {worst:.2e} of it (tolerance {args.exact_tolerance:.0e})  {'ok' if passed else 'FAIL'}")
    return passed


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values))


def statistical_phase(args, ph, L, spheres, steps, result):
    """Full physics (friction and rolling resistance), long enough for chaos. Both codes run the same
    ensemble of packings that differ only microscopically; the mean wall stress curves of the two ensembles
    must agree within the statistical error that the measured chaos spread implies (and a floor)."""
    K = args.realisations
    strain_v = 1.0 - ((L - 2.0 * ph["wall_speed"] * ph["dt"] * steps) / L) ** 3
    log(f"statistical phase: {steps} steps (volumetric strain {100 * strain_v:.2f} %), {K} packings in each code "
        f"(the given one and {K - 1} with every sphere moved by up to {args.perturbation:g} m)")
    packs = [spheres] + [perturbed(spheres, args.perturbation, k) for k in range(1, K)]
    files = []
    for k, sp in enumerate(packs):
        files.append(os.path.join(args.work, f"packing_{k}.txt"))
        write_packing(files[-1], L, sp)
    with ThreadPoolExecutor(max(1, args.jobs)) as pool:
        fut_g = [pool.submit(run_grainlab, args, files[k], os.path.join(args.work, f"grainlab_{k}"), steps,
                             args.interval, args.physics_set, args.grainlab_set) for k in range(K)]
        fut_l = [pool.submit(run_lammps, args, ph, L, packs[k], os.path.join(args.work, f"lammps_{k}"),
                             f"LAMMPS 1 rank, packing {k}", 1, steps, args.interval, k == 0) for k in range(K)]
        fut_2 = None
        if args.two_ranks and args.mpirun:
            fut_2 = pool.submit(run_lammps, args, ph, L, packs[0], os.path.join(args.work, "lammps_0_2ranks"),
                                "LAMMPS 2 ranks, packing 0", 2, steps, args.interval)
        G = [f.result() for f in fut_g]
        for k, r in enumerate(G):
            r["name"] = f"grainlab, packing {k}" + (" " + " ".join(args.grainlab_set) if args.grainlab_set else "")
        LM = [f.result() for f in fut_l]
        two = fut_2.result() if fut_2 else None
    if args.two_ranks and not args.mpirun:
        log("  mpirun not found: no 2-rank run")
    for r in G + LM + ([two] if two else []):
        log(f"  {r['name']}: {r['seconds']:.1f} s   ({r['command']})")

    rows = list(range(args.interval, steps + 1, args.interval))
    for r in G + LM + ([two] if two else []):
        missing = [n for n in rows if n not in r["rows"]]
        if missing:
            raise DriverError(f"{r['name']}: rows missing at steps {missing[:5]}")
    cG = [curves(r, rows) for r in G]
    cL = [curves(r, rows) for r in LM]
    n = len(rows)
    mean = lambda cs, c: [statistics.mean(x[c][i] for x in cs) for i in range(n)]
    sdev = lambda cs, c: [statistics.stdev(x[c][i] for x in cs) for i in range(n)]
    mL_p = mean(cL, "p")
    scale = max(abs(v) for v in mL_p)
    if not scale > 0:
        raise DriverError("LAMMPS wall pressure stays zero: nothing to compare (longer run or denser packing)")
    slip = LM[0]["slip"]
    fG = [c["p"][-1] for c in cG]
    fL = [c["p"][-1] for c in cL]
    st = {"steps": steps, "volumetric_strain": strain_v, "realisations": K, "perturbation_m": args.perturbation,
          "peak_pressure_Pa": scale, "physics": ph, "slip": slip,
          "final_p_Pa": {"grainlab": fG, "lammps": fL},
          "final_Z": {"grainlab": [r["rows"][steps][3] for r in G], "lammps": [r["rows"][steps][3] for r in LM]},
          "seconds": {r["name"]: r["seconds"] for r in G + LM + ([two] if two else [])}, "curves": {}}
    result["statistical"] = st
    with open(os.path.join(args.work, "curves.tsv"), "w") as f:
        f.write("# wall pressure p = (sigma_xx + sigma_yy + sigma_zz)/3, Pa; columns: step, grainlab mean, sd, "
                "LAMMPS mean, sd, then grainlab packings 0..K-1, LAMMPS packings 0..K-1"
                + (", LAMMPS 2 ranks packing 0" if two else "") + "\n")
        mG_p, sG_p, sL_p = mean(cG, "p"), sdev(cG, "p"), sdev(cL, "p")
        c2 = curves(two, rows) if two else None
        for i, step in enumerate(rows):
            vals = [mG_p[i], sG_p[i], mL_p[i], sL_p[i]] + [c["p"][i] for c in cG] + [c["p"][i] for c in cL]
            if c2:
                vals.append(c2["p"][i])
            f.write(f"{step} " + " ".join(f"{v:.10g}" for v in vals) + "\n")
    ok = True
    log(f"  peak LAMMPS mean pressure {scale:.6g} Pa; final p: grainlab {statistics.mean(fG):.6g} ± "
        f"{statistics.stdev(fG):.2g}, LAMMPS {statistics.mean(fL):.6g} ± {statistics.stdev(fL):.2g} Pa "
        f"(mean ± sd over the {K} packings)")
    log(f"  final Z: grainlab {statistics.mean(st['final_Z']['grainlab']):.4f}, "
        f"LAMMPS {statistics.mean(st['final_Z']['lammps']):.4f}")
    log(f"  LAMMPS packing 0: contacts at the Coulomb limit {100 * slip['sliding_fraction']:.2f} %, at the rolling "
        f"limit {100 * slip['rolling_limit_fraction']:.2f} % of {slip['contact_frames']} contact-frames")
    log("  curve     chaos sd  L0-Lk pairs         1 vs 2 ranks        G0-L0               | means G-L           "
        "std error  tolerance  verdict")
    log("                      (largest RMS / max, fractions of the peak pressure; the verdict compares the RMS of "
        "the means)")
    c2 = curves(two, rows) if two else None
    pair = lambda a, b: "{:.2e}/{:.2e}".format(*difference(a, b, scale))
    for c in CURVES:
        mG, mL, sG, sL = mean(cG, c), mean(cL, c), sdev(cG, c), sdev(cL, c)
        chaos = rms(sL) / scale                                   # spread of one LAMMPS realisation
        diff, diff_max = difference(mG, mL, scale)                # difference of the ensemble means
        se = math.sqrt(sum(a * a / K + b * b / K for a, b in zip(sG, sL)) / n) / scale
        lk = [difference(cL[0][c], cL[k][c], scale) for k in range(1, K)]
        lk_rms, lk_max = max(v[0] for v in lk), max(v[1] for v in lk)
        single, single_max = difference(cG[0][c], cL[0][c], scale)
        ranks, ranks_max = difference(cL[0][c], c2[c], scale) if two else (None, None)
        tol = max(args.sigmas * se, args.floor)
        passed = diff <= tol
        if args.max_tolerance > 0 and args.sigmas * se > args.max_tolerance:
            passed = False
            log(f"  FAIL: {c}: {args.sigmas:g} x standard error = {args.sigmas * se:.2e} exceeds --max-tolerance "
                f"{args.max_tolerance:.2e}: the case is too chaotic to detect a factor-2 error")
        ok = ok and passed
        st["curves"][c] = {"chaos_sd": chaos, "lammps_pairs_rms": lk_rms, "lammps_pairs_max": lk_max,
                           "one_vs_two_ranks_rms": ranks, "one_vs_two_ranks_max": ranks_max,
                           "packing0_grainlab_vs_lammps_rms": single, "packing0_grainlab_vs_lammps_max": single_max,
                           "mean_difference": diff, "mean_difference_max": diff_max, "standard_error": se,
                           "tolerance": tol, "pass": passed, "grainlab_sd": rms(sG) / scale}
        ranks_text = f"{ranks:.2e}/{ranks_max:.2e}" if two else "-"
        log(f"  {c:8s}  {chaos:.2e}  {lk_rms:.2e}/{lk_max:.2e}  {ranks_text:18s}  {single:.2e}/{single_max:.2e}"
            f"   | {diff:.2e}/{diff_max:.2e}  {se:.2e}   {tol:.2e}   {'ok' if passed else 'FAIL'}")
    if args.min_sliding > 0 and slip["sliding_fraction"] < args.min_sliding:
        ok = False
        log(f"  FAIL: only {100 * slip['sliding_fraction']:.2f} % of contact-frames slid "
            f"(--min-sliding {100 * args.min_sliding:.2f} %): the case does not exercise friction")
    st["pass"] = ok
    return ok


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (RuntimeError, DriverError, OSError, subprocess.CalledProcessError) as e:
        print(f"lammps_differential: error: {e}", file=sys.stderr, flush=True)
        sys.exit(2)
