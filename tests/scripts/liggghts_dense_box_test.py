#!/usr/bin/python3
"""scripts/liggghts_dense_box.py and the --peer checks of scripts/bench_dense_box.sh, in a few seconds.

The generator writes the dense-box deck for 10 + 50 steps on dense_10000.txt, LIGGGHTS runs it on one rank,
and the result line must report the 10,000 spheres and 50 timed steps and a final coordination number
within 0.005 of grainlab's box job after the same 60 steps (same packing, geometry and normal law: a
diameter scaled by 0.95 gives Z = 0.001, a doubled kn 5.84; friction and rolling hardly act in 60 steps,
the 4,500-step Z of bench/README.md covers them). Bad input to the generator and the parser, and a missing
LIGGGHTS binary for the bench script, must exit 2 with a message.

usage: liggghts_dense_box_test.py --grainlab BIN --work DIR. Exit 0 pass, 1 fail, 77 skipped (no liggghts).
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GENERATOR = os.path.join(ROOT, "scripts", "liggghts_dense_box.py")
PRESET = os.path.join(ROOT, "assets", "bench", "dense_box.toml")
SETS = ["--set", "job.steps=60", "--set", "job.warmup_steps=10"]
Z_TOLERANCE = 0.005  # observed difference 0.0014 (chaos and the two codes' start-up conventions)

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    if not ok:
        failures.append(what)


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--grainlab", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    liggghts, mpirun = shutil.which("liggghts") or "/usr/bin/liggghts", shutil.which("mpirun")
    if not os.access(liggghts, os.X_OK) or not mpirun:
        print("skipped: liggghts or mpirun not found: install the Debian package liggghts (scripts/install-deps.sh)")
        return 77
    shutil.rmtree(args.work, ignore_errors=True)
    deck = os.path.join(args.work, "deck")

    # bad input: exit 2 and a message naming what is wrong
    p = run([GENERATOR, "write", "--out", deck, "--preset", PRESET, "--set", "job.warmup_steps=0"])
    check(p.returncode == 2 and "job.warmup_steps" in p.stderr, "warm-up 0 rejected: " + p.stderr.strip())
    p = run([GENERATOR, "write", "--out", deck, "--preset", PRESET, "--set", "contact.ball_ball.kn"])
    check(p.returncode == 2 and "KEY=VALUE" in p.stderr, "--set without '=' rejected: " + p.stderr.strip())
    os.makedirs(args.work, exist_ok=True)
    empty = os.path.join(args.work, "empty.log")
    open(empty, "w").close()
    p = run([GENERATOR, "result", empty])
    check(p.returncode == 2 and "Loop time" in p.stderr, "log without runs rejected: " + p.stderr.strip())
    env = dict(os.environ, LIGGGHTS_BIN=os.path.join(args.work, "no-such-liggghts"))
    p = run([os.path.join(ROOT, "scripts", "bench_dense_box.sh"), "--peer", "liggghts", "--no-build"], env=env)
    check(p.returncode == 2 and "liggghts" in p.stderr and "install-deps.sh" in p.stderr,
          "bench script without the binary: exit 2 naming liggghts and install-deps.sh: " + p.stderr.strip())

    # the deck, run by LIGGGHTS
    p = run([GENERATOR, "write", "--out", deck, "--preset", PRESET] + SETS)
    check(p.returncode == 0 and p.stdout.split() == ["10000", "10", "50"], "deck written: " + (p.stdout + p.stderr).strip())
    if p.returncode != 0:
        return 1
    lig = os.path.join(args.work, "liggghts")
    os.makedirs(lig)
    env = dict(os.environ)
    if os.getuid() == 0:
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    p = run([mpirun, "-np", "1", "--bind-to", "none", liggghts, "-in", os.path.join(deck, "in.liggghts"), "-echo", "none",
             "-screen", "screen.txt", "-log", "log.txt"], cwd=lig, env=env, timeout=120)
    check(p.returncode == 0, "LIGGGHTS ran the deck (exit %d) %s" % (p.returncode, p.stderr.strip()[-500:]))
    p = run([GENERATOR, "result", os.path.join(lig, "log.txt")])
    check(p.returncode == 0, "result parsed: " + (p.stdout + p.stderr).strip())
    if p.returncode != 0:
        return 1
    particles, speed, z, seconds, steps, ranks = p.stdout.split("\t")
    check(int(particles) == 10000 and int(steps) == 50 and int(ranks) == 1, "10000 spheres, 50 timed steps, 1 rank")
    check(float(speed) > 0 and abs(float(speed) * float(seconds) - 10000 * 50) < 1e-6 * 10000 * 50,
          "particle-steps/s = N x steps / Loop time")

    out = os.path.join(args.work, "grainlab")
    p = run([args.grainlab, "run", PRESET, "--out", out, "--threads", "1", "--quiet"] + SETS)
    check(p.returncode == 0, "grainlab box job ran: " + p.stderr.strip()[-500:])
    if p.returncode != 0:
        return 1
    z_grainlab = json.load(open(os.path.join(out, "manifest.json")))["final_Z"]
    check(abs(float(z) - z_grainlab) <= Z_TOLERANCE,
          "final Z after 60 steps: LIGGGHTS %s, grainlab %.4f (tolerance %g)" % (z, z_grainlab, Z_TOLERANCE))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
