#!/usr/bin/env bash
# Dense-box throughput case (bench/README.md): runs the whole `grainlab run` job R times at
# 1 and 2 threads, for 10k spheres and (if its packing exists) 100k spheres, and prints median / min /
# max of particle_steps_per_second and peak_resident_bytes (plus bytes per particle) from the run
# manifests; then runs the Google Benchmark programs and saves their JSON. With --peer liggghts, LIGGGHTS
# 3.8 runs the same case on the same packing right after each grainlab run (1 MPI rank per thread), and the
# summary adds both codes' medians and their ratio.
#
# usage: scripts/bench_dense_box.sh [-r REPEATS] [-t "THREADS..."] [-c "CASES..."] [--peer liggghts]
#                                   [--no-build] [--no-gbench] [--no-jobs] [--gbench-args "ARGS"]
#   -r N            runs per case (default 5; env REPEATS); runs go repeat by repeat, each repeat through
#                   every thread count (and the peer after each grainlab run), so load drifts hit all alike
#   -t "1 2"        thread counts (default "1 2"; env THREADS); for the peer, MPI ranks
#   -c "10k 100k"   cases of the whole-job runs (default both; 100k is skipped with a message when its
#                   packing is missing, unless asked for here)
#   --peer liggghts also run LIGGGHTS on each case (scripts/liggghts_dense_box.py writes its input from the
#                   same config and packing); needs the Debian package liggghts (scripts/install-deps.sh)
#   --no-build      use the binaries as they are (default: configure/build the release preset if needed)
#   --no-jobs       skip the whole-job runs        --no-gbench   skip the Google Benchmark programs
#   --gbench-args   extra arguments for every benchmark binary (e.g. "--benchmark_filter=Step")
# env: BUILD_DIR (default build/release; any other dir is built with `cmake --build`, not the preset),
#      GRAINLAB_BENCH_DATA (directory holding dense_100000.txt, which is not in the repository; searched
#      first, then assets/bench, then the project machines' data directory ../shared/bench),
#      RESULTS_DIR (default build/bench-results), LIGGGHTS_BIN (default /usr/bin/liggghts, else liggghts
#      on PATH), MPIRUN (default mpirun; ranks are pinned with --bind-to core).
# Results: RESULTS_DIR/<UTC stamp>/{jobs.tsv,peer.tsv,summary.txt,bench_*.json}. Exit status 2 on bad
# arguments or a missing program, != 0 if any run failed.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PYTHON=/usr/bin/python3

die() { echo "bench_dense_box.sh: $*" >&2; exit 2; }
REPEATS="${REPEATS:-5}"
THREADS="${THREADS:-1 2}"
BUILD_DIR="${BUILD_DIR:-build/release}"
RESULTS_DIR="${RESULTS_DIR:-build/bench-results}"
DO_BUILD=1 DO_JOBS=1 DO_GBENCH=1
GBENCH_ARGS="" PEER="" CASE_NAMES="10k 100k" CASES_GIVEN=0
while [ $# -gt 0 ]; do
  case "$1" in
    -r|-t|-c|--peer|--gbench-args) [ $# -ge 2 ] || die "$1 needs a value (see --help)" ;;
  esac
  case "$1" in
    -r) REPEATS="$2"; shift 2 ;;
    -t) THREADS="$2"; shift 2 ;;
    -c) CASE_NAMES="$2"; CASES_GIVEN=1; shift 2 ;;
    --peer) PEER="$2"; shift 2 ;;
    --no-build) DO_BUILD=0; shift ;;
    --no-jobs) DO_JOBS=0; shift ;;
    --no-gbench) DO_GBENCH=0; shift ;;
    --gbench-args) GBENCH_ARGS="$2"; shift 2 ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
case "$REPEATS" in ''|*[!0-9]*|0) die "-r needs a positive integer, got '$REPEATS'" ;; esac
[ -n "${THREADS// /}" ] || die "-t needs at least one thread count"
for t in $THREADS; do
  case "$t" in ''|*[!0-9]*|0) die "-t needs positive integers, got '$t' in '$THREADS'" ;; esac
done
[ -n "${CASE_NAMES// /}" ] || die "-c needs at least one case (10k, 100k)"
for c in $CASE_NAMES; do
  case "$c" in 10k|100k) ;; *) die "-c: unknown case '$c' (allowed: 10k, 100k)" ;; esac
done
[ -x "$PYTHON" ] || die "$PYTHON is required"

# ---- peer code: checked before any build so that a missing program fails at once
if [ -n "$PEER" ]; then
  [ "$PEER" = liggghts ] || die "--peer: unknown peer '$PEER' (allowed: liggghts)"
  [ "$DO_JOBS" = 1 ] || die "--peer runs beside the whole-job runs: drop --no-jobs"
  LIGGGHTS="${LIGGGHTS_BIN:-}"
  if [ -z "$LIGGGHTS" ]; then
    if [ -x /usr/bin/liggghts ]; then LIGGGHTS=/usr/bin/liggghts; else LIGGGHTS="$(command -v liggghts || true)"; fi
  fi
  if [ -z "$LIGGGHTS" ] || [ ! -x "$LIGGGHTS" ]; then
    die "--peer liggghts: no LIGGGHTS binary (${LIGGGHTS:-/usr/bin/liggghts, liggghts on PATH}): install the Debian package liggghts (scripts/install-deps.sh), or set LIGGGHTS_BIN to the binary"
  fi
  MPIRUN="${MPIRUN:-mpirun}"
  command -v "$MPIRUN" >/dev/null ||
    die "--peer liggghts: '$MPIRUN' not found: install Open MPI with the Debian package liggghts (scripts/install-deps.sh), or set MPIRUN"
fi

# ---- build
GRAINLAB="$BUILD_DIR/grainlab"
BENCHES=(bench_neighbor bench_contact bench_step)
if [ "$DO_BUILD" = 1 ]; then
  if [ "$BUILD_DIR" = build/release ]; then
    [ -f build/release/CMakeCache.txt ] || cmake --preset release
    cmake --build --preset release
  else
    [ -f "$BUILD_DIR/CMakeCache.txt" ] || cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release
    cmake --build "$BUILD_DIR" -j2
  fi
fi
[ -x "$GRAINLAB" ] || die "$GRAINLAB not built"

# ---- 100k packing: $GRAINLAB_BENCH_DATA, then assets/bench in the repo, then ../shared/bench (the data
# directory of the project's machines). Not found: the 100k case is skipped with a message.
LARGE=""
for d in "${GRAINLAB_BENCH_DATA:-}" "$ROOT/assets/bench" "$ROOT/../shared/bench"; do
  if [ -n "$d" ] && [ -f "$d/dense_100000.txt" ]; then LARGE="$(cd "$d" && pwd)/dense_100000.txt"; break; fi
done

# Cases: name | grainlab config | options for both codes (grainlab's --set; the peer's input is written from
# the same config and options).
CASES=() SKIPPED=""
for c in $CASE_NAMES; do
  case "$c" in
    10k) CASES+=("10k|assets/bench/dense_box.toml|") ;;
    100k)
      if [ -n "$LARGE" ]; then
        CASES+=("100k|assets/bench/dense_box.toml|--set packing.file=$LARGE --set job.steps=500 --set job.warmup_steps=100")
      else
        SKIPPED="# dense_100000.txt not found (set GRAINLAB_BENCH_DATA to its directory, or put it in assets/bench; see bench/README.md)"
        [ "$CASES_GIVEN" = 0 ] || die "-c 100k: ${SKIPPED#\# }"
        SKIPPED="$SKIPPED: 100k case skipped"
      fi ;;
  esac
done

STAMP="$(date -u +%Y%m%dT%H%M%SZ)"
OUT="$RESULTS_DIR/$STAMP"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
TMP="$(mktemp -d "${TMPDIR:-/tmp}/grainlab-bench.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
FAILED=0

{
  echo "# grainlab dense-box benchmark, $STAMP"
  echo "# host: $(uname -n), $(nproc) CPUs, $("$GRAINLAB" --version 2>/dev/null || echo grainlab)"
  echo "# commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)$(git diff --quiet 2>/dev/null || echo ' (working tree modified)')"
  echo "# load average: $(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo unknown)"
  [ -z "$PEER" ] || echo "# peer: $LIGGGHTS ($(dpkg-query -W -f='${Package} ${Version}' liggghts 2>/dev/null || echo 'version unknown')), $MPIRUN -np T --bind-to core"
  [ -z "$SKIPPED" ] || echo "$SKIPPED"
} | tee "$OUT/summary.txt"

# One LIGGGHTS run in its own directory; prints the result line of scripts/liggghts_dense_box.py.
MPI_ENV=(env)
[ "$(id -u)" != 0 ] || MPI_ENV+=(OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1)
run_liggghts() {  # deck_dir run_dir ranks
  mkdir -p "$2"
  # the screen goes to a file: Debian's LIGGGHTS 3.8 crashes reading STL meshes with -screen none
  (cd "$2" && "${MPI_ENV[@]}" "$MPIRUN" -np "$3" --bind-to core "$LIGGGHTS" -in "$1/in.liggghts" -echo none \
     -screen screen.txt -log log.txt > mpirun.txt 2>&1) &&
    "$PYTHON" scripts/liggghts_dense_box.py result "$2/log.txt"
}

# ---- whole-job runs
if [ "$DO_JOBS" = 1 ]; then
  printf 'case\tthreads\trun\tparticles\tparticle_steps_per_second\tpeak_resident_bytes\tfinal_Z\tneighbor_rebuilds\ttimed_seconds\n' > "$OUT/jobs.tsv"
  [ -z "$PEER" ] || printf 'case\tranks\trun\tparticles\tparticle_steps_per_second\tfinal_Z\tloop_seconds\ttimed_steps\tranks_reported\n' > "$OUT/peer.tsv"
  for c in "${CASES[@]}"; do
    IFS='|' read -r name config extra <<< "$c"
    deck=""
    if [ -n "$PEER" ]; then
      deck="$TMP/liggghts-$name"
      # shellcheck disable=SC2086  # $extra is a list of options
      if ! "$PYTHON" scripts/liggghts_dense_box.py write --out "$deck" --preset "$config" $extra > /dev/null 2> "$TMP/stderr"; then
        echo "# FAILED: liggghts input for $name: $(tail -n 3 "$TMP/stderr")" | tee -a "$OUT/summary.txt"
        FAILED=1 deck=""
      fi
    fi
    # repeat by repeat, every thread count, the peer right after grainlab: load drifts hit every column alike
    for r in $(seq 1 "$REPEATS"); do
      for t in $THREADS; do
        dir="$TMP/$name-t$t-r$r"
        # shellcheck disable=SC2086  # $extra is a list of options
        if ! "$GRAINLAB" run "$config" --out "$dir" --threads "$t" --quiet $extra 2> "$TMP/stderr" ||
           ! "$PYTHON" - "$dir/manifest.json" "$name" "$t" "$r" >> "$OUT/jobs.tsv" 2>> "$TMP/stderr" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
if m.get("status") != "finished":
    sys.exit("run not finished: " + str(m.get("exit_reason")))
print("\t".join(str(v) for v in (sys.argv[2], sys.argv[3], sys.argv[4], m["particles"], m["particle_steps_per_second"],
                                 m["peak_resident_bytes"], m.get("final_Z", "nan"), m.get("neighbor_rebuilds", "nan"),
                                 m.get("timed_seconds", "nan"))))
PY
        then
          echo "# FAILED: $name threads=$t run=$r: $(tail -n 3 "$TMP/stderr")" | tee -a "$OUT/summary.txt"
          FAILED=1
        else
          tail -n 1 "$OUT/jobs.tsv" | awk -F'\t' '{printf "  %-5s threads=%s run %s: %.4g particle-steps/s, peak RSS %.1f MiB, Z %.4f\n", $1, $2, $3, $5, $6/1048576, $7}'
        fi
        [ -n "$deck" ] || continue
        pdir="$TMP/$name-liggghts-n$t-r$r"
        if line="$(run_liggghts "$deck" "$pdir" "$t" 2> "$TMP/stderr")"; then
          printf '%s\t%s\t%s\t%s\n' "$name" "$t" "$r" "$line" >> "$OUT/peer.tsv"
          tail -n 1 "$OUT/peer.tsv" | awk -F'\t' '{printf "  %-5s ranks=%s   run %s: %.4g particle-steps/s (LIGGGHTS), Z %.4f\n", $1, $2, $3, $5, $6}'
        else
          why="$(cat "$TMP/stderr"; grep -h -m 3 -i 'error' "$pdir/log.txt" "$pdir/screen.txt" "$pdir/mpirun.txt" 2>/dev/null || true)"
          echo "# FAILED: liggghts $name ranks=$t run=$r (files in $pdir are removed at exit): $(echo "$why" | tail -n 3)" | tee -a "$OUT/summary.txt"
          FAILED=1
        fi
      done
    done
  done
  "$PYTHON" - "$OUT/jobs.tsv" <<'PY' | tee -a "$OUT/summary.txt"
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
cases = {}
for r in rows:
    cases.setdefault((r["case"], int(r["threads"])), []).append(r)
print()
print("%-5s %7s %4s | %-32s | %-30s | %8s | %6s" % ("case", "threads", "runs", "particle-steps/s  median [min, max]",
                                                  "peak RSS MiB  median [min, max]", "B/part.", "Z end"))
base = {}
for (name, t), rs in sorted(cases.items(), key=lambda kv: (int(kv[0][0].rstrip("k")), kv[0][1])):
    ps = [float(r["particle_steps_per_second"]) for r in rs]
    rss = [float(r["peak_resident_bytes"]) for r in rs]
    n = float(rs[0]["particles"])
    med = statistics.median(ps)
    base.setdefault(name, med if t == 1 else None)
    speedup = "" if t == 1 or not base.get(name) else "  (x%.2f vs 1 thread)" % (med / base[name])
    print("%-5s %7d %4d | %9.4g [%9.4g, %9.4g] | %8.1f [%8.1f, %8.1f] | %8.0f | %6.3f%s" % (
        name, t, len(rs), med, min(ps), max(ps), statistics.median(rss) / 2**20, min(rss) / 2**20, max(rss) / 2**20,
        statistics.median(rss) / n, float(rs[-1]["final_Z"]), speedup))
PY
  if [ -n "$PEER" ]; then
    "$PYTHON" - "$OUT/jobs.tsv" "$OUT/peer.tsv" <<'PY' | tee -a "$OUT/summary.txt"
import csv, statistics, sys
def load(path, threads):
    return {(r["case"], int(r[threads]), int(r["run"])): r for r in csv.DictReader(open(path), delimiter="\t")}
g, l = load(sys.argv[1], "threads"), load(sys.argv[2], "ranks")
speed = lambda rows, k: float(rows[k]["particle_steps_per_second"])
med = lambda v: statistics.median(v) if v else float("nan")
print()
print("grainlab vs LIGGGHTS, same packing, runs interleaved (threads = LIGGGHTS MPI ranks); particle-steps/s medians;")
print("ratio = grainlab / LIGGGHTS (> 1: grainlab faster): of the medians, and median [min, max] of the per-run ratios")
print("%-5s %7s %4s %4s | %10s %10s | %6s | %-24s | %7s %7s" % ("case", "threads", "runs", "lig.", "grainlab", "LIGGGHTS",
      "ratio", "per-run ratio [min, max]", "Z grl.", "Z lig."))
for case, t in sorted({k[:2] for k in list(g) + list(l)}, key=lambda k: (int(k[0].rstrip("k")), k[1])):
    gk = [k for k in g if k[:2] == (case, t)]
    lk = [k for k in l if k[:2] == (case, t)]
    gm, lm = med([speed(g, k) for k in gk]), med([speed(l, k) for k in lk])
    pairs = [speed(g, k) / speed(l, k) for k in gk if k in l]
    spread = "%6.3f [%6.3f, %6.3f]" % (med(pairs), min(pairs), max(pairs)) if pairs else "no pairs"
    print("%-5s %7d %4d %4d | %10.4g %10.4g | %6.3f | %-24s | %7.4f %7.4f" % (
        case, t, len(gk), len(lk), gm, lm, gm / lm if lm else float("nan"), spread,
        med([float(g[k]["final_Z"]) for k in gk]), med([float(l[k]["final_Z"]) for k in lk])))
PY
  fi
fi

# ---- Google Benchmark programs
if [ "$DO_GBENCH" = 1 ]; then
  # The binaries look for the packings themselves (GRAINLAB_BENCH_DATA, then assets/bench, then ../shared/bench).
  for b in "${BENCHES[@]}"; do
    exe="$BUILD_DIR/bench/$b"
    if [ ! -x "$exe" ]; then
      echo "# $exe not built (GRAINLAB_BUILD_BENCH=OFF?): skipped" | tee -a "$OUT/summary.txt"
      continue
    fi
    echo
    echo "== $b"
    # shellcheck disable=SC2086
    if ! "$exe" --benchmark_format=console --benchmark_out="$OUT/$b.json" --benchmark_out_format=json $GBENCH_ARGS; then
      echo "# FAILED: $b" | tee -a "$OUT/summary.txt"
      FAILED=1
    fi
  done
  "$PYTHON" - "$OUT" <<'PY' | tee -a "$OUT/summary.txt"
import glob, json, os, sys
files = sorted(glob.glob(os.path.join(sys.argv[1], "bench_*.json")))
if files:
    print()
    print("%-62s %12s %14s" % ("Google Benchmark (real time)", "time/iter", "items/s"))
for f in files:
    try:
        d = json.load(open(f))
    except ValueError:
        continue
    for b in d.get("benchmarks", []):
        if b.get("error_occurred"):
            print("%-62s %s" % (b["name"], "skipped: " + b.get("error_message", "")))
            continue
        print("%-62s %9.4g %-2s %14.4g" % (b["name"], b["real_time"], b["time_unit"], b.get("items_per_second", float("nan"))))
PY
fi

echo
echo "results: $OUT"
exit "$FAILED"
