#!/usr/bin/env bash
# A real one-node SLURM cluster on localhost (munged, slurmctld, slurmd started by hand, no
# systemd), and a sharded campaign through it (issue 13, docs/slurm.md):
#   submit a 12-run study of 400-particle runs in 4 shards; once shard 0 has published a
#   finished run, requeue its task (scontrol requeue), delete its node-local scratch (as if it
#   restarted on another node) and start it at once (scontrol update StartTime=now); wait for the
#   queue to empty; then check the merged db: every run done exactly once, results equal to a
#   local `sinter campaign run` of the same study, a second merge a no-op (same content hash),
#   integrity_check ok, and shard 0 restored from its published copy.
# Usage: tests/slurm/one-node-cluster.sh [SINTER_BINARY]   (root; slurm-wlm, munge, sqlite3)
# Exit 77 (skipped) when the packages or root are missing. Every daemon it started is stopped by
# its pid file on exit, also on failure.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
sinter="$(realpath "${1:-$here/../../build/release/app/sinter}")"
limit_s="${SLURM_TEST_LIMIT_S:-150}"

for c in munged slurmctld slurmd sbatch squeue scontrol sqlite3; do
  command -v "$c" >/dev/null || { echo "SKIP: $c not installed (tools/install-deps.sh)"; exit 77; }
done
[ "$(id -u)" = 0 ] || { echo "SKIP: needs root (slurmd)"; exit 77; }
[ -x "$sinter" ] || { echo "FAIL: no sinter binary at $sinter"; exit 1; }

T="$(mktemp -d /tmp/sinter-slurm-XXXXXX)"
chmod 755 "$T"
fail() { echo "FAIL: $*"; exit 1; }
stop_daemons() {
  local rc=$?
  # Jobs of this private cluster still in it (a failed check): cancel them so that no
  # slurmstepd or sinter outlives the daemons.
  if [ -s "$T/slurmctld.pid" ] && [ -n "$(squeue -h -o %i 2>/dev/null)" ]; then
    timeout 10 scancel $(squeue -h -o %A 2>/dev/null | sort -u) 2>/dev/null || true
    for _ in $(seq 50); do [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break; sleep 0.2; done
  fi
  for p in slurmd slurmctld munged; do
    [ -s "$T/$p.pid" ] || continue
    pid="$(cat "$T/$p.pid")"
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
  if [ "$rc" != 0 ]; then
    echo "--- logs (kept in $T)"
    tail -n 30 "$T"/slurmctld.log "$T"/slurmd.log "$T"/results/tiny.campaign/logs/* 2>/dev/null || true
  else
    rm -rf "$T"
  fi
  exit "$rc"
}
trap stop_daemons EXIT
trap 'exit 130' INT TERM

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# ---- munge: its own key and socket
mkdir -p "$T/munge" && chmod 700 "$T/munge"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge/munge.key"
munged --force --key-file="$T/munge/munge.key" --socket="$T/munge/munge.sock" \
  --pid-file="$T/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munge/seed"

# ---- slurm: state, spool and logs under $T
mkdir -p "$T/state" "$T/spool" "$T/results" "$T/scratch"
export SLURM_CONF="$T/slurm.conf"
cat > "$SLURM_CONF" <<EOF
ClusterName=sintertest
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge/munge.sock
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
SchedulerParameters=sched_interval=2
SlurmdParameters=config_overrides
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
KillWait=15
MinJobAge=600
NodeName=localhost CPUs=2 State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -i
slurmd -N localhost
for _ in $(seq 100); do
  sinfo -h -o %T 2>/dev/null | grep -Eq '^(idle|mixed|allocated)' && break
  sleep 0.2
done
sinfo -h -o %T | grep -Eq '^(idle|mixed|allocated)' || fail "the node did not come up: $(sinfo 2>&1)"
echo "cluster up: $(sinfo -h -o '%P %D %T %c')"

# ---- the study: 3 setups x Z0 4, 6 x 2 variants = 12 runs on 6 packings, 400 particles; Euler
# steps of strain 0.002 and CG tolerance 1e-6 (pinned: the default's 1e-3 makes the runs too short
# to be caught), so that runs last 1-8 s (long enough to be caught by the requeue)
cat > "$T/tiny.json" <<'EOF'
{"name": "tiny", "seed": 13,
 "setups": {"1": {"n_particles": 400, "distribution": "mono", "density": 0.556, "median_radius_nm": 75},
            "2": {"n_particles": 400, "distribution": "lognormal", "density": 0.565, "median_radius_nm": 75,
                  "sigma_ln": 0.30, "truncation_sigma": 3},
            "3": {"n_particles": 400, "distribution": "mono", "density": 0.630, "median_radius_nm": 75}},
 "axes": {"setup": ["1", "2", "3"], "z0": [4, 6], "variant": ["variable_z", "constant_z8"]},
 "base": {"temperature": {"start_C": 1150, "segments": [{"ramp_K_per_min": 25, "to_C": 1350}, {"hold_s": 0}]},
          "scheme": "quasi_static", "stop": {"density": 0.75, "time_s": 3600, "steps": 20000},
          "quasi_static": {"integrator": "euler", "step_control": "strain", "max_step_strain": 0.002,
                           "cg_tolerance": 1e-6}}}
EOF
db="$T/results/tiny.db"
cd "$T"
t0=$(date +%s)
out="$(TMPDIR="$T/scratch" "$sinter" campaign submit tiny.json --slurm --shards 4 --db "$db" --cpus-per-task 1 --time 10)"
echo "$out"
array="$(echo "$out" | sed -n 's/^submitted: array job \([0-9]*\) .*/\1/p')"
[ -n "$array" ] || fail "no array job id in: $out"
pub0="$T/results/tiny.campaign/shards/shard-000-of-004.db"
runs0="$(python3 -c "import json,sys; m=json.load(open('$T/results/tiny.campaign/manifest.json')); print(len(m['shard'][0]['runs']))")"
[ "$runs0" -ge 2 ] || fail "shard 0 has $runs0 runs; the requeue needs at least 2"

# ---- requeue shard 0 after its first published finished run
deadline=$((t0 + limit_s))
while :; do
  [ "$(date +%s)" -lt "$deadline" ] || fail "shard 0 did not publish a finished run in time"
  if [ -s "$pub0" ]; then
    d="$(sqlite3 "$pub0" "SELECT count(*) FROM runs WHERE status = 'done'" 2>/dev/null || echo 0)"
    [ "$d" -ge 1 ] && break
  fi
  sleep 0.3
done
# ... and while its next run is under way (its child reports progress on node-local scratch).
work0="$T/scratch/sinter-tiny-shard-000-of-004/shard-000-of-004.work/runs"
for _ in $(seq 100); do
  busy=""
  for f in "$work0"/*/progress.json; do
    [ -e "$f" ] || continue
    id="$(basename "$(dirname "$f")")"
    [ "$(sqlite3 "$pub0" "SELECT count(*) FROM runs WHERE run_id = '$id' AND status = 'done'" 2>/dev/null)" = 0 ] && busy="$id"
  done
  [ -n "$busy" ] && break
  sleep 0.05
done
state="$(squeue -h -j "${array}_0" -o %T 2>/dev/null || true)"
[ "$state" = RUNNING ] || fail "shard 0 finished before it could be requeued (state '$state'); make its runs longer"
done_at_requeue="$d"
# Status from the published shards and squeue alone.
st="$("$sinter" campaign status --db "$db")"
echo "$st" | grep -q "shard 0: done [1-9].*slurm RUNNING" || fail "campaign status: $st"
scontrol requeue "${array}_0"
for _ in $(seq 100); do
  s="$(squeue -h -j "${array}_0" -o %T 2>/dev/null || true)"
  [ "$s" = PENDING ] && break
  sleep 0.2
done
[ "$s" = PENDING ] || fail "shard 0 not pending after the requeue (state '$s')"
# What the requeue caught: the run under way is interrupted in the copy published at the stop
# (unless it finished first).
caught="$(sqlite3 "$pub0" "SELECT status FROM runs WHERE run_id = '$busy'" 2>/dev/null || true)"
# The old instance checkpoints and exits on SIGTERM: let it finish before its scratch goes. And
# start the task again only in a later second than the requeue: slurmd refuses a launch whose
# credential is not newer, in whole seconds, than the requeue's revocation ("Job credential
# revoked"; the task then fails instead of restarting).
for _ in $(seq 100); do
  grep -q "processes started)" "$T/results/tiny.campaign/logs/shard-0.log" 2>/dev/null && break
  sleep 0.1
done
sleep 2
rm -rf "$T/scratch/sinter-tiny-shard-000-of-004"   # as if it starts on another node
scontrol update JobId="${array}_0" StartTime=now
echo "requeued shard 0 with $done_at_requeue of $runs0 runs done in its published copy; run ${busy:0:12} under way: $caught"

# ---- wait for the array and the merge job to leave the queue
while [ -n "$(squeue -h -o %i 2>/dev/null)" ]; do
  [ "$(date +%s)" -lt "$deadline" ] || { squeue; fail "the queue did not empty within ${limit_s} s"; }
  sleep 0.5
done
t1=$(date +%s)
echo "queue empty after $((t1 - t0)) s"
log0="$T/results/tiny.campaign/logs/shard-0.log"
grep -q "restored from the published copy" "$log0" || fail "shard 0 did not restore from its published copy: $(cat "$log0")"
merge_log="$T/results/tiny.campaign/logs/merge.log"
[ -s "$db" ] || fail "no merged db; merge log: $(cat "$merge_log" 2>/dev/null)"

# ---- checks on the merged db
q() { sqlite3 "$db" "$1"; }
[ "$(q 'PRAGMA integrity_check')" = ok ] || fail "integrity_check: $(q 'PRAGMA integrity_check')"
[ "$(q "SELECT count(*) FROM runs WHERE status = 'done'")" = 12 ] || fail "done runs: $(q 'SELECT status, count(*) FROM runs GROUP BY 1')"
once="$(q "SELECT count(*) FROM (SELECT a.id FROM attempts a JOIN runs r ON r.run_id = a.id WHERE a.outcome = 'done' GROUP BY a.id HAVING count(*) = 1)")"
[ "$once" = 12 ] || fail "runs finished exactly once: $once of 12"
[ "$(q 'SELECT count(*) FROM merge_conflicts')" = 0 ] || fail "merge conflicts: $(q 'SELECT * FROM merge_conflicts')"
[ "$(q "SELECT count(DISTINCT slurm_array_task_id) FROM provenance WHERE slurm_job_id = '$array'")" = 4 ] ||
  fail "provenance: $(q 'SELECT shard, slurm_job_id, slurm_array_task_id, count(*) FROM provenance GROUP BY 1, 2, 3')"
resumed="$(q "SELECT count(*) FROM attempts WHERE outcome = 'done' AND resumed_from_step >= 0")"
if [ "$caught" = interrupted ]; then
  # The run under way at the requeue continued from its published checkpoint (not from zero).
  [ "$(q "SELECT count(*) FROM attempts WHERE id = '$busy' AND outcome = 'done' AND resumed_from_step >= 0")" = 1 ] ||
    fail "run $busy, under way at the requeue, did not resume: $(q "SELECT * FROM attempts WHERE id = '$busy'")"
fi
"$sinter" campaign verify --db "$db"

# The same study run locally: the same summaries and curves (wall times aside).
"$sinter" campaign run tiny.json --db "$T/local.db" --jobs 2 -q
sig="SELECT s.run_id, s.final_density, s.final_mean_z, s.final_time_s, s.steps, s.time_to_070_s, s.time_to_075_s,
       (SELECT group_concat(printf('%.17g %.17g %.17g %d', t_s, density, mean_z, contacts), ';')
          FROM (SELECT * FROM curves c WHERE c.run_id = s.run_id ORDER BY seq))
     FROM summaries s ORDER BY 1"
diff <(sqlite3 "$T/local.db" "$sig") <(q "$sig") >/dev/null || fail "merged results differ from a local campaign run"

# A second merge changes nothing.
first="$(sed -n 's/.*: content sha256 \([0-9a-f]*\)$/\1/p' "$merge_log" | tail -n 1)"
again="$("$sinter" campaign merge --db "$db" --manifest "$T/results/tiny.campaign/manifest.json" --scratch "$T/scratch")"
second="$(echo "$again" | sed -n 's/.*: content sha256 \([0-9a-f]*\)$/\1/p')"
[ -n "$first" ] && [ "$first" = "$second" ] || fail "second merge changed the content: $first -> $second"
echo "$again" | grep -q " 0 runs added, 0 replaced" || fail "second merge added or replaced runs: $again"
"$sinter" campaign status --db "$db" | head -n 8

echo "PASS: 12 runs in 4 shards through SLURM in $((t1 - t0)) s (array $array); shard 0 requeued with" \
     "$done_at_requeue/$runs0 done, restored from its published copy; the run under way $caught;" \
     "$resumed runs resumed from a checkpoint; merged == local; second merge a no-op (content sha256 ${first:0:12})"
