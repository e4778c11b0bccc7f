#!/usr/bin/env bash
# tools/same-bits.sh BIN OUT [quick|full]: the deterministic outputs of the ovi binary BIN
# (runs, config runs, tabular summaries, a sweep and its report; with `full` also
# `reproduce gym-grid --seeds 1` and `reproduce size-scaling --seeds 2`), records stripped of
# wall_s/setup_s/settings and sorted, for "same bits" checks: run it with the binary before and
# after a change and `diff -r` the two OUT directories.
set -euo pipefail
BIN=$(readlink -f "$1"); OUT=$2; MODE=${3:-quick}
rm -rf "$OUT"; mkdir -p "$OUT"; cd "$OUT"
strip() { jq -cS 'del(.wall_s, .setup_s, .settings)' | sort; }
# single runs
i=0
for args in "CartPole-v1 ovi 2 2" "CartPole-v1 spoil 2 2" "CartPole-v1 bc 4 3" "CartPole-v1 dagger 2 2" \
            "Acrobot-v1 bc 4 3" "Acrobot-v1 ovi 2 1" "LunarLander-v3 ovi 2 1" "LunarLander-v3 spoil 2 1" \
            "Pendulum-v1 dagger 2 2" "Pendulum-v1 bc 8 2" "CartPole-v1 ovi 16 1"; do
  set -- $args; i=$((i+1))
  "$BIN" run --env $1 --algo $2 --width $3 --n-traj $4 --seed 1 --json | strip > run$i.jsonl
done
cat > cfg.toml <<'T'
[ovi]
policy_step = "mirror-ascent"
inner_iterations = 3
[bc]
steps = 50
T
"$BIN" run --env CartPole-v1 --algo ovi --width 4 --n-traj 2 --seed 3 --config cfg.toml --json | strip > run_cfg_ovi.jsonl
"$BIN" run --env CartPole-v1 --algo bc --width 4 --n-traj 2 --seed 3 --config cfg.toml --json | strip > run_cfg_bc.jsonl
# tabular reproductions
for r in lower-bound dagger-vs-ovi offline-scaling; do
  "$BIN" reproduce $r --out tab-$r > /dev/null 2>&1
  rm -f tab-$r/*.png
done
# a small sweep + report
cat > spec.toml <<'T'
name = "cmp"
envs = ["CartPole-v1", "Acrobot-v1"]
algos = ["ovi", "spoil", "bc", "dagger"]
widths = [2]
n_traj = [1, 3]
seeds = [0, 1]
T
"$BIN" sweep spec.toml --out sw > /dev/null 2>&1
"$BIN" report sw > sw-report.md 2>/dev/null
strip < sw/runs.jsonl > sw-runs.sorted; rm -f sw/runs.jsonl sw/*.png
if [ "$MODE" = full ]; then
  "$BIN" reproduce gym-grid --seeds 1 --out gg > /dev/null 2>&1
  strip < gg/runs.jsonl > gg-runs.sorted; rm -f gg/runs.jsonl gg/*.png
  "$BIN" reproduce size-scaling --seeds 2 --out ss > /dev/null 2>&1
  strip < ss/runs.jsonl > ss-runs.sorted; rm -f ss/runs.jsonl ss/*.png
fi
# Not results: the manifests and lock files, and the report header's dates and commits.
find . \( -name manifest.json -o -name .ovi-sweep.lock \) -delete
find . -name '*report.md' -exec sed -i '/^Made by ovi/d; /started 20[0-9-]*T/d' {} +
find . -name '*.json*' -o -name '*.csv' | wc -l
