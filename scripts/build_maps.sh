#!/usr/bin/env bash
# Builds the maps of a building: IFC model -> per-storey occupancy grid maps (ifc2ogm) -> one pose-graph map
# per storey (ogm2pgbm, <map stem>.pbstream beside each map yaml), into DIR/<model>/.
# Usage: scripts/build_maps.sh [--ifc MODEL.ifc] [--out DIR] [--resolution M] [--height M] [--no-preview]
#   defaults: the bundled AC20-FZK-Haus, DIR = maps/ of the workspace. Needs the workspace built (scripts/build.sh).
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
IFC="$ROOT/../shared/data/ifc/AC20-FZK-Haus.ifc"
OUT="$ROOT/maps"
IFC2OGM_ARGS=()
PREVIEW=1
while [ $# -gt 0 ]; do
  case "$1" in
    --ifc) IFC="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --resolution|--height) IFC2OGM_ARGS+=("$1" "$2"); shift 2 ;;
    --no-preview) PREVIEW=0; shift ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    *) echo "build_maps: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
[ -f "$IFC" ] || { echo "build_maps: IFC model '$IFC' not found (pass --ifc MODEL.ifc)" >&2; exit 2; }
[ -f "$ROOT/install/setup.bash" ] || { echo "build_maps: the workspace is not built ($ROOT/install/setup.bash missing): run scripts/build.sh" >&2; exit 2; }
# shellcheck disable=SC1091
source "$ROOT/install/setup.bash"
export ROS_HOME="${ROS_HOME:-$ROOT/log/ros_home}"
say() { printf '\033[1;34m[maps]\033[0m %s\n' "$*"; }

model="$(basename "${IFC%.*}")"
DEST="$OUT/$model"
# Written into a scratch folder first: a failure leaves the previous maps as they were.
mkdir -p "$OUT"
WORK="$(mktemp -d "$OUT/.$model.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT

say "IFC -> occupancy grid maps: $IFC"
rosrun bim_map_server ifc2ogm "$IFC" --out "$WORK" --quiet "${IFC2OGM_ARGS[@]}"
INDEX="$WORK/$model.storeys.yaml"
[ -f "$INDEX" ] || { echo "build_maps: ifc2ogm wrote no storey index $INDEX" >&2; exit 1; }

mapfile -t storey_maps < <(/usr/bin/python3 -c "import sys, yaml
for s in yaml.safe_load(open(sys.argv[1]))['storeys']: print(s['map'])" "$INDEX")
for map in "${storey_maps[@]}"; do
  stem="$WORK/${map%.yaml}"
  say "occupancy grid -> pose-graph map: $(basename "$stem").pbstream"
  preview=(--no-preview)
  [ "$PREVIEW" = 1 ] && preview=(--preview "$stem.posegraph.png")
  rosrun ogm2pgbm ogm2pgbm "$stem.yaml" -o "$stem.pbstream" --quiet "${preview[@]}"
  rosrun ogm2pgbm pbstream_info "$stem.pbstream" > /dev/null
done

rm -rf "$DEST"
mv "$WORK" "$DEST"
trap - EXIT
say "maps of $model in $DEST:"
(cd "$DEST" && du -h -- * | sed 's/^/    /')
say "storey index: $DEST/$model.storeys.yaml"
say "run: roslaunch launch/localization.launch storeys:=$DEST/$model.storeys.yaml"
