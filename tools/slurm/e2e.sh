#!/usr/bin/env bash
# End to end on a real single-node Slurm (tools/slurm/local-cluster.sh): `ovi sweep slurm`
# writes the scripts for a small sweep into a directory whose name has a space and a quote;
# the printed commands submit the array and the report job after it; one array task is
# cancelled mid-way (the report job, whose dependency can then never be met, is dropped);
# the task is resubmitted alone, resumes, and the report job is submitted after it. The
# records (every runs.jsonl, `wall_s` removed, sorted) must equal a local `ovi sweep` byte
# for byte, and report.md must exist and say the sweep is complete.
#
#   tools/slurm/e2e.sh [OVI_BINARY]     (default: target/debug/ovi; needs root, sbatch, munge)
#
# Exits non-zero, saying what differed, on any failure; the cluster is stopped (by PID) on
# every exit.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bin=$(readlink -f "${1:-$root/target/debug/ovi}")
[ -x "$bin" ] || { echo "e2e: no ovi binary at $bin (build it, or pass its path)" >&2; exit 2; }
t0=$(date +%s%N)
say() { local ms=$(( ($(date +%s%N) - t0) / 1000000 )); printf 'e2e [%3d.%d s] %s\n' $(( ms / 1000 )) $(( ms % 1000 / 100 )) "$*"; }
fail() { echo "e2e: FAIL: $*" >&2; exit 1; }

work=$(mktemp -d /tmp/ovi-slurm-e2e.XXXXXX)
chmod 755 "$work"     # munged runs as the munge user and must reach the cluster directory
cluster="$work/cluster"
out="$work/slurm results, it's"      # the scripts must quote this
local_out="$work/local"
keep=${OVI_E2E_KEEP:-}
cleanup() {
  rc=$?
  "$root/tools/slurm/local-cluster.sh" stop "$cluster" || true
  if [ "$rc" -ne 0 ] || [ -n "$keep" ]; then
    echo "e2e: files kept in $work (cluster logs in $cluster/log, task logs in $out/slurm/logs)" >&2
  else
    rm -rf "$work"
  fi
}
trap cleanup EXIT

"$root/tools/slurm/local-cluster.sh" start "$cluster"
export SLURM_CONF="$cluster/slurm.conf"
say "cluster up"

# 2 envs × 3 algos × 2 N × 3 seeds = 36 runs: bc and dagger take ~0.1 s; ovi, with more
# inner iterations, takes long enough that a task can be cancelled with some records written.
spec="$work/spec.toml"
cat > "$spec" <<'TOML'
name = "slurm-e2e"
envs = ["CartPole-v1", "Acrobot-v1"]
algos = ["bc", "dagger", "ovi"]
widths = [2]
n_traj = [1, 3]
seeds = [0, 1, 2]
[ovi]
inner_iterations = 1000
TOML
shards=3
cancel=0     # the array task to cancel (shard 0 starts first)

cmds=$("$bin" sweep slurm "$spec" --out "$out" --shards $shards --cpus 1 --time 10:00 --bin "$bin")
echo "$cmds"
sweep_sbatch="$out/slurm/sweep.sbatch"
report_sbatch="$out/slurm/report.sbatch"
[ -d "$out/slurm/logs" ] || fail "the log directory was not created at generation time"
cmp -s "$spec" "$out/slurm/spec.toml" || fail "the spec was not copied into $out/slurm"
printf '# edited after generating: the tasks must not read this\n' >> "$spec"

# Submit exactly as printed (the first line sets $jid).
eval "$cmds" > "$work/submit.txt"
report_jid=$(grep -o '[0-9]\+' "$work/submit.txt" | tail -1)
say "array $jid and report job $report_jid submitted"

# Cancel task $cancel once it has written at least one record and before it has finished.
records0="$out/shard-$cancel/runs.jsonl"
deadline=$(( $(date +%s) + 60 ))
until [ -s "$records0" ] && [ "$(wc -l < "$records0")" -ge 1 ]; do
  [ "$(date +%s)" -lt "$deadline" ] || fail "task $cancel wrote no record within 60 s (see $out/slurm/logs)"
  sleep 0.1
done
scancel "${jid}_$cancel"
done_at_cancel=$(wc -l < "$records0")
say "cancelled ${jid}_$cancel with $done_at_cancel of $(( 36 / shards )) records"
[ "$done_at_cancel" -lt $(( 36 / shards )) ] || fail "task $cancel finished before it was cancelled; make its runs slower"

wait_gone() {  # wait until no job of $1 is pending or running
  local deadline=$(( $(date +%s) + 90 ))
  while squeue -h -j "$1" -o %i 2>/dev/null | grep -q .; do
    [ "$(date +%s)" -lt "$deadline" ] || { squeue >&2; fail "job $1 still queued after 90 s"; }
    sleep 0.3
  done
}
wait_gone "$jid"
wait_gone "$report_jid"
say "array done; the report job was dropped (its dependency failed)"
[ ! -e "$out/report.md" ] || fail "the report job ran although task $cancel was cancelled"
grep -qi cancel "$out/slurm/logs/sweep-${jid}_$cancel.log" \
  || fail "the cancelled task's log does not say it was cancelled"
for k in $(seq 0 $(( shards - 1 ))); do
  [ "$k" -eq "$cancel" ] || [ -s "$out/slurm/logs/sweep-${jid}_$k.log" ] || fail "no log for task $k"
done

# Resubmit only the cancelled task; it resumes. Then the report job after it.
jid2=$(sbatch --parsable --array=$cancel "$sweep_sbatch")
say "resubmitted task $cancel as $jid2"
sbatch --wait --dependency=afterok:"$jid2" "$report_sbatch" > /dev/null \
  || fail "the report job failed (see $out/slurm/logs)"
wait_gone "$jid2"
say "report job done"
[ -s "$out/report.md" ] || fail "no report.md in $out"
grep -q "^Complete: every one of the" "$out/report.md" \
  || fail "report.md does not say the sweep is complete: $(grep -i -A3 incomplete "$out/report.md" | head -5)"
grep -q "already done" "$out/slurm/logs/sweep-${jid2}_$cancel.log" \
  || fail "the resubmitted task did not resume (see its log)"

# The same sweep locally, from the copy the tasks read.
"$bin" sweep "$out/slurm/spec.toml" --out "$local_out" --jobs 2 --quiet
say "local sweep done"
normalize() { sed -E 's/,"wall_s":[^,}]*//' | LC_ALL=C sort; }
find "$out" -name runs.jsonl -print0 | xargs -0 cat | normalize > "$work/slurm.jsonl"
find "$local_out" -name runs.jsonl -print0 | xargs -0 cat | normalize > "$work/local.jsonl"
n_slurm=$(wc -l < "$work/slurm.jsonl")
n_local=$(wc -l < "$work/local.jsonl")
[ "$n_local" -eq 36 ] || fail "the local sweep has $n_local records, not 36"
if ! cmp -s "$work/slurm.jsonl" "$work/local.jsonl"; then
  echo "e2e: the Slurm records ($n_slurm) differ from the local ones ($n_local):" >&2
  diff "$work/local.jsonl" "$work/slurm.jsonl" | head -20 >&2 || true
  fail "records differ between Slurm and the local sweep"
fi
say "PASS: $n_slurm records identical to the local sweep's; report.md written"
