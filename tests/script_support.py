"""What the Python tests of the suite share (as tests/test_support.hpp for the Catch2 ones): checks that are
counted and printed, running grainlab, and the small box job over a lattice packing.
Imported by tests/tables/read_tables.py and tests/grainlearning/grainlearning_layout.py."""
import argparse
import os
import random
import shutil
import subprocess
import sys


class Checks:
    """Every check printed as `ok` / `FAIL`; finish() gives the exit code (0 all passed, 1 some failed)."""

    def __init__(self):
        self.failures = []

    def __call__(self, ok, what):
        if not ok:
            self.failures.append(what)
        print(("ok    " if ok else "FAIL  ") + what)

    def finish(self, name):
        if self.failures:
            print(f"{name}: {len(self.failures)} check(s) failed")
            return 1
        print(f"{name}: all checks passed")
        return 0


def arguments(*extra):
    """--grainlab BIN --work DIR and the `extra` options (all required); DIR is emptied, made absolute."""
    ap = argparse.ArgumentParser()
    for name in ("--grainlab", "--work") + extra:
        ap.add_argument(name, required=True)
    a = ap.parse_args()
    a.work = os.path.abspath(a.work)
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    return a


def run(cmd):
    """Run a command; a non-zero exit ends the test with its output."""
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"FAIL: {' '.join(cmd)} exited {r.returncode}\n{r.stdout}\n{r.stderr}")
    return r


def write_lattice_packing(path, m, seed=99):
    """m³ balls of radius ~1 mm (±2 %) on a lattice of spacing 2.02 mm, centres jittered by 10 µm (the packing
    file format of the box job: `# N L` then `x y z r`, m)."""
    rng = random.Random(seed)
    r0, a = 1.0e-3, 2.02e-3
    u = lambda: rng.uniform(-1.0, 1.0)
    with open(path, "w") as f:
        f.write(f"# {m ** 3} {m * a!r}\n")
        for i in range(m):
            for j in range(m):
                for k in range(m):
                    x, y, z = ((c + 0.5) * a + 0.01 * r0 * u() for c in (i, j, k))
                    f.write(f"{x!r} {y!r} {z!r} {r0 * (1.0 + 0.02 * u())!r}\n")


def box_config(steps, series_interval):
    """A box job over `packing.txt` next to it: frictional rrlinear balls, walls moving in at 0.05 m/s, Δt = 1e-7 s."""
    return (f'[job]\nkind = "box"\nsteps = {steps}\nwarmup_steps = 10\n'
            '[packing]\nfile = "packing.txt"\ndensity = 2650.0\n[box]\nwall_speed = 0.05\n'
            '[timestep]\nmode = "fixed"\nvalue = 1.0e-7\n[damping]\nlocal = 0.0\n[neighbor]\nskin = 2.0e-6\n'
            '[contact.ball_ball]\nmodel = "rrlinear"\nkn = 1.0e5\nks = 2.0e4\nfriction = 0.42\nrolling_friction = 0.36\n'
            '[contact.ball_wall]\nmodel = "linear"\nkn = 1.0e5\nks = 2.0e4\nfriction = 0.2\n'
            f'[output]\nseries_interval = {series_interval}\n')
