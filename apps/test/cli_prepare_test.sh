#!/usr/bin/env bash
# `bimloc prepare` and the building database as its consumers meet it: the layers GDAL lists, the same
# answers from the database as from the CityGML file (locate, locate --trajectory, upview, images), the
# room path, refusals with the reason, and an earlier database kept when a run fails.
# Usage: cli_prepare_test.sh BIMLOC SOURCE_DIR PUBLIC_DATA_DIR
set -u
bimloc=$1; src=$2; public=$3
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
. "$(dirname "$0")/cli_lib.sh"
floor=$src/data/office_floor.gml
db=$tmp/office.gpkg

check prepare-help 0 "$bimloc" prepare --help
check prepare-no-output 2 "$bimloc" prepare "$floor"
check prepare 0 "$bimloc" prepare "$floor" -o "$db" --json --quiet
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL prepare summary"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
f = j["features"]
assert (f["rooms"], f["openings"], f["lights"], f["transitions"]) == (10, 19, 26, 28), f
assert j["epsg"] == 2056 and len(j["source_sha256"]) == 64, j
PY
check prepare-from-database 2 "$bimloc" prepare "$db" -o "$tmp/again.gpkg"
contains prepare-from-database-message "$tmp/err" "is a building database already"
if command -v ogrinfo >/dev/null; then
  check ogrinfo 0 ogrinfo -ro -so "$db"
  for layer in "rooms (Multi Polygon)" "openings (3D Line String)" "lights (3D Point)" "walkable (Multi Polygon)" \
               "transitions (None)"; do
    contains "ogrinfo $layer" "$tmp/out" "$layer"
  done
fi

# The same answers from the database as from the CityGML file. locate's parallel refinement sums in
# the order its threads finish, so two runs on the same input may differ in the last bits: numbers are
# compared to 1e-9 absolute + 1e-6 relative, everything else exactly.
cat > "$tmp/same.py" <<'PY'
import json, sys
def same(a, b, path="$"):
    if isinstance(a, float) or isinstance(b, float):
        assert abs(a - b) <= 1e-9 + 1e-6 * abs(a), (path, a, b)
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), (path, a.keys(), b.keys())
        for k in a: same(a[k], b[k], path + "." + k)
    elif isinstance(a, list):
        assert len(a) == len(b), (path, len(a), len(b))
        for i, (x, y) in enumerate(zip(a, b)): same(x, y, "%s[%d]" % (path, i))
    else:
        assert a == b, (path, a, b)
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert sys.argv[3] == sys.argv[4], sys.argv[3:]
for k in ("time_ms", "map_ms", "map_from", "model_ms"):
    a.pop(k, None), b.pop(k, None)
if "pcl" in a: a["pcl"].pop("stage_ms", None), b["pcl"].pop("stage_ms", None)
same(a, b)
PY
check simulate 0 "$bimloc" simulate "$floor" --sensor sr4000 --walk --max-frames 6 --noise none -o "$tmp/tof" --quiet
for f in 000000 000002 000004; do
  "$bimloc" locate "$floor" "$tmp/tof/$f.pcd" --json >"$tmp/gml.json" 2>/dev/null; rc_gml=$?
  "$bimloc" locate "$db" "$tmp/tof/$f.pcd" --json >"$tmp/db.json" 2>/dev/null; rc_db=$?
  grep -q '"map_from": "building database"' "$tmp/db.json" && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL map_from"; }
  python3 "$tmp/same.py" "$tmp/gml.json" "$tmp/db.json" "$rc_gml" "$rc_db" && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL locate $f differs"; }
done
check locate-trajectory-model 0 "$bimloc" locate "$floor" "$tmp/tof" --trajectory "$tmp/t_gml.txt" --quiet
check locate-trajectory-db 0 "$bimloc" locate "$db" "$tmp/tof" --trajectory "$tmp/t_db.txt" --quiet
python3 - "$tmp/t_gml.txt" "$tmp/t_db.txt" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL trajectories differ"; }
import sys
a, b = ([[float(v) for v in l.split()] for l in open(p) if l.strip()] for p in sys.argv[1:3])
assert len(a) == len(b) and len(a) >= 5, (len(a), len(b))
assert all(abs(x - y) < 1e-6 for r, s in zip(a, b) for x, y in zip(r, s))
PY
check locate-db-unknown-room 1 "$bimloc" locate "$db" "$tmp/tof/000000.pcd" --room Room_Nowhere
contains locate-db-unknown-room-message "$tmp/err" "no room with gml:id 'Room_Nowhere'"
"$bimloc" locate "$floor" "$tmp/tof/000003.pcd" --method pcl-ndt --json >"$tmp/gml.json" 2>/dev/null; rc_gml=$?
"$bimloc" locate "$db" "$tmp/tof/000003.pcd" --method pcl-ndt --json >"$tmp/db.json" 2>/dev/null; rc_db=$?
python3 "$tmp/same.py" "$tmp/gml.json" "$tmp/db.json" "$rc_gml" "$rc_db" && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL locate --method pcl-ndt differs"; }

# Up-view: the lights layer of the database gives the answer the GeoJSON list gives.
check lights 0 "$bimloc" lights "$floor" -o "$tmp/l.geojson"
echo '{"width": 1152, "height": 864, "fx": 900, "fy": 900, "cx": 575.5, "cy": 431.5}' > "$tmp/cam.json"
check upview-render 0 "$bimloc" upview render --lights "$db" --camera "$tmp/cam.json" --position 1.5,2.1,2.25 \
  --heading 30 -o "$tmp/r.png" --json
for lights in "$tmp/l.geojson" "$db"; do
  "$bimloc" upview locate "$tmp/r.png" --lights "$lights" --camera "$tmp/cam.json" --gravity 0,0,-1 \
    --prior 1.7,2.0 --heading 33 --json >"$tmp/up_$(basename "$lights").json" 2>"$tmp/err"
done
python3 - "$tmp/up_l.geojson.json" "$tmp/up_office.gpkg.json" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL upview differs"; cat "$tmp/err"; }
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert a["status"] == b["status"] == "ok", (a["status"], b["status"])
assert a["lights"] == b["lights"]
assert max(abs(x - y) for x, y in zip(a["position_local"], b["position_local"])) < 1e-3
assert abs(a["heading_deg"] - b["heading_deg"]) < 0.01
assert b["position_crs"][0] > 2683100, b
PY

# The room graph.
check path 0 "$bimloc" path "$db" Room_OfficeA Room_Stair --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL path"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
assert j["doors"] == ["Door_OfficeA_Corridor", "Door_OpenPlan_Corridor", "Door_Stair_OpenPlan"], j
PY
check path-unknown-room 1 "$bimloc" path "$db" Room_OfficeA Room_Nowhere
contains path-unknown-room-message "$tmp/err" "Room_Nowhere"
check path-not-a-database 1 "$bimloc" path "$floor" Room_OfficeA Room_Stair
contains path-not-a-database-message "$tmp/err" "not a building database"

# Reference images: a database with an image database inside answers as the image database does.
rw=$public/open3d-redwood-livingroom1-rgbd
printf 'image,room\n00000.jpg,living\n00004.jpg,living\n' > "$tmp/db.csv"
echo '{"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5}' > "$tmp/rw.json"
check images-build 0 "$bimloc" images build "$rw/color" --labels "$tmp/db.csv" --poses "$rw/trajectory.log" \
  --camera "$tmp/rw.json" --depth "$rw/depth" -o "$tmp/img.sqlite" --quiet
check images-query-no-images 1 "$bimloc" images query "$db" "$rw/color/00002.jpg" --camera "$tmp/rw.json"
contains images-query-no-images-message "$tmp/err" "without reference images"
check prepare-images 0 "$bimloc" prepare "$floor" -o "$tmp/with_images.gpkg" --images "$tmp/img.sqlite" --no-map --quiet
"$bimloc" images query "$tmp/img.sqlite" "$rw/color/00002.jpg" --camera "$tmp/rw.json" --json >"$tmp/q1.json" 2>/dev/null
"$bimloc" images query "$tmp/with_images.gpkg" "$rw/color/00002.jpg" --camera "$tmp/rw.json" --json >"$tmp/q2.json" 2>/dev/null
python3 - "$tmp/q1.json" "$tmp/q2.json" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL images query differs"; }
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
a.pop("timing_ms", None), b.pop("timing_ms", None)
assert a["status"] == "ok" and a == b, (a, b)
PY
# Prepared with --no-map: locate builds the map from the stored model and answers as from the file.
"$bimloc" locate "$tmp/with_images.gpkg" "$tmp/tof/000000.pcd" --json >"$tmp/db.json" 2>/dev/null; rc_db=$?
"$bimloc" locate "$floor" "$tmp/tof/000000.pcd" --json >"$tmp/gml.json" 2>/dev/null; rc_gml=$?
python3 "$tmp/same.py" "$tmp/gml.json" "$tmp/db.json" "$rc_gml" "$rc_db" && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL locate --no-map database differs"; }
# An SQLite file that is not a building database is named as such, not read as CityGML.
python3 -c "import sqlite3,sys; c=sqlite3.connect(sys.argv[1]); c.execute('CREATE TABLE t(x)'); c.commit()" "$tmp/other.gpkg"
check locate-other-sqlite 1 "$bimloc" locate "$tmp/other.gpkg" "$tmp/tof/000000.pcd"
contains locate-other-sqlite-message "$tmp/err" "not a bimloc building database"
check info-other-sqlite 1 "$bimloc" info "$tmp/other.gpkg"
contains info-other-sqlite-message "$tmp/err" "not a bimloc building database"

# Refusals: a newer format, a damaged map; a failing run keeps the earlier database.
cp "$db" "$tmp/newer.gpkg"
python3 -c "import sqlite3,sys; c=sqlite3.connect(sys.argv[1]); c.execute(\"UPDATE bimloc_manifest SET value='7' WHERE key='format_version'\"); c.commit()" "$tmp/newer.gpkg"
check locate-newer-format 1 "$bimloc" locate "$tmp/newer.gpkg" "$tmp/tof/000000.pcd"
contains locate-newer-format-message "$tmp/err" "building database format 7"
contains locate-newer-format-update "$tmp/err" "update bimloc"
cp "$db" "$tmp/damaged.gpkg"
python3 -c "import sqlite3,sys; c=sqlite3.connect(sys.argv[1]); c.execute('UPDATE bimloc_maps SET data=substr(data,1,1000)'); c.commit()" "$tmp/damaged.gpkg"
check locate-damaged-map 1 "$bimloc" locate "$tmp/damaged.gpkg" "$tmp/tof/000000.pcd"
contains locate-damaged-map-message "$tmp/err" "corrupt location map"
sum_before=$(sha256sum "$db" | cut -d' ' -f1)
printf 'id,x_local\nL1,abc\n' > "$tmp/bad_lights.csv"
check prepare-bad-lights 1 "$bimloc" prepare "$floor" -o "$db" --lights "$tmp/bad_lights.csv" --quiet
[ "$(sha256sum "$db" | cut -d' ' -f1)" = "$sum_before" ] && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL earlier database changed"; }
ls -a "$tmp" | grep -q '\.tmp' && { fail=$((fail+1)); echo "FAIL temporary files left"; } || pass=$((pass+1))

# The as-built check: a patch of Office A's floor scanned 3 cm above the model, in the CRS (E = 2683100 + x,
# N = 1247800 + y, H = 410 + z_local; data/office_floor.md §1), as an ASCII PCD.
python3 - "$tmp/floor_crs.pcd" <<'PY'
import sys
pts = [(2683100 + 0.2 + 0.02 * i, 1247800 + 3.0 + 0.02 * j, 410.03) for i in range(21) for j in range(31)]
with open(sys.argv[1], "w") as f:
    f.write("VERSION .7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH %d\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA ascii\n" % (len(pts), len(pts)))
    for p in pts: f.write("%.3f %.3f %.3f\n" % p)
PY
check map-compare-crs 0 "$bimloc" map compare "$db" "$tmp/floor_crs.pcd" --frame crs --json --cloud "$tmp/dev.ply" \
  --plan "$tmp/dev.png" --csv "$tmp/dev.csv"
python3 - "$tmp/out" "$tmp/dev.ply" "$tmp/dev.csv" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL map compare"; head -c 800 "$tmp/out"; }
import json, sys, csv
j = json.load(open(sys.argv[1]))
assert j["scan_points"] == 651 and j["matched_points"] == 651, j
s = {x["id"]: x for x in j["surfaces"]}
f = s["OfficeA_Floor"]
assert f["points"] == 651 and abs(f["mean_m"] - 0.03) < 1e-4 and abs(f["p95_abs_m"] - 0.03) < 1e-4, f
assert 0 < f["coverage"] < 0.2, f
assert s["Storage_Floor"]["points"] == 0 and s["Storage_Floor"]["coverage"] == 0
head = open(sys.argv[2], "rb").read(400)
assert head.startswith(b"ply\nformat binary_little_endian 1.0") and b"element vertex 651\n" in head, head
rows = list(csv.DictReader(open(sys.argv[3])))
assert any(r["id"] == "OfficeA_Floor" and r["points"] == "651" for r in rows)
PY
[ -s "$tmp/dev.png" ] && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL map compare plan"; }
check map-compare-crs-without-frame 1 "$bimloc" map compare "$floor" "$tmp/floor_crs.pcd"
contains map-compare-crs-without-frame-message "$tmp/err" "give --frame crs"
check map-compare-bad-distance 2 "$bimloc" map compare "$floor" "$tmp/floor_crs.pcd" --frame crs --max-distance 0
contains map-compare-bad-distance-message "$tmp/err" "--max-distance"
printf 'VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1000 0 0\n1001 0 0\n' > "$tmp/far.pcd"
check map-compare-far 1 "$bimloc" map compare "$floor" "$tmp/far.pcd" --cloud "$tmp/far.ply"
[ -e "$tmp/far.ply" ] && { fail=$((fail+1)); echo "FAIL a failed map compare wrote its cloud"; } || pass=$((pass+1))
contains map-compare-far-message "$tmp/err" "registered"
check map-unknown 2 "$bimloc" map frobnicate

# Maps from survey scans: PCL's first laser scan of a room is the database, its second is located in it.
scans=$public/pcl-room-scans-ndt
check map-build 0 "$bimloc" map build --scan "hall=$scans/room_scan1.pcd" -o "$tmp/scans.gpkg" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL map build summary"; cat "$tmp/out"; }
import json, sys
j = json.load(open(sys.argv[1]))
r = j["rooms"][0]
assert r["room"] == "hall" and r["walls"] >= 3 and abs(r["floor_z"] + 1.27) < 0.03, r
PY
check locate-scan 0 "$bimloc" locate "$tmp/scans.gpkg" "$scans/room_scan2.pcd" --json
python3 - "$tmp/out" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL locate in scans"; cat "$tmp/out"; }
import json, sys, math
j = json.load(open(sys.argv[1]))
assert j["status"] == "ok" and j["room"] == "hall" and j["method"] == "scans", j
x, y, z = j["position_local"]
# PCL's NDT from the PCL tutorial's guess puts room_scan2's origin at (1.98, 0.06, 0.03) (mapping/test).
assert math.hypot(x - 1.979, y - 0.061) < 0.1, j
PY
check locate-scan-other-room 1 "$bimloc" locate "$tmp/scans.gpkg" "$public/pcl-kinect-pairwise-captures/capture0001.pcd" --gravity 0,1,0
check locate-scan-method 2 "$bimloc" locate "$tmp/scans.gpkg" "$scans/room_scan2.pcd" --method thesis
check locate-model-gravity-baseline 2 "$bimloc" locate "$db" "$tmp/tof/000000.pcd" --gravity 0,1,0 --method thesis
check locate-model-gravity-zero 2 "$bimloc" locate "$db" "$tmp/tof/000000.pcd" --gravity 0,0,0
check info-scan-db 1 "$bimloc" info "$tmp/scans.gpkg"
contains info-scan-db-message "$tmp/err" "holds no building model"
check map-build-bad-scan 2 "$bimloc" map build --scan "$scans/room_scan1.pcd" -o "$tmp/x.gpkg"
check map-build-twice 2 "$bimloc" map build --scan "a=$scans/room_scan1.pcd" --scan "a=$scans/room_scan2.pcd" -o "$tmp/x.gpkg"
check map-build-bad-up 2 "$bimloc" map build --scan "a=$scans/room_scan1.pcd" --up a=0,0,0 -o "$tmp/x.gpkg"
check map-build-up-unknown-room 2 "$bimloc" map build --scan "a=$scans/room_scan1.pcd" --up b=0,0,1 -o "$tmp/x.gpkg"
check map-build-missing 1 "$bimloc" map build --scan "a=$tmp/nope.pcd" -o "$tmp/x.gpkg"
check map-build-no-floor 1 "$bimloc" map build --scan "desk=$public/pcl-kinect-pairwise-captures/capture0001.pcd" -o "$tmp/x.gpkg"
[ -e "$tmp/x.gpkg" ] && { fail=$((fail+1)); echo "FAIL a failed map build wrote its output"; } || pass=$((pass+1))

# Occupancy grids (map_server PGM + YAML): the same grid from the database as from the file.
check grid-file 0 "$bimloc" map grid "$floor" -o "$tmp/grid_file" --png --json
contains grid-json "$tmp/out" '"storey": 0'
check grid-db 0 "$bimloc" map grid "$db" -o "$tmp/grid_db"
cmp -s "$tmp/grid_file/storey_0.pgm" "$tmp/grid_db/storey_0.pgm" && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL grid from the database differs"; }
contains grid-yaml "$tmp/grid_file/storey_0.yaml" 'image: storey_0.pgm'
head -c 2 "$tmp/grid_file/storey_0.pgm" | grep -q P5 && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL not a P5 PGM"; }
[ -s "$tmp/grid_file/storey_0.png" ] && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL --png wrote nothing"; }
check grid-bad-storey 2 "$bimloc" map grid "$floor" --storey 3 -o "$tmp/grid_x"
contains grid-bad-storey-named "$tmp/err" "--storey 3"
check grid-bad-resolution 2 "$bimloc" map grid "$floor" --resolution 0 -o "$tmp/grid_x"
contains grid-bad-resolution-named "$tmp/err" "--resolution"
[ -e "$tmp/grid_x" ] && { fail=$((fail+1)); echo "FAIL a refused grid made its directory"; } || pass=$((pass+1))

# Mapping a walk: the simulated frames anchored to the model, every output there and well formed.
check map-walk 0 "$bimloc" map walk "$db" "$tmp/tof" -o "$tmp/walk" --quiet --json
contains map-walk-json "$tmp/out" '"ok": 6'
[ "$(grep -vc '^#' "$tmp/walk/trajectory.txt")" -eq 6 ] && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL map walk: not 6 poses in trajectory.txt"; }
head -c 200 "$tmp/walk/map.pcd" | grep -q "FIELDS x y z normal_x normal_y normal_z count" && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL map walk: map.pcd fields"; }
contains map-walk-yaml "$tmp/walk/storey_0.yaml" 'image: storey_0.pgm'
[ "$(grep -c . "$tmp/walk/scans.csv")" -eq 7 ] && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL map walk: not 6 scans"; }
cp "$tmp/walk/trajectory.txt" "$tmp/walk_before.txt"
# A frame that is not a PCD file: exit 1 naming it, the earlier output untouched.
mkdir -p "$tmp/walk_bad_frames" && cp "$tmp/tof/"*.pcd "$tmp/walk_bad_frames/" && echo "not a pcd" > "$tmp/walk_bad_frames/000003.pcd"
check map-walk-bad-frame 1 "$bimloc" map walk "$db" "$tmp/walk_bad_frames" -o "$tmp/walk" --quiet
contains map-walk-bad-frame-named "$tmp/err" "000003.pcd"
cmp -s "$tmp/walk/trajectory.txt" "$tmp/walk_before.txt" && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL a failed map walk changed its output"; }
# A start 500 m off: the model's fixes overrule it, and the last frames are placed as without it.
check map-walk-far-start 0 "$bimloc" map walk "$db" "$tmp/tof" -o "$tmp/walk_far" --quiet --start 500,500,0,0
python3 - "$tmp/walk_far/trajectory.txt" "$tmp/walk/trajectory.txt" <<'PY' && pass=$((pass+1)) || { fail=$((fail+1)); echo "FAIL map walk: a far start was not overruled"; }
import sys, math
far, near = ([l.split() for l in open(p) if l.strip() and not l.startswith('#')] for p in sys.argv[1:3])
assert far, "no ok frame"
a, b = far[-1], near[-1]
assert a[0] == b[0], (a, b)
assert math.dist([float(x) for x in a[1:4]], [float(x) for x in b[1:4]]) < 0.02, (a, b)
PY
check map-walk-start-syntax 2 "$bimloc" map walk "$db" "$tmp/tof" -o "$tmp/walk_x" --start 1,2,3
check map-walk-no-frames 1 "$bimloc" map walk "$db" "$tmp/grid_file" -o "$tmp/walk_x"
contains map-walk-no-frames-named "$tmp/err" "no .pcd frames"
[ -e "$tmp/walk_x" ] && { fail=$((fail+1)); echo "FAIL a refused map walk made its directory"; } || pass=$((pass+1))

echo "cli_prepare: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
