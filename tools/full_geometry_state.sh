#!/usr/bin/env bash
# Carry the study-size runs of tools/full_geometry.sh across checkouts: a new checkout has
# no results/, and a preparation or collapse (hours to a day on the development VM) outlasts
# a working session. After the lanes have stopped (SIGTERM to tools/full_geometry.sh: every
# scene writes its checkpoint on the way out, so checkpoint and timeseries agree):
#
#   bash tools/full_geometry_state.sh save      (from the repository root; then commit
#                                                cases/column_collapse/packings and state)
#   bash tools/full_geometry_state.sh list
#
# save, per stage of both lanes:
#   - a finished preparation: its packing, compact (tools/store_packing.py), into
#     cases/column_collapse/packings/<kind>.h5;
#   - an unfinished stage with a checkpoint: cases/column_collapse/state/<stage>.tar.xz with
#     the checkpoint and the run's small files (timeseries, probe and log tables, the resolved
#     scene), not its particle or field frames nor their .xmf indices (a restart writes those
#     again from the frames on disk);
#   - a finished stage: cases/column_collapse/state/<stage>.tar.xz with its small files (not
#     `shoal analyze`'s analysis/ folder) and
#     its summary.json, no checkpoint and no frames (a new checkout's lane then skips it; its
#     figures belong in docs/, its numbers in docs/validation.md).
# tools/full_geometry.sh picks both up where results/<stage>/ holds no run.
set -euo pipefail
[ -d cases/column_collapse ] || { echo "full_geometry_state: run from the repository root" >&2; exit 2; }
state=cases/column_collapse/state
packings=cases/column_collapse/packings
py=/usr/bin/python3  # the one with h5py (scripts/install-deps.sh)
[ -x "$py" ] || py=python3

. "$(dirname "$0")/full_geometry_lib.sh" || { echo "full_geometry: tools/full_geometry_lib.sh is missing" >&2; exit 2; }  # stopped_by

case "${1:-}" in
  save)
    for f in results/.full_geometry_*.pid; do
      if [ -f "$f" ] && kill -0 "$(cat "$f")" 2>/dev/null; then
        echo "full_geometry_state: a lane is still running ($f): stop tools/full_geometry.sh first (SIGTERM)" >&2
        exit 1
      fi
    done
    mkdir -p "$state" "$packings"
    for kind in dense loose; do
      for stage in prepare_$kind dry_$kind wet_$kind; do
        dir=results/$stage
        how=$(stopped_by "$stage")
        case "$how" in
          prepared)
            if [ ! -f "$packings/$kind.h5" ]; then
              "$py" tools/store_packing.py "$dir" "$packings/$kind.h5"
            fi
            rm -f "$state/$stage.tar.xz" ;;
          stored_packing) ;;
          "" | interrupted)
            if [ -f "$dir/checkpoint.bin" ]; then
              files=$(cd "$dir" && ls | grep -v -x analysis | grep -v -E '\.(h5|png|xmf)$' | grep -v -E '^(summary\.json)$')
              # shellcheck disable=SC2086
              tar -cJf "$state/$stage.tar.xz.tmp" -C "$dir" $files
              mv "$state/$stage.tar.xz.tmp" "$state/$stage.tar.xz"
              echo "full_geometry_state: $stage (unfinished) -> $state/$stage.tar.xz ($(du -h "$state/$stage.tar.xz" | cut -f1))"
            fi ;;
          non_finite) echo "full_geometry_state: $stage went non-finite: not saved" >&2 ;;
          *)
            # Finished: keep its small files with its summary (no checkpoint, no frames), so that
            # a new checkout's lane skips the stage ("finished earlier") instead of running it
            # again, and the wet-vs-dry charts still find the dry runs' timeseries.
            if [ -f "$dir/summary.json" ]; then
              files=$(cd "$dir" && ls | grep -v -x analysis | grep -v -E '\.(h5|png|xmf)$' | grep -v -E '^checkpoint\.bin$')
              # shellcheck disable=SC2086
              tar -cJf "$state/$stage.tar.xz.tmp" -C "$dir" $files
              mv "$state/$stage.tar.xz.tmp" "$state/$stage.tar.xz"
              echo "full_geometry_state: $stage finished ($how) -> $state/$stage.tar.xz ($(du -h "$state/$stage.tar.xz" | cut -f1), no checkpoint)"
            fi ;;
        esac
      done
    done ;;
  list)
    ls -la "$packings" "$state" 2>/dev/null || echo "full_geometry_state: nothing stored" ;;
  *)
    echo "usage: bash tools/full_geometry_state.sh save|list" >&2
    exit 2 ;;
esac
