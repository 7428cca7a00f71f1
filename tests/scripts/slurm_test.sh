#!/usr/bin/env bash
# ctest slurm_real: the Slurm array that `grainlab sweep --emit slurm` writes, submitted to a real single-node
# Slurm (Debian's slurmctld + slurmd, auth/none, test-local ports; scripts/slurm-local-test.sh) and checked
# against the same plan run by the local pool: every task ran under Slurm (its %x_%a.out exists), collect.tsv
# lists every run as finished, and each run's series.tsv is byte-identical to the local pool's.
# Skips (exit 77) with a message when not root or when the Slurm daemons are not installed.
# usage: tests/scripts/slurm_test.sh GRAINLAB_BINARY WORK_DIR
set -euo pipefail
grainlab=$(realpath "$1")
work=$2
root=$(cd "$(dirname "$0")/../.." && pwd)
if [ "$(id -u)" != 0 ]; then echo "slurm_real: SKIP: slurmd must run as root (this is uid $(id -u))"; exit 77; fi
for b in slurmctld slurmd sbatch squeue sinfo; do
  command -v "$b" >/dev/null || { echo "slurm_real: SKIP: $b not installed (scripts/install-deps.sh installs slurmctld slurmd slurm-client)"; exit 77; }
done
rm -rf "$work"
mkdir -p "$work"
cp "$root/assets/bench/dense_10000.txt" "$work/packing.txt"
sed -e 's/^steps = .*/steps = 300/' -e 's/^warmup_steps = .*/warmup_steps = 10/' -e 's/^file = .*/file = "packing.txt"/' \
  "$root/assets/bench/dense_box.toml" > "$work/box.toml"
cat > "$work/plan.toml" <<'TOML'
[sweep]
config = "box.toml"
design = "grid"
name = "slurm_box"
jobs = 2
threads = 1
[sweep.parameters.mu]
key = "contact.ball_ball.friction"
values = [0.3, 0.5]
[sweep.parameters.v]
key = "box.wall_speed"
values = [0.02, 0.05]
TOML
"$grainlab" sweep "$work/plan.toml" --out "$work/local" --quiet
"$grainlab" sweep "$work/plan.toml" --out "$work/slurm" --emit slurm
bash "$root/scripts/slurm-local-test.sh" "$work/slurm" > "$work/slurm-local-test.log" 2>&1 || {
  echo "slurm_real: FAIL: scripts/slurm-local-test.sh failed:"; cat "$work/slurm-local-test.log"; exit 1; }
fail=0
runs=$(ls -d "$work"/local/runs/*/ | wc -l)
[ "$runs" = 4 ] || { echo "slurm_real: FAIL: $runs local runs, expected 4"; fail=1; }
for d in "$work"/local/runs/*/; do
  name=$(basename "$d")
  if ! cmp -s "$d/series.tsv" "$work/slurm/runs/$name/series.tsv"; then
    echo "slurm_real: FAIL: runs/$name/series.tsv differs between the local pool and Slurm"; fail=1
  fi
done
outs=$(ls "$work"/slurm/slurm/slurm_box_[0-9]*.out 2>/dev/null | wc -l)
[ "$outs" = 4 ] || { echo "slurm_real: FAIL: $outs Slurm task logs (slurm/slurm_box_<i>.out), expected 4"; fail=1; }
finished=$(grep -c "finished" "$work/slurm/collect.tsv" || true)
[ "$finished" = 4 ] || { echo "slurm_real: FAIL: collect.tsv lists $finished finished runs, expected 4:"; cat "$work/slurm/collect.tsv"; fail=1; }
[ "$fail" = 0 ] && echo "slurm_real: 4 array tasks ran under Slurm (slurmd $(dpkg-query -W -f="${Version}" slurmd 2>/dev/null)), series identical to the local pool"
exit "$fail"
