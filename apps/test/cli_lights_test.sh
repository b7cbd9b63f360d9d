#!/usr/bin/env bash
# `bimloc lights` and `bimloc upview` as a user meets them: outputs, --json, exit codes 0/1/2,
# messages naming the file. Usage: cli_lights_test.sh BIMLOC SOURCE_DIR PUBLIC_DATA_DIR
set -u
bimloc=$1; src=$2; public=$3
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
# Floor plan: 20 m x 12 m + 1 m margins at 2 cm a pixel = 1100 x 700 px (the PNG header's IHDR).
check lights-plan 0 "$bimloc" lights "$floor" -o "$tmp/p.geojson" --plan "$tmp/plan.png"
python3 - "$tmp/plan.png" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL plan size"; }
import struct, sys
d = open(sys.argv[1], "rb").read(24)
assert d[:8] == b"\x89PNG\r\n\x1a\n" and d[12:16] == b"IHDR", d
assert struct.unpack(">II", d[16:24]) == (1100, 700), struct.unpack(">II", d[16:24])
PY
check lights-plan-bad-storey 2 "$bimloc" lights "$floor" -o "$tmp/p2.geojson" --plan "$tmp/plan2.png" --plan-storey 5
test -e "$tmp/p2.geojson" && { fail=$((fail+1)); echo "FAIL bad storey wrote output"; } || pass=$((pass+1))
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
# No prior: identities from the constellation. Two corridor downlights and the meeting room's two
# squares seen by a wide-angle camera are found nowhere else; Office A's pair is Office B's too.
echo '{"width": 1152, "height": 864, "fx": 450, "fy": 450, "cx": 575.5, "cy": 431.5}' > "$tmp/wide.json"
check upview-render-wide 0 "$bimloc" upview render --lights "$tmp/l.geojson" --camera "$tmp/wide.json" \
  --position 10.6,3.6,1.8 --heading 0 --tilt 1 --no-distractor -o "$tmp/wide.png" --json
g=$(python3 -c "import json,sys; print(','.join(map(str, json.load(open(sys.argv[1]))['gravity'])))" "$tmp/out")
check upview-constellation 0 "$bimloc" upview locate "$tmp/wide.png" --lights "$tmp/l.geojson" --camera "$tmp/wide.json" \
  --gravity "$g" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL upview constellation"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
assert j["status"] == "ok" and j["identities"] == "constellation" and j["alternatives"] == [], j
x, y, z = j["position_local"]
assert abs(x - 10.6) < 0.03 and abs(y - 3.6) < 0.03 and abs(z - 1.8) < 0.05, j["position_local"]
assert sorted(j["lights"])[:2] == ["Light_Corridor_4", "Light_Corridor_5"], j["lights"]
PY
check upview-render-twin 0 "$bimloc" upview render --lights "$tmp/l.geojson" --camera "$tmp/cam.json" \
  --position 2.0,1.95,1.5 --heading 0 --tilt 1 --no-distractor -o "$tmp/twin.png" --json
g=$(python3 -c "import json,sys; print(','.join(map(str, json.load(open(sys.argv[1]))['gravity'])))" "$tmp/out")
check upview-constellation-twin 0 "$bimloc" upview locate "$tmp/twin.png" --lights "$tmp/l.geojson" --camera "$tmp/cam.json" \
  --gravity "$g" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL upview constellation twin"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
assert j["status"] == "ambiguous" and len(j["alternatives"]) == 5, j
cands = [j["position_local"]] + [a["position_local"] for a in j["alternatives"]]
assert any(abs(c[0] - 2.0) < 0.05 and abs(c[1] - 1.95) < 0.05 for c in cands), cands
PY
contains upview-constellation-twin-warning "$tmp/err" "symmetric layout"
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
photo=$public/tud-ceiling-images-fixture/user/470_user_photo.jpg
if [ -f "$photo" ]; then
  check upview-detect-photo 0 "$bimloc" upview detect "$photo" --json --overlay "$tmp/photo.png"
  contains photo-linear "$tmp/out" '"linear"'
fi

# Trajectory mode (`upview track`): a synthetic walk along the corridor and back (images, IMU samples
# with bias and noise, ground truth from `upview walk`), tracked and compared with the truth.
echo '{"width": 640, "height": 480, "fx": 420, "fy": 420, "cx": 319.5, "cy": 239.5}' > "$tmp/cam640.json"
check upview-walk 0 "$bimloc" upview walk --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --route "1.25,5;11.25,5;1.25,5" -o "$tmp/walk" --json
heading=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['start_heading_deg'])" "$tmp/out")
check upview-track-help 0 "$bimloc" upview track --help
contains track-help-frames "$tmp/out" "frames.csv"
check upview-track 0 "$bimloc" upview track "$tmp/walk" --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --imu "$tmp/walk/imu.csv" --start 1.25,5 --start-heading "$heading" -o "$tmp/traj.txt" --json
python3 - "$tmp/out" "$tmp/traj.txt" "$tmp/walk/truth.txt" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL upview track content"; }
import json, sys, math
j = json.load(open(sys.argv[1]))
rows = lambda p: [list(map(float, l.split())) for l in open(p) if l.strip() and not l.startswith("#")]
traj, truth = rows(sys.argv[2]), rows(sys.argv[3])
assert len(traj) == len(truth) == j["frames"], (len(traj), len(truth), j["frames"])
assert j["fixes"] >= 5 and j["steps"] > 20, j
err = [math.hypot(a[1] - b[1], a[2] - b[2]) for a, b in zip(traj, truth)]
assert all(abs(a[0] - b[0]) < 1e-5 for a, b in zip(traj, truth))
assert sum(err) / len(err) < 0.2 and err[-1] < 0.2, (sum(err) / len(err), err[-1])
# Heights at the fixes: the camera 1.25 m above the floor (building z 1.0).
for p, a, b in zip(j["points"], traj, truth):
    if p["fixed"]:
        assert abs(a[3] - b[3]) < 0.1, (a, b)
        assert all(i.startswith("Light_Corridor_") for i in p["lights"]), p
# Orientation: the quaternion's heading (camera x axis) within 3° of the truth's (the gyro drifts 0.2°/s: 4° over the walk uncorrected).
def xaxis(q):
    x, y, z, w = q
    return (1 - 2 * (y * y + z * z), 2 * (x * y + w * z))
for a, b in zip(traj, truth):
    ha, hb = xaxis(a[4:8]), xaxis(b[4:8])
    d = math.degrees(math.atan2(ha[0] * hb[1] - ha[1] * hb[0], ha[0] * hb[0] + ha[1] * hb[1]))
    assert abs(d) < 3, d
PY
# Without frames.csv: the file names are the times (not zero-padded here: time order, not name order).
mkdir -p "$tmp/named" && tail -n +2 "$tmp/walk/frames.csv" | while IFS=, read -r img t; do cp "$tmp/walk/$img" "$tmp/named/$t.png"; done
check upview-track-named 0 "$bimloc" upview track "$tmp/named" --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --imu "$tmp/walk/imu.csv" --start 1.25,5 --start-heading "$heading" -o "$tmp/traj_named.txt"
cmp -s "$tmp/traj.txt" "$tmp/traj_named.txt" && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL named images give another trajectory"; }
ls -a "$tmp" "$tmp/walk" | grep -q '\.tmp' && { fail=$((fail+1)); echo "FAIL temporary files left (track)"; } || pass=$((pass+1))
# Without --start the walk must begin where the lights in view name themselves; one corridor light at
# a time never does: exit 1, nothing written.
check upview-track-no-start 1 "$bimloc" upview track "$tmp/walk" --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --imu "$tmp/walk/imu.csv" -o "$tmp/t2.txt"
contains upview-track-no-start-message "$tmp/err" "give --start"
[ -e "$tmp/t2.txt" ] && { fail=$((fail+1)); echo "FAIL track without start wrote output"; } || pass=$((pass+1))
# Two extra downlights by the corridor's west end make the start view a triangle found nowhere else:
# the track starts there with no --start and no --start-heading.
{ cat "$tmp/l.csv"; grep '^Light_Corridor_1,' "$tmp/l.csv" | sed 's/^Light_Corridor_1,/Light_Extra_1,/; s/,1\.25,5,3\.775,/,1.25,5.8,3.775,/';
  grep '^Light_Corridor_1,' "$tmp/l.csv" | sed 's/^Light_Corridor_1,/Light_Extra_2,/; s/,1\.25,5,3\.775,/,2,5.8,3.775,/'; } > "$tmp/l3.csv"
check upview-walk-start 0 "$bimloc" upview walk --lights "$tmp/l3.csv" --camera "$tmp/cam640.json" \
  --route "1.25,5;8.75,5" -o "$tmp/walk3"
check upview-track-auto-start 0 "$bimloc" upview track "$tmp/walk3" --lights "$tmp/l3.csv" --camera "$tmp/cam640.json" \
  --imu "$tmp/walk3/imu.csv" -o "$tmp/traj3.txt" --json
python3 - "$tmp/traj3.txt" "$tmp/walk3/truth.txt" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL upview track auto start"; head -3 "$tmp/traj3.txt"; }
import sys, math
rows = lambda p: [list(map(float, l.split())) for l in open(p) if l.strip() and not l.startswith("#")]
traj, truth = rows(sys.argv[1]), rows(sys.argv[2])
by_t = {round(r[0], 6): r for r in truth}
assert len(traj) >= 0.8 * len(truth), (len(traj), len(truth))
err = [math.hypot(a[1] - by_t[round(a[0], 6)][1], a[2] - by_t[round(a[0], 6)][2]) for a in traj]
assert err[0] < 0.05 and sum(err) / len(err) < 0.2 and err[-1] < 0.2, (err[0], sum(err) / len(err), err[-1])
PY
sed '5s/^\([^,]*\),[^,]*,/\1,nan,/' "$tmp/walk/imu.csv" > "$tmp/imu_nan.csv"
check upview-track-imu-nan 1 "$bimloc" upview track "$tmp/walk" --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --imu "$tmp/imu_nan.csv" --start 1.25,5 -o "$tmp/t3.txt"
contains imu-nan-message "$tmp/err" "imu_nan.csv:5: column ax: 'nan' is not finite"
[ -e "$tmp/t3.txt" ] && { fail=$((fail+1)); echo "FAIL trajectory written on failure"; } || pass=$((pass+1))
{ head -n 3 "$tmp/walk/imu.csv"; sed -n 2p "$tmp/walk/imu.csv"; } > "$tmp/imu_back.csv"
check upview-track-imu-time 1 "$bimloc" upview track "$tmp/walk" --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --imu "$tmp/imu_back.csv" --start 1.25,5 -o "$tmp/t4.txt"
contains imu-time-message "$tmp/err" "imu_back.csv:4: time 0 s is not after"
head -n 3 "$tmp/walk/imu.csv" | cut -d, -f1-6 > "$tmp/imu_cols.csv"
check upview-track-imu-columns 1 "$bimloc" upview track "$tmp/walk" --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --imu "$tmp/imu_cols.csv" --start 1.25,5 -o "$tmp/t5.txt"
contains imu-columns-message "$tmp/err" "imu_cols.csv:2: expected 7 columns"
mkdir -p "$tmp/walk2" && cp "$tmp/walk/000000.png" "$tmp/walk2/" && printf 'image,t\n000000.png,0.25\nmissing.png,0.75\n' > "$tmp/walk2/frames.csv"
check upview-track-missing-image 1 "$bimloc" upview track "$tmp/walk2" --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --imu "$tmp/walk/imu.csv" --start 1.25,5 -o "$tmp/t6.txt"
contains missing-image-message "$tmp/err" "frames.csv:3: image"
printf 'image,t\n000000.png,500\n' > "$tmp/walk2/frames.csv"
check upview-track-outside-imu 1 "$bimloc" upview track "$tmp/walk2" --lights "$tmp/l.geojson" --camera "$tmp/cam640.json" \
  --imu "$tmp/walk/imu.csv" --start 1.25,5 -o "$tmp/t7.txt"
contains outside-imu-message "$tmp/err" "outside the IMU samples"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
