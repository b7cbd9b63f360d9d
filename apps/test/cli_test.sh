#!/usr/bin/env bash
# The CLI as a user meets it: exit codes 0/1/2, --json on stdout, messages naming the file, outputs
# that a failed run leaves intact. Usage: cli_test.sh BIMLOC SOURCE_DIR SHARED_DATA_DIR
set -u
bimloc=$1; src=$2; shared=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
pass=0; fail=0
check() {  # check NAME EXPECTED_RC CMD...
  local name=$1 want=$2; shift 2
  "$@" >"$tmp/out" 2>"$tmp/err"; local rc=$?
  if [ "$rc" -eq "$want" ]; then pass=$((pass+1)); else fail=$((fail+1)); echo "FAIL $name: rc $rc, expected $want"; sed 's/^/  stderr: /' "$tmp/err" | head -5; fi
}
contains() {  # contains NAME FILE TEXT
  if grep -qF -- "$3" "$2"; then pass=$((pass+1)); else fail=$((fail+1)); echo "FAIL $1: '$3' not in $2:"; head -5 "$2"; fi
}
sig3d=$shared/citygml2-sig3d-lod4-building/lod4_building_v2.gml

check help 0 "$bimloc" --help
contains help-lists-info "$tmp/out" "info"
check unknown-command 2 "$bimloc" frobnicate
check info-help 0 "$bimloc" info --help
check info-missing-arg 2 "$bimloc" info
check sample-help 0 "$bimloc" sample --help

check info-json 0 "$bimloc" info "$sig3d" --json
cp "$tmp/out" "$tmp/info.json"
python3 - "$tmp/info.json" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL info-json content"; }
import json, sys
j = json.load(open(sys.argv[1]))
for k in ("citygml_version", "srs", "epsg", "origin", "bbox_local", "counts", "area_m2", "rooms", "warnings"):
    assert k in j, k
assert j["citygml_version"] == "2.0"
assert j["epsg"] == 25832
assert j["counts"]["Door"] == 2 and j["counts"]["Window"] == 4 and j["counts"]["Room"] == 1, j["counts"]
assert j["origin"]["crs"] == [458868.0, 5438343.0, 112.0], j["origin"]
lat, lon, h = j["origin"]["wgs84"]
assert 49.0 < lat < 49.2 and 8.3 < lon < 8.5, (lat, lon)   # Karlsruhe
assert abs(j["rooms"][0]["floor_area_m2"] - (9.6 * 4.6 + 0.1)) < 1e-7
PY
check info-text 0 "$bimloc" info "$sig3d"
contains info-text-rooms "$tmp/out" "rooms (1)"

# Bad data: exit 1, file and line named.
head -c 20000 "$sig3d" > "$tmp/truncated.gml"
check truncated 1 "$bimloc" info "$tmp/truncated.gml"
contains truncated-message "$tmp/err" "truncated.gml:"
contains truncated-code "$tmp/err" "E101"
check missing-file 1 "$bimloc" info "$tmp/none.gml"
contains missing-file-message "$tmp/err" "none.gml"
printf '<CityModel xmlns="http://example.com/not-citygml"/>' > "$tmp/wrongns.gml"
check wrong-namespace 1 "$bimloc" info "$tmp/wrongns.gml"
contains wrong-namespace-message "$tmp/err" "E102"

# Sampling: outputs written, a failing run leaves the earlier output intact.
check sample-pcd 0 "$bimloc" sample "$sig3d" -o "$tmp/cloud.pcd" --density 50
contains pcd-fields "$tmp/cloud.pcd" "FIELDS x y z normal_x normal_y normal_z label object"
check sample-ply 0 "$bimloc" sample "$sig3d" -o "$tmp/cloud.ply" --per-polygon 10
contains ply-label "$tmp/cloud.ply" "property int label"
before=$(md5sum < "$tmp/cloud.pcd")
check sample-bad-input 1 "$bimloc" sample "$tmp/truncated.gml" -o "$tmp/cloud.pcd"
after=$(md5sum < "$tmp/cloud.pcd")
if [ "$before" = "$after" ]; then pass=$((pass+1)); else fail=$((fail+1)); echo "FAIL earlier output changed"; fi
if ls "$tmp"/*.tmp-* >/dev/null 2>&1; then fail=$((fail+1)); echo "FAIL temporary file left behind"; else pass=$((pass+1)); fi
check sample-bad-class 2 "$bimloc" sample "$sig3d" -o "$tmp/x.pcd" --classes Floor
check sample-bad-ext 2 "$bimloc" sample "$sig3d" -o "$tmp/x.xyz"
check sample-unknown-room 1 "$bimloc" sample "$sig3d" -o "$tmp/x.pcd" --room NoSuchRoom
check sample-room-json 0 "$bimloc" sample "$src/data/office_floor.gml" -o "$tmp/a.pcd" --room Room_OfficeA --json

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
