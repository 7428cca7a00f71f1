#!/usr/bin/env bash
# Dense-box throughput case (bench/README.md): runs the whole `grainlab run` job R times at
# 1 and 2 threads, for 10k spheres and (if its packing exists) 100k spheres, and prints median / min /
# max of particle_steps_per_second and peak_resident_bytes (plus bytes per particle) from the run
# manifests; then runs the Google Benchmark programs and saves their JSON.
#
# usage: scripts/bench_dense_box.sh [-r REPEATS] [-t "THREADS..."] [--no-build] [--no-gbench] [--no-jobs]
#                                   [--gbench-args "ARGS"]
#   -r N            runs per case (default 5; env REPEATS)
#   -t "1 2"        thread counts (default "1 2"; env THREADS)
#   --no-build      use the binaries as they are (default: configure/build the release preset if needed)
#   --no-jobs       skip the whole-job runs        --no-gbench   skip the Google Benchmark programs
#   --gbench-args   extra arguments for every benchmark binary (e.g. "--benchmark_filter=Step")
# env: BUILD_DIR (default build/release; any other dir is built with `cmake --build`, not the preset),
#      GRAINLAB_BENCH_DATA (directory holding dense_100000.txt, which is not in the repository; searched
#      first, then assets/bench, then the project machines' data directory ../shared/bench),
#      RESULTS_DIR (default build/bench-results).
# Results: RESULTS_DIR/<UTC stamp>/{jobs.tsv,summary.txt,bench_*.json}. Exit status != 0 if any run failed.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

REPEATS="${REPEATS:-5}"
THREADS="${THREADS:-1 2}"
BUILD_DIR="${BUILD_DIR:-build/release}"
RESULTS_DIR="${RESULTS_DIR:-build/bench-results}"
DO_BUILD=1 DO_JOBS=1 DO_GBENCH=1
GBENCH_ARGS=""
while [ $# -gt 0 ]; do
  case "$1" in
    -r) REPEATS="$2"; shift 2 ;;
    -t) THREADS="$2"; shift 2 ;;
    --no-build) DO_BUILD=0; shift ;;
    --no-jobs) DO_JOBS=0; shift ;;
    --no-gbench) DO_GBENCH=0; shift ;;
    --gbench-args) GBENCH_ARGS="$2"; shift 2 ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) echo "bench_dense_box.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$REPEATS" in ''|*[!0-9]*|0) echo "bench_dense_box.sh: -r needs a positive integer" >&2; exit 2 ;; esac
command -v python3 >/dev/null || { echo "bench_dense_box.sh: python3 is required" >&2; exit 2; }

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
[ -x "$GRAINLAB" ] || { echo "bench_dense_box.sh: $GRAINLAB not built" >&2; exit 2; }

# ---- 100k packing: $GRAINLAB_BENCH_DATA, then assets/bench in the repo, then ../shared/bench (the data
# directory of the project's machines). Not found: the 100k case is skipped with a message.
LARGE=""
for d in "${GRAINLAB_BENCH_DATA:-}" "$ROOT/assets/bench" "$ROOT/../shared/bench"; do
  if [ -n "$d" ] && [ -f "$d/dense_100000.txt" ]; then LARGE="$(cd "$d" && pwd)/dense_100000.txt"; break; fi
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
} | tee "$OUT/summary.txt"

# ---- whole-job runs
if [ "$DO_JOBS" = 1 ]; then
  CASES=("10k|assets/bench/dense_box.toml|")
  if [ -n "$LARGE" ]; then
    CASES+=("100k|assets/bench/dense_box.toml|--set packing.file=$LARGE --set job.steps=500 --set job.warmup_steps=100")
  else
    echo "# dense_100000.txt not found (set GRAINLAB_BENCH_DATA to its directory, or put it in assets/bench; see bench/README.md): 100k case skipped" | tee -a "$OUT/summary.txt"
  fi
  printf 'case\tthreads\trun\tparticles\tparticle_steps_per_second\tpeak_resident_bytes\tfinal_Z\tneighbor_rebuilds\ttimed_seconds\n' > "$OUT/jobs.tsv"
  for c in "${CASES[@]}"; do
    IFS='|' read -r name config extra <<< "$c"
    for t in $THREADS; do
      for r in $(seq 1 "$REPEATS"); do
        dir="$TMP/$name-t$t-r$r"
        # shellcheck disable=SC2086  # $extra is a list of options
        if ! "$GRAINLAB" run "$config" --out "$dir" --threads "$t" --quiet $extra 2> "$TMP/stderr"; then
          echo "# FAILED: $name threads=$t run=$r: $(tail -n 3 "$TMP/stderr")" | tee -a "$OUT/summary.txt"
          FAILED=1
          continue
        fi
        python3 - "$dir/manifest.json" "$name" "$t" "$r" >> "$OUT/jobs.tsv" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
if m.get("status") != "finished":
    sys.exit("run not finished: " + str(m.get("exit_reason")))
print("\t".join(str(v) for v in (sys.argv[2], sys.argv[3], sys.argv[4], m["particles"], m["particle_steps_per_second"],
                                 m["peak_resident_bytes"], m.get("final_Z", "nan"), m.get("neighbor_rebuilds", "nan"),
                                 m.get("timed_seconds", "nan"))))
PY
        tail -n 1 "$OUT/jobs.tsv" | awk -F'\t' '{printf "  %-5s threads=%s run %s: %.4g particle-steps/s, peak RSS %.1f MiB\n", $1, $2, $3, $5, $6/1048576}'
      done
    done
  done
  python3 - "$OUT/jobs.tsv" <<'PY' | tee -a "$OUT/summary.txt"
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
  python3 - "$OUT" <<'PY' | tee -a "$OUT/summary.txt"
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
