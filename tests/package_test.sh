#!/usr/bin/env bash
# Installs the build into a temporary prefix, builds tests/package_consumer against it with
# find_package(bimloc), and runs it on the sample floor (10 rooms, data/office_floor.md §4).
set -euo pipefail
build=$1; src=$2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log"
cmake -S "$src/tests/package_consumer" -B "$tmp/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$tmp/prefix" > "$tmp/configure.log" || { cat "$tmp/configure.log"; exit 1; }
cmake --build "$tmp/consumer" > "$tmp/build.log" || { cat "$tmp/build.log"; exit 1; }
for exe in consumer consumer_all; do
  rooms=$("$tmp/consumer/$exe" "$src/data/office_floor.gml" 2>/dev/null)
  [ "$rooms" = "10" ] || { echo "$exe read $rooms rooms, expected 10"; exit 1; }
done
echo "1 passed, 0 failed"
