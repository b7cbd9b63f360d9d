#!/usr/bin/env bash
# Runs the CityGML fuzzer for a bounded time on a copy of the seed corpus (fuzz/corpus plus the
# heads of the real fixtures), so findings never touch the committed seeds.
set -euo pipefail
fuzzer=$1
seconds=${2:-60}
here=$(cd "$(dirname "$0")" && pwd)
top=$(cd "$here/.." && pwd)
run=$top/fuzz/corpus-run
rm -rf "$run" && mkdir -p "$run"
cp "$here"/corpus/* "$run"/
public=$top/tests/data
for f in "$top"/data/office_floor.gml "$public"/citygml2-sig3d-lod4-building/lod4_building_v2.gml \
         "$public"/citygml1-fzk-haus-lod3/FZK-House-LoD3-KIT-IAI-KHH-V2.gml; do
  [ -f "$f" ] && head -c 16384 "$f" > "$run/head-$(basename "$f")"
done
mkdir -p "$top/fuzz/artifacts"
"$fuzzer" -max_total_time="$seconds" -max_len=16384 -timeout=10 -rss_limit_mb=2048 \
  -artifact_prefix="$top/fuzz/artifacts/" -print_final_stats=1 "$run"
