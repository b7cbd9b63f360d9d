#!/usr/bin/env bash
# `bimloc lights` and `bimloc upview` as a user meets them: outputs, --json, exit codes 0/1/2,
# messages naming the file. Usage: cli_lights_test.sh BIMLOC SOURCE_DIR SHARED_DATA_DIR
set -u
bimloc=$1; src=$2; shared=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
. "$(dirname "$0")/cli_lib.sh"
floor=$src/data/office_floor.gml

check lights-help 0 "$bimloc" lights --help
check lights-missing-output 2 "$bimloc" lights "$floor"
check lights 0 "$bimloc" lights "$floor" -o "$tmp/l.geojson" --gpkg "$tmp/l.gpkg" --csv "$tmp/l.csv" --json
cp "$tmp/out" "$tmp/lights.json"
python3 - "$tmp/lights.json" "$tmp/l.geojson" "$tmp/l.csv" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL lights content"; }
import json, sys, csv
j = json.load(open(sys.argv[1]))
assert j["lights"] == 26 and j["semantic"] == 26, j
assert j["shapes"] == {"round": 8, "square": 12, "linear": 6}, j["shapes"]
g = json.load(open(sys.argv[2]))
assert g["type"] == "FeatureCollection" and len(g["features"]) == 26
lon, lat = g["features"][0]["geometry"]["coordinates"][:2]
assert 8.0 < lon < 9.0 and 47.0 < lat < 48.0, (lon, lat)
rows = list(csv.DictReader(open(sys.argv[3])))
assert len(rows) == 26 and rows[0]["id"] == "Light_Corridor_1"
PY
[ -s "$tmp/l.gpkg" ] && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL gpkg missing"; }
ls -a "$tmp" | grep -q '\.tmp' && { fail=$((fail+1)); echo "FAIL temporary files left"; } || pass=$((pass+1))

# A surveyor's list: one light moved 20 cm, one extra.
{ echo "id,x_local,y_local,size_m"; tail -n +2 "$tmp/l.csv" | cut -d, -f1,10,11,5 | awk -F, '{print $1","$3","$4","$2}' \
  | sed 's/^Light_WC_1,18.5,/Light_WC_1,18.7,/'; echo "EXTRA_1,16.5,11,0.2"; } > "$tmp/survey.csv"
check lights-merge 0 "$bimloc" lights "$floor" -o "$tmp/m.geojson" --merge "$tmp/survey.csv" --json
contains merge-moved "$tmp/out" '"moved"'
contains merge-extra "$tmp/out" 'EXTRA_1'
contains merge-moved-message "$tmp/err" 'Light_WC_1 moved 0.200 m'

printf 'id,x,y,size_m\nA,0,0,0.6\nA,1,0,0.6\n' > "$tmp/dup.csv"
check lights-merge-duplicate 1 "$bimloc" lights "$floor" -o "$tmp/m2.geojson" --merge "$tmp/dup.csv"
contains duplicate-message "$tmp/err" "dup.csv:3: duplicate id 'A'"
echo '{"keywordz": []}' > "$tmp/rules.json"
check lights-bad-rules 1 "$bimloc" lights "$floor" -o "$tmp/m3.geojson" --rules "$tmp/rules.json"
contains bad-rules-message "$tmp/err" "unknown field 'keywordz'"
check lights-missing-file 1 "$bimloc" lights "$tmp/none.gml" -o "$tmp/x.geojson"
[ -e "$tmp/x.geojson" ] && { fail=$((fail+1)); echo "FAIL output written on failure"; } || pass=$((pass+1))

# Up-view: render a synthetic image of the floor's lights, locate it, compare with the truth.
echo '{"width": 1152, "height": 864, "fx": 900, "fy": 900, "cx": 575.5, "cy": 431.5}' > "$tmp/cam.json"
check upview-help 0 "$bimloc" upview --help
check upview-unknown 2 "$bimloc" upview frobnicate
check upview-render 0 "$bimloc" upview render --lights "$tmp/l.geojson" --camera "$tmp/cam.json" \
  --position 1.5,2.1,2.25 --heading 30 --tilt 1.5 --tilt-azimuth 70 -o "$tmp/r.png" --json
g=$(python3 -c "import json,sys; print(','.join(map(str, json.load(open(sys.argv[1]))['gravity'])))" "$tmp/out")
check upview-locate 0 "$bimloc" upview locate "$tmp/r.png" --lights "$tmp/l.geojson" --camera "$tmp/cam.json" \
  --gravity "$g" --prior 1.7,2.0 --overlay "$tmp/o.png" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL upview locate content"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
x, y, z = j["position_local"]
assert abs(x - 1.5) < 0.02 and abs(y - 2.1) < 0.02 and abs(z - 2.25) < 0.03, j
assert j["lights"] == ["Light_OfficeA_1"], j["lights"]
assert j["position_crs"][0] > 2683100 and 47 < j["wgs84"]["lat"] < 48
for k in ("method", "error_estimate_m", "status"):
    assert k in j
PY
[ -s "$tmp/o.png" ] && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL overlay missing"; }
# The corridor between the lights: only a window at the border, no light.
check upview-render-dark 0 "$bimloc" upview render --lights "$tmp/l.geojson" --camera "$tmp/cam.json" \
  --position 10,5,3.0 --heading 0 -o "$tmp/dark.png"
check upview-no-light 1 "$bimloc" upview locate "$tmp/dark.png" --lights "$tmp/l.geojson" --camera "$tmp/cam.json" --prior 10,5
contains no-light-message "$tmp/err" "no light"
check upview-render-round 0 "$bimloc" upview render --lights "$tmp/l.geojson" --camera "$tmp/cam.json" \
  --position 1.3,5.1,2.8 --heading 10 -o "$tmp/round.png"
check upview-round-no-heading 1 "$bimloc" upview locate "$tmp/round.png" --lights "$tmp/l.geojson" --camera "$tmp/cam.json" --prior 1.2,5
contains round-no-heading-message "$tmp/err" "--heading"
check upview-round-heading 0 "$bimloc" upview locate "$tmp/round.png" --lights "$tmp/l.geojson" --camera "$tmp/cam.json" --prior 1.2,5 --heading 10 --json
contains round-heading-id "$tmp/out" "Light_Corridor_1"
echo "not an image" > "$tmp/bad.jpg"
check upview-unreadable 1 "$bimloc" upview locate "$tmp/bad.jpg" --lights "$tmp/l.geojson" --camera "$tmp/cam.json"
contains unreadable-message "$tmp/err" "bad.jpg: cannot read the image"
check upview-bad-gravity 2 "$bimloc" upview locate "$tmp/r.png" --lights "$tmp/l.geojson" --camera "$tmp/cam.json" --gravity 1,2
check upview-dup-lights 1 "$bimloc" upview locate "$tmp/r.png" --lights "$tmp/dup.csv" --camera "$tmp/cam.json"
contains dup-lights-message "$tmp/err" "duplicate id 'A'"
photo=$shared/tud-ceiling-images-fixture/user/470_user_photo.jpg
if [ -f "$photo" ]; then
  check upview-detect-photo 0 "$bimloc" upview detect "$photo" --json --overlay "$tmp/photo.png"
  contains photo-linear "$tmp/out" '"linear"'
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
