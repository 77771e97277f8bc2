# Sourced by tools/full_geometry.sh and tools/full_geometry_state.sh (not run on its own).

stopped_by() {  # stopped_by STAGE -> results/STAGE/summary.json's "stopped_by" (empty without a summary)
  python3 - "results/$1/summary.json" <<'PY'
import json, sys
try:
    print(json.load(open(sys.argv[1])).get("stopped_by", ""))
except (OSError, ValueError):
    print("")
PY
}
