#!/usr/bin/env bash
# `bimloc images` as a user meets it: build / query / eval, --json keys, exit codes 0/1/2, messages
# naming the file, no half-written database. Usage: cli_images_test.sh BIMLOC SOURCE_DIR PUBLIC_DATA_DIR
set -u
bimloc=$1; src=$2; public=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
. "$(dirname "$0")/cli_lib.sh"
rw=$public/open3d-redwood-livingroom1-rgbd
[ -d "$rw" ] || { echo "FAIL missing $rw"; exit 1; }

check images-help 0 "$bimloc" images --help
check images-unknown 2 "$bimloc" images frobnicate
check images-build-help 0 "$bimloc" images build --help
check images-build-no-output 2 "$bimloc" images build "$rw/color" --labels "$tmp/none.csv"

# Redwood RGB-D: frames 0 and 4 with depth and poses (trajectory.log, see survey/images_test) form the
# database; 1-3 are queries with their true poses.
printf 'image,room\n00000.jpg,living\n00004.jpg,living\n' > "$tmp/db.csv"
printf 'image,room\n00001.jpg,living\n00002.jpg,living\n00003.jpg,living\n' > "$tmp/q.csv"
echo '{"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5}' > "$tmp/cam.json"
check images-build-bad-features 2 "$bimloc" images build "$rw/color" --labels "$tmp/db.csv" --features surf -o "$tmp/x.sqlite"
check images-build 0 "$bimloc" images build "$rw/color" --labels "$tmp/db.csv" --poses "$rw/trajectory.log" \
  --camera "$tmp/cam.json" --depth "$rw/depth" -o "$tmp/db.sqlite" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL build summary"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
assert j["images"] == 2 and j["posed"] == 2 and j["points_depth"] > 500, j
PY
ls -a "$tmp" | grep -q '\.tmp' && { fail=$((fail+1)); echo "FAIL temporary files left"; } || pass=$((pass+1))

check images-query 0 "$bimloc" images query "$tmp/db.sqlite" "$rw/color/00002.jpg" --camera "$tmp/cam.json" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL query content"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
assert j["status"] == "ok" and j["room"] == "living" and 0 < j["confidence"] <= 1, j
assert j["top"][0]["inliers"] >= 15 and {"image", "room", "score", "inliers"} <= set(j["top"][0]), j["top"]
# trajectory.log frame 2: t = (-0.30974, 0.62045, 2.12479); R's first row (-0.26535, 0.04523, -0.96309)
x, y, z = j["position_local"]
assert abs(x + 0.30974) < 0.05 and abs(y - 0.62045) < 0.05 and abs(z - 2.12479) < 0.05, j["position_local"]
w, a, b, c = j["quat_wxyz"]
assert abs(w * w + a * a + b * b + c * c - 1) < 1e-6, j["quat_wxyz"]
r0 = (1 - 2 * (b * b + c * c), 2 * (a * b - c * w), 2 * (a * c + b * w))
assert max(abs(u - v) for u, v in zip(r0, (-0.26535, 0.04523, -0.96309))) < 0.035, r0  # 2 deg
assert j["position_crs"] is None and j["wgs84"] is None  # no model: no CRS
PY
# A prior far from every posed image leaves no candidate: unknown, exit 1.
check images-query-prior-far 1 "$bimloc" images query "$tmp/db.sqlite" "$rw/color/00002.jpg" --prior 50,50,1 --json
contains prior-far-status "$tmp/out" '"status": "failed"'
check images-query-prior-near 0 "$bimloc" images query "$tmp/db.sqlite" "$rw/color/00002.jpg" --prior=-0.3,0.6,1
check images-query-bad-prior 2 "$bimloc" images query "$tmp/db.sqlite" "$rw/color/00002.jpg" --prior 2,2

check images-eval 0 "$bimloc" images eval "$tmp/db.sqlite" "$rw/color" --labels "$tmp/q.csv" --poses "$rw/trajectory.log" \
  --camera "$tmp/cam.json" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL eval content"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
assert j["queries"] == 3 and j["recall_at_1"] == 1.0 and j["recall_at_5"] == 1.0, j
assert j["posed_with_pose"] == 3 and j["within_0.25m_2deg"] == 1.0 and j["median_error_m"] < 0.05, j
PY

# With --model the database records the model's frame: the pose comes out in the CRS (LV95 + LN02) and
# WGS84 too. The 3D points still come from the depth (depth wins over ray casting where both exist).
check images-build-model 0 "$bimloc" images build "$rw/color" --labels "$tmp/db.csv" --poses "$rw/trajectory.log" \
  --camera "$tmp/cam.json" --depth "$rw/depth" --model "$src/data/office_floor.gml" -o "$tmp/dbm.sqlite"
check images-query-crs 0 "$bimloc" images query "$tmp/dbm.sqlite" "$rw/color/00002.jpg" --camera "$tmp/cam.json" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL query crs"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
x, y, z = j["position_local"]
e, n, h = j["position_crs"]
# office_floor.md: building = crs - (2683100, 1247800, 409)
assert abs(e - 2683100 - x) < 1e-6 and abs(n - 1247800 - y) < 1e-6 and abs(h - 409 - z) < 1e-6, j
assert 47.0 < j["wgs84"]["lat"] < 48.0 and 8.0 < j["wgs84"]["lon"] < 9.0, j["wgs84"]
PY

# Bad input: exit 1 with the file named; nothing written.
printf 'image,room\n00000.jpg,living\n99999.jpg,living\n' > "$tmp/missing.csv"
check images-build-missing-image 1 "$bimloc" images build "$rw/color" --labels "$tmp/missing.csv" -o "$tmp/m.sqlite"
contains missing-image-message "$tmp/err" "missing.csv:3: image '99999.jpg' not found"
[ -e "$tmp/m.sqlite" ] && { fail=$((fail+1)); echo "FAIL database written on failure"; } || pass=$((pass+1))
printf '00000.jpg,a\n00000.jpg,b\n' > "$tmp/dup.csv"
check images-build-duplicate 1 "$bimloc" images build "$rw/color" --labels "$tmp/dup.csv" -o "$tmp/d.sqlite"
contains duplicate-message "$tmp/err" "dup.csv:2: duplicate image id '00000.jpg'"
mkdir -p "$tmp/cut"; head -c 20000 "$rw/color/00000.jpg" > "$tmp/cut/00000.jpg"
printf '00000.jpg,a\n' > "$tmp/cut.csv"
check images-build-truncated 1 "$bimloc" images build "$tmp/cut" --labels "$tmp/cut.csv" -o "$tmp/c.sqlite"
contains truncated-message "$tmp/err" "00000.jpg: truncated"
check images-query-not-db 1 "$bimloc" images query "$tmp/cam.json" "$rw/color/00002.jpg"
contains not-db-message "$tmp/err" "cam.json: not a bimloc image database"
check images-query-missing-image 1 "$bimloc" images query "$tmp/db.sqlite" "$tmp/none.jpg"
contains missing-query-message "$tmp/err" "none.jpg"

echo "cli_images: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
