#!/usr/bin/env bash
# The study-size column scenes, dry and submerged, as two lanes run side by side (dense and
# loose), each on one OpenMP thread (on a 2-core machine two 1-thread runs get more done than
# one 2-thread run after another):
#   prepare_<kind>  ->  dry_<kind>  ->  wet_<kind>
#
# Command (the full-geometry runs of docs/validation.md, "Full geometry", and their figures
# docs/figures/dry_*.png, wet_*.png, full_*.png, drawn afterwards with python/shoal-post
# plot-collapse / plot-fronts / plot-strain / plot-pore-pressure):
#   nohup bash studies/full_geometry.sh build/shoal > results/full_geometry.log 2>&1 &
#   LANES="dense" bash studies/full_geometry.sh          (one lane only)
#   LANES="dense" THREADS=2 bash studies/full_geometry.sh   (one lane on both cores)
# from the repository root. Cost on a 2-vCPU VM: one preparation ~2-3 h, one collapse
# ~2.5-10 h on one core.
#
# Resumable: a stage whose results/<stage>/summary.json says it finished is skipped; one that
# has a results/<stage>/checkpoint.bin but no finished summary (an interrupted run) continues
# from that checkpoint (`shoal run SCENE --out results/<stage> --restart
# results/<stage>/checkpoint.bin`). SIGTERM (`kill PID`) or, in a terminal, Ctrl-C interrupts
# the running scenes, which write their checkpoints on the way out; run the script again to go
# on. (A script started with `&` or nohup ignores SIGINT: use SIGTERM.) A stage that goes
# non-finite stops its lane. To carry the lanes on on another machine, copy results/ there
# (docs/user-guide.md, "Carrying on a run on another machine") and run the script again.
#
# Where cases/column_collapse/packings/<kind>.h5 holds the committed packing (python/shoal-post
# store-packing wrote it from a finished preparation; cases/column_collapse/README.md), the lane
# starts from it instead of preparing again, unless results/prepare_<kind>/ already holds a run
# or FRESH_PREPARATION=1 is set.
#
# Logs: results/<stage>.log.
set -u
shoal=${1:-build/shoal}
lanes=${LANES:-"dense loose"}
threads=${THREADS:-1}
[ -x "$shoal" ] || { echo "full_geometry: no shoal binary at $shoal (make build)" >&2; exit 2; }
[ -d cases/column_collapse ] || { echo "full_geometry: run from the repository root" >&2; exit 2; }
# A copy of the binary: rebuilding build/ while the lanes run must not change them.
bin=$(mktemp /tmp/shoal_full_geometry.XXXXXX)
cp "$shoal" "$bin"
chmod 755 "$bin"
mkdir -p results

py=/usr/bin/python3  # Debian's, with numpy and h5py (scripts/install-deps.sh)
[ -x "$py" ] || py=python3
post="$(dirname "$0")/../python/shoal-post"

stopped_by() {  # stopped_by STAGE -> results/STAGE/summary.json's "stopped_by" (empty without a summary)
  "$py" "$post" show "results/$1" --get stopped_by
}

ran_to_end() {  # ran_to_end STOPPED_BY -> 0 unless absent, interrupted or non-finite
  case "$1" in
    "" | interrupted | non_finite) return 1 ;;
    *) return 0 ;;
  esac
}

seed_packing() {  # seed_packing KIND: results/prepare_KIND/ from the committed packing
  local kind=$1 stored="cases/column_collapse/packings/$1.h5" dir="results/prepare_$1"
  [ "${FRESH_PREPARATION:-0}" = 1 ] && return 0
  [ -f "$stored" ] || return 0
  { [ -e "$dir/summary.json" ] || [ -e "$dir/checkpoint.bin" ]; } && return 0
  mkdir -p "$dir"
  cp "$stored" "$dir/packing.h5"
  printf '{\n  "stopped_by": "stored_packing",\n  "packing_source": "%s"\n}\n' "$stored" >"$dir/summary.json"
  echo "[full_geometry] prepare_$kind: using the committed packing $stored"
}

lane() {  # lane KIND
  local kind=$1 stage
  seed_packing "$kind"  # the committed packing, where the lane has no preparation of its own
  for stage in prepare_$kind dry_$kind wet_$kind; do
    if ran_to_end "$(stopped_by "$stage")"; then
      echo "[full_geometry] $stage: finished earlier"
      continue
    fi
    if [ -f "results/$stage/checkpoint.bin" ]; then
      echo "[full_geometry] $stage: continuing from results/$stage/checkpoint.bin"
      OMP_NUM_THREADS=$threads "$bin" run "cases/column_collapse/$stage.toml" --out "results/$stage" \
        --restart "results/$stage/checkpoint.bin" >>"results/$stage.log" 2>&1 &
    else
      echo "[full_geometry] $stage: starting"
      OMP_NUM_THREADS=$threads "$bin" run "cases/column_collapse/$stage.toml" --out "results/$stage" \
        >"results/$stage.log" 2>&1 &
    fi
    local pid=$!
    echo "$pid" >"results/.full_geometry_$kind.pid"
    wait "$pid"
    local rc=$?
    rm -f "results/.full_geometry_$kind.pid"
    local how
    how=$(stopped_by "$stage")
    if [ "$how" = non_finite ]; then
      echo "[full_geometry] $stage went non-finite (results/$stage.log); lane $kind stops" >&2
      return 3
    fi
    if ! ran_to_end "$how"; then
      echo "[full_geometry] $stage stopped before its end (exit $rc); run the script again to continue" >&2
      return 1
    fi
    echo "[full_geometry] $stage: done"
  done
}

stop_all() {
  echo "[full_geometry] interrupting the running scenes (they write checkpoints)" >&2
  for f in results/.full_geometry_*.pid; do
    [ -f "$f" ] && kill -INT "$(cat "$f")" 2>/dev/null
  done
}
trap stop_all INT TERM

pids=()
for kind in $lanes; do
  lane "$kind" &
  pids+=($!)
done
status=0
for p in "${pids[@]}"; do
  while true; do
    wait "$p"
    rc=$?
    # wait returns > 128 when a trapped signal interrupts it: keep waiting for the lane
    if [ $rc -gt 128 ] && kill -0 "$p" 2>/dev/null; then continue; fi
    [ $rc -ne 0 ] && status=$rc
    break
  done
done
rm -f "$bin"
exit $status
