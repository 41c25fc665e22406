#!/usr/bin/env bash
# The demo: installs what is missing, builds, and runs the whole system on a bundled BIM model.
#   IFC model -> per-storey maps and pose-graph maps (scripts/build_maps.sh) -> a simulated robot run in
#   scenario 2 with people (furniture, changed walls, walking people) -> the full system (launch/localization.launch:
#   GMCL global localization -> hand-off -> graph localizer tracking) on it by rosbag playback -> accuracy table.
# Usage: scripts/demo.sh [--ifc MODEL.ifc] [--out DIR] [--duration S] [--scenario S2-2]
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
IFC="$ROOT/../shared/data/ifc/AC20-FZK-Haus.ifc"
OUT="$ROOT/out/demo"
DURATION=100
SCENARIO=S2-2
while [ $# -gt 0 ]; do
  case "$1" in
    --ifc) IFC="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --duration) DURATION="$2"; shift 2 ;;
    --scenario) SCENARIO="$2"; shift 2 ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    *) echo "demo: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
[ -f "$IFC" ] || { echo "demo: IFC model '$IFC' not found (pass --ifc MODEL.ifc)" >&2; exit 2; }
start=$(date +%s)

"$ROOT/scripts/build.sh"
# shellcheck disable=SC1091
source "$ROOT/install/setup.bash"
export ROS_HOME="${ROS_HOME:-$ROOT/log/ros_home}"
mkdir -p "$OUT"
say() { printf '\033[1;34m[demo]\033[0m %s\n' "$*"; }

model="$(basename "${IFC%.*}")"
say "1/3 IFC -> per-storey occupancy grid maps -> pose-graph maps"
"$ROOT/scripts/build_maps.sh" --ifc "$IFC" --out "$OUT/maps"
INDEX="$OUT/maps/$model/$model.storeys.yaml"

# The storey the robot starts on (elevation closest to 0, as the map server picks it).
storey_map="$(/usr/bin/python3 -c "import sys, yaml
s = yaml.safe_load(open(sys.argv[1]))['storeys']
print(min(s, key=lambda t: (abs(float(t['elevation'])), float(t['elevation'])))['map'])" "$INDEX")"
MAP="$OUT/maps/$model/$storey_map"
say "2/3 + 3/3 robot run in $SCENARIO (simulated, ${DURATION} s) and the full system on it by rosbag playback: $MAP"
"$ROOT/bench/run" --map "$MAP" --sidecar "${MAP%.yaml}.json" --scenarios "$SCENARIO" --methods full_system \
  --runs 1 --duration "$DURATION" --out "$OUT/bench"

say "accuracy (bench results, $OUT/bench/results.md):"
/usr/bin/python3 - "$OUT/bench/runs.csv" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("    %-12s %-6s %-7s %-9s %-16s %-14s %-12s %s" % ("method", "seq", "status", "converged", "convergence [s]",
                                                         "RMSE [cm]", "RMSE [deg]", "max [cm]"))
for r in rows:
    f = lambda k, d=2: ("%.*f" % (d, float(r[k]))) if r.get(k) not in (None, "") else "-"
    print("    %-12s %-6s %-7s %-9s %-16s %-14s %-12s %s" % (r["method"], r["sequence"], r["status"], r["converged"] or "-",
          f("convergence_time_s", 1), f("rmse_trans_cm"), f("rmse_rot_deg"), f("max_trans_cm")))
    if r["status"] != "ok":
        print("      reason: " + r["reason"])
EOF
say "plots:              $OUT/bench/plots/ (translational_error.png, convergence_time.png)"
say "trajectory picture: $OUT/bench/plots/trajectory_$SCENARIO.png"
say "run logs and the recorded estimate: $OUT/bench/runs/full_system/$SCENARIO/run_00/"
say "maps: $OUT/maps/$model/ (storey index $INDEX)"
say "watch it in rviz: roslaunch launch/bag_playback.launch bag:=$OUT/bench/seq/$SCENARIO.bag storeys:=$INDEX rviz:=true"
say "done in $(( $(date +%s) - start )) s"
