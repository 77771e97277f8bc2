#!/usr/bin/env bash
# The study-size column scenes of issues 4 and 7, as two lanes run side by side
# (dense and loose), each on one OpenMP thread (on a 2-core machine two 1-thread
# runs get more done than one 2-thread run after another):
#   prepare_<kind>  ->  dry_<kind>  ->  wet_<kind>
# Resumable: a stage whose results/<stage>/summary.json says it finished is skipped;
# one that has a results/<stage>/checkpoint.bin but no finished summary (an
# interrupted run) continues from that checkpoint. SIGTERM (`kill PID`) or, in a
# terminal, Ctrl-C interrupts the running scenes, which write their checkpoints on
# the way out; run the script again to go on. (A script started with `&` or nohup
# ignores SIGINT: use SIGTERM.) A stage that goes non-finite stops its lane.
#
#   bash tools/full_geometry.sh [SHOAL_BINARY]        (from the repository root)
#   LANES="dense" bash tools/full_geometry.sh         (one lane only)
#   LANES="dense" THREADS=2 bash tools/full_geometry.sh   (one lane on both cores)
#
# A new checkout has no results/, and these runs outlast a working session, so their state
# can travel in the repository (`bash tools/full_geometry_state.sh save` after the lanes
# stopped writes it): where cases/column_collapse/packings/<kind>.h5 holds a committed
# packing (tools/store_packing.py wrote it from a finished preparation), the lane starts
# from it instead of preparing again, unless results/prepare_<kind>/ already holds a run or
# FRESH_PREPARATION=1 is set; where cases/column_collapse/state/<stage>.tar.xz holds an
# unfinished run (its checkpoint and small files, no particle frames) and results/<stage>/
# holds none, the stage continues from it; a bundle of a finished run (its small files and
# summary.json, no checkpoint) is unpacked so that the stage counts as finished.
#
# Logs: results/<stage>.log. Cost on the 2-vCPU development VM: one preparation
# ~2-3 h, one collapse ~2.5-4 h on one core (docs/validation.md, "Full geometry").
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

. "$(dirname "$0")/full_geometry_lib.sh" || { echo "full_geometry: tools/full_geometry_lib.sh is missing" >&2; exit 2; }  # stopped_by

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

restore_state() {  # restore_state STAGE: results/STAGE/ from a committed run (unfinished, or finished)
  local stage=$1 bundle="cases/column_collapse/state/$1.tar.xz"
  [ -f "$bundle" ] || return 0
  { [ -e "results/$stage/checkpoint.bin" ] || [ -e "results/$stage/summary.json" ]; } && return 0
  mkdir -p "results/$stage"
  tar -xJf "$bundle" -C "results/$stage" || { echo "[full_geometry] cannot unpack $bundle" >&2; return 1; }
  echo "[full_geometry] $stage: restored from the committed $bundle"
}

lane() {  # lane KIND
  local kind=$1 stage
  seed_packing "$kind"  # a committed finished packing first; then any committed unfinished run
  for stage in prepare_$kind dry_$kind wet_$kind; do
    restore_state "$stage" || return 1
    if ran_to_end "$(stopped_by "$stage")"; then
      echo "[full_geometry] $stage: finished earlier"
      continue
    fi
    if [ -f "results/$stage/checkpoint.bin" ]; then
      echo "[full_geometry] $stage: continuing from results/$stage/checkpoint.bin"
      OMP_NUM_THREADS=$threads "$bin" run "cases/column_collapse/$stage.toml" --restart "results/$stage/checkpoint.bin" \
        >>"results/$stage.log" 2>&1 &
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
