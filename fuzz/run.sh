#!/usr/bin/env bash
# Runs one fuzzer for a bounded time on a copy of its seed corpus (fuzz/corpus/NAME, plus the heads of
# the real CityGML fixtures for the CityGML reader), so findings never touch the committed seeds.
# Usage: fuzz/run.sh BUILD_DIR NAME SECONDS [MAX_LEN]
set -euo pipefail
build=$1
name=$2
seconds=${3:-60}
max_len=${4:-16384}
here=$(cd "$(dirname "$0")" && pwd)
top=$(cd "$here/.." && pwd)
run=$top/fuzz/corpus-run/$name
rm -rf "$run" && mkdir -p "$run"
cp "$here/corpus/$name"/* "$run"/
if [ "$name" = citygml ]; then
  public=$top/tests/data
  for f in "$top"/data/office_floor.gml "$public"/citygml2-sig3d-lod4-building/lod4_building_v2.gml \
           "$public"/citygml1-fzk-haus-lod3/FZK-House-LoD3-KIT-IAI-KHH-V2.gml; do
    [ -f "$f" ] && head -c 16384 "$f" > "$run/head-$(basename "$f")"
  done
fi
mkdir -p "$top/fuzz/artifacts"
"$build/fuzz/fuzz_$name" -max_total_time="$seconds" -max_len="$max_len" -timeout=10 -rss_limit_mb=2048 \
  -artifact_prefix="$top/fuzz/artifacts/$name-" -print_final_stats=1 "$run"
