#!/usr/bin/env bash
# The study end to end in one command (issue 23): the four triaxial cases (dense / medium-dense × 150 / 300 kPa),
# the oedometer and the simple-shear forecast as one sweep (assets/campaign/paper_campaign.toml) on the local pool,
# then one report, DIR/campaign.md, with every result beside the study's numbers, the wall time of each run and of
# the whole campaign, and the triaxial curves on one figure (grainlab compare). The plan sets sweep.rebalance: once
# the other runs are done, the pool moves the simple shear onto the freed CPU (checkpoint, restart with one more
# thread; results bitwise the same), so a moved run's wall time in the report is that of its last process.
#
# usage: scripts/paper_campaign.sh [--plan PLAN] [--out DIR] [--jobs N] [--threads N] [--emit slurm]
#   --plan   the campaign plan (default assets/campaign/paper_campaign.toml; quick_campaign.toml: test size)
#   --out    sweep directory (default: the plan's sweep.out, runs/paper_campaign)
#   --emit slurm   write the Slurm array instead of running (then rerun without --emit after the array to report;
#                  no rebalancing there: each array task keeps the CPUs Slurm gave it)
# A rerun resumes: finished runs are skipped, interrupted ones continue from their checkpoints.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
plan="$root/assets/campaign/paper_campaign.toml"
out="" jobs="" threads="" emit=""
while [ $# -gt 0 ]; do
  case "$1" in
    --plan) plan=$(realpath "$2"); shift 2 ;;
    --out) out=$(realpath -m "$2"); shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --emit) emit=$2; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "paper_campaign.sh: unknown option '$1' (allowed: --plan --out --jobs --threads --emit; see --help)" >&2; exit 2 ;;
  esac
done
grainlab="${GRAINLAB:-$root/build/release/grainlab}"
if [ ! -x "$grainlab" ]; then
  (cd "$root" && cmake --preset release >/dev/null && cmake --build --preset release --target grainlab)
fi
args=("$plan")
[ -n "$out" ] && args+=(--out "$out")
[ -n "$jobs" ] && args+=(--jobs "$jobs")
[ -n "$threads" ] && args+=(--threads "$threads")
if [ -n "$emit" ]; then exec "$grainlab" sweep "${args[@]}" --emit "$emit"; fi
# The sweep directory as the sweep resolves it (plan's sweep.out unless --out).
dir=$("$grainlab" sweep "${args[@]}" --print-dir)
start=$(date +%s.%N)
rc=0
"$grainlab" sweep "${args[@]}" || rc=$?
triaxial_runs=()
for m in "$dir"/runs/*/manifest.json; do
  grep -q '"job": "triaxial"' "$m" && grep -q '"status": "finished"' "$m" && triaxial_runs+=("$(dirname "$m")")
done
if [ ${#triaxial_runs[@]} -gt 0 ]; then "$grainlab" compare "${triaxial_runs[@]}" --out "$dir" >/dev/null; fi
end=$(date +%s.%N)
/usr/bin/python3 "$root/scripts/campaign_report.py" "$dir" --wall-seconds "$(awk "BEGIN { print $end - $start }")"
exit "$rc"
