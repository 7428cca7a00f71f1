#!/usr/bin/env bash
# ctest paper_campaign_quick: scripts/paper_campaign.sh on the test-size plan (assets/campaign/quick_campaign.toml:
# a ~1,000-grain triaxial to 5 %, the small oedometer, the tiny simple shear; about a minute on 2 cores) and the
# report's numbers against the runs' manifests: every run finished, the total wall time stated, the triaxial peak q
# and the simple shear's peak stress ratio as the manifests give them, every oedometer stage listed.
# usage: tests/scripts/campaign_test.sh GRAINLAB_BINARY WORK_DIR
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
work=$2
rm -rf "$work"
GRAINLAB=$(realpath "$1") "$root/scripts/paper_campaign.sh" --plan "$root/assets/campaign/quick_campaign.toml" \
  --out "$work" > "$work.log" 2>&1 || { echo "paper_campaign_quick: FAIL: the campaign failed:"; cat "$work.log"; exit 1; }
/usr/bin/python3 - "$work" <<'PY'
import json, os, re, sys
work = sys.argv[1]
text = open(os.path.join(work, "campaign.md")).read()
fail = []
def need(cond, what):
    if not cond: fail.append(what)
need("3 runs, 3 finished" in text, "the report does not say 3 runs, 3 finished")
need(re.search(r"\*\*Total wall time [0-9]+ min [0-9]+ s\*\* \([0-9]+ s", text), "no total wall time")
m = lambda name: json.load(open(os.path.join(work, "runs", name, "manifest.json")))
tx, ss, oe = m("triaxial"), m("simple_shear"), m("oedometer")
need(f"| {tx['peak_q'] * 1e-3:.0f} | {tx['peak_axial_strain'] * 100:.1f} % |" in text, "triaxial peak q / strain not as in its manifest")
need(f"{ss['peak_stress_ratio']:.3f} at {ss['peak_gamma'] * 100:.1f} %" in text, "simple shear peak ratio not as in its manifest")
stages = [k for k in oe if re.fullmatch(r"stage[0-9]+_target", k)]
need(len(stages) == 4, f"{len(stages)} oedometer stages in the manifest, expected 4")
for k in stages:
    n = k[5:].split("_")[0]
    need(f"| {n} | {oe[k] * 1e-3:.1f} | {oe['stage' + n + '_sigma_a'] * 1e-3:.1f} |" in text, f"oedometer stage {n} missing")
need(os.path.isfile(os.path.join(work, "compare_triaxial.png")), "no compare_triaxial.png")
for f in fail: print("paper_campaign_quick: FAIL:", f)
if fail: sys.exit(1)
print("paper_campaign_quick: report matches the 3 runs' manifests")
PY
