#!/usr/bin/env bash
# The demo: installs what is missing, builds, and runs the pipeline on a bundled BIM model.
#   IFC model -> per-storey occupancy grid maps (ifc2ogm) -> pose-graph maps (ogm2pgbm)
# Usage: scripts/demo.sh [--ifc MODEL.ifc] [--out DIR]
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
IFC="$ROOT/../shared/data/ifc/AC20-FZK-Haus.ifc"
OUT="$ROOT/out/demo"
while [ $# -gt 0 ]; do
  case "$1" in
    --ifc) IFC="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) echo "demo: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -f "$IFC" ] || { echo "demo: IFC model '$IFC' not found (pass --ifc MODEL.ifc)" >&2; exit 2; }

"$ROOT/scripts/build.sh"
# shellcheck disable=SC1091
source "$ROOT/install/setup.bash"
export ROS_HOME="${ROS_HOME:-$ROOT/log/ros_home}"
mkdir -p "$OUT"
say() { printf '\033[1;34m[demo]\033[0m %s\n' "$*"; }

model="$(basename "${IFC%.*}")"
MAPS="$OUT/maps/$model"
say "1/2 IFC -> occupancy grid maps: $IFC"
rm -rf "$MAPS"
rosrun bim_map_server ifc2ogm "$IFC" --out "$MAPS"

say "2/2 occupancy grid maps -> pose-graph maps (.pbstream)"
INDEX="$MAPS/$model.storeys.yaml"
for map in $(/usr/bin/python3 -c "import sys, yaml; print(' '.join(s['map'] for s in yaml.safe_load(open(sys.argv[1]))['storeys']))" "$INDEX"); do
  stem="$MAPS/${map%.yaml}"
  rosrun ogm2pgbm ogm2pgbm "$stem.yaml" -o "$stem.pbstream" --quiet
done

say "done. Outputs in $MAPS:"
ls -1 "$MAPS" | sed 's/^/    /'
say "storey index: $INDEX"
say "view the maps in rviz: roslaunch launch/map_server.launch storeys:=$INDEX rviz:=true"
