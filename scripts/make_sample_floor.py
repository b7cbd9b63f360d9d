#!/usr/bin/env python3
"""Generate the sample CityGML 2.0 LoD4 office floor used by bimloc's reader tests.

Writes
  data/office_floor.gml        the building (one storey, 10 rooms), LV95 + LN02 coordinates
  data/templates/chair.obj     the chair prototype referenced as an ImplicitGeometry libraryObject

The layout and every expected number are documented, derived by hand, in data/office_floor.md.
The summary printed at the end is recomputed from this script's own data structures and is only a
consistency print: it is not the source of the expected numbers.

Standard library only. Run from anywhere:  python3 scripts/make_sample_floor.py

Conventions (see office_floor.md for the full list)
  * Local coordinates (x east, y north, z up, metres) are relative to E 2 683 100, N 1 247 800,
    H 410.000 (top of the floor slab); the file holds E = 2683100 + x, N = 1247800 + y, H = 410 + z.
  * Interior surfaces (InteriorWallSurface, FloorSurface, CeilingSurface) face INTO their room;
    exterior surfaces (WallSurface, RoofSurface, GroundSurface) face OUT of the building; the
    exterior ring of every polygon is counter-clockwise seen from the side it faces, holes clockwise.
  * A door or window polygon faces into the room that defines it inline.
  * Room solids reference the boundary polygons through OrientableSurface orientation="-" (they
    face inwards); opening polygons fill the holes: "-" in the defining room, a plain reference in
    the other room.
"""

import math
import os
import sys
import xml.etree.ElementTree as ET
from xml.sax.saxutils import escape, quoteattr

# --------------------------------------------------------------------------------------------------
# Constants
# --------------------------------------------------------------------------------------------------

E0, N0, H0 = 2683100.0, 1247800.0, 410.0  # origin corner of the local coordinates
CEIL = 2.8            # clear room height: floor slab top z=0 (410.00), ceiling z=2.8 (412.80)
GROUND_Z = -0.2       # exterior GroundSurface (409.80), bottom of the 0.20 m slab
ROOF_Z = 3.0          # exterior RoofSurface (413.00)
FOOT_X, FOOT_Y = 20.0, 12.0

DOOR_W, DOOR_H = 0.9, 2.1
WIN_W, WIN_H, WIN_SILL = 1.2, 1.5, 0.9

SRS_NAME = "urn:ogc:def:crs,crs:EPSG::2056,crs:EPSG::5728"
CS = "urn:bimloc:codelist:"  # codeSpace prefix: local code lists, not the SIG3D ones

NS = {
    "core": "http://www.opengis.net/citygml/2.0",
    "bldg": "http://www.opengis.net/citygml/building/2.0",
    "gen": "http://www.opengis.net/citygml/generics/2.0",
    "gml": "http://www.opengis.net/gml",
    "xlink": "http://www.w3.org/1999/xlink",
    "xsi": "http://www.w3.org/2001/XMLSchema-instance",
}
SCHEMA_LOCATION = (
    "http://www.opengis.net/citygml/building/2.0 "
    "http://schemas.opengis.net/citygml/building/2.0/building.xsd "
    "http://www.opengis.net/citygml/generics/2.0 "
    "http://schemas.opengis.net/citygml/generics/2.0/generics.xsd"
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GML_PATH = os.path.join(ROOT, "data", "office_floor.gml")
OBJ_PATH = os.path.join(ROOT, "data", "templates", "chair.obj")
CHAIR_LIBRARY_OBJECT = "templates/chair.obj"  # relative to the .gml file

# --------------------------------------------------------------------------------------------------
# Layout data
# --------------------------------------------------------------------------------------------------


class Room:
    def __init__(self, key, name, x0, x1, y0, y1, number, cls, function, usage):
        self.key, self.name = key, name
        self.x0, self.x1, self.y0, self.y1 = x0, x1, y0, y1
        self.number, self.cls, self.function, self.usage = number, cls, function, usage

    @property
    def gml_id(self):
        return "Room_" + self.key


# Document order: the corridor comes first, so its xlinks to doors are forward references.
ROOMS = [
    Room("Corridor", "Corridor", 0, 20, 4, 6, "0.01", "Circulation", "Corridor", "Circulation"),
    Room("OfficeA", "Office A", 0, 4, 0, 4, "0.02", "Office", "Single office", "Office work"),
    Room("OfficeB", "Office B", 4, 8, 0, 4, "0.03", "Office", "Single office", "Office work"),
    Room("Meeting", "Meeting room", 8, 14, 0, 4, "0.04", "Office", "Meeting room", "Meetings"),
    Room("Kitchen", "Kitchen", 14, 17, 0, 4, "0.05", "Ancillary", "Tea kitchen", "Breaks"),
    Room("WC", "WC", 17, 20, 0, 4, "0.06", "Sanitary", "Toilet", "Sanitary"),
    Room("OpenPlan", "Open-plan office", 0, 10, 6, 12, "0.07", "Office", "Open-plan office",
         "Office work"),
    Room("Server", "Server room", 10, 13, 6, 10, "0.08", "Technical", "Server room", "IT"),
    Room("Storage", "Storage room", 13, 20, 6, 12, "0.09", "Ancillary", "Storage", "Storage"),
    Room("Stair", "Stair room", 10, 13, 10, 12, "0.10", "Circulation", "Staircase", "Circulation"),
]
ROOM = {r.key: r for r in ROOMS}


class Opening:
    """A door or window in a wall plane. plane = ('x', c) is the plane x = c, ('y', c) is y = c;
    (s0, s1) is the extent along the wall (y for an 'x' plane, x for a 'y' plane)."""

    def __init__(self, kind, gml_id, name, defined_in, other, plane, s0, s1):
        self.kind, self.gml_id, self.name = kind, gml_id, name
        self.defined_in, self.other = defined_in, other  # room keys; other None = outside
        self.plane, self.s0, self.s1 = plane, s0, s1
        if kind == "Door":
            self.z0, self.z1 = 0.0, DOOR_H
            assert abs((s1 - s0) - DOOR_W) < 1e-9
        else:
            self.z0, self.z1 = WIN_SILL, WIN_SILL + WIN_H
            assert abs((s1 - s0) - WIN_W) < 1e-9
        self.polygon = None  # set by build_openings()

    @property
    def poly_id(self):
        return self.gml_id + "_Poly"


DOORS = [
    Opening("Door", "Door_OfficeA_Corridor", "Door Office A / Corridor", "OfficeA", "Corridor",
            ("y", 4), 2.8, 3.7),
    Opening("Door", "Door_OfficeB_Corridor", "Door Office B / Corridor", "OfficeB", "Corridor",
            ("y", 4), 6.8, 7.7),
    Opening("Door", "Door_Meeting_Corridor", "Door Meeting room / Corridor", "Meeting", "Corridor",
            ("y", 4), 8.5, 9.4),
    Opening("Door", "Door_Kitchen_Corridor", "Door Kitchen / Corridor", "Kitchen", "Corridor",
            ("y", 4), 14.5, 15.4),
    Opening("Door", "Door_WC_Corridor", "Door WC / Corridor", "WC", "Corridor",
            ("y", 4), 17.5, 18.4),
    Opening("Door", "Door_OpenPlan_Corridor", "Door Open-plan office / Corridor", "OpenPlan",
            "Corridor", ("y", 6), 8.5, 9.4),
    Opening("Door", "Door_Server_Corridor", "Door Server room / Corridor", "Server", "Corridor",
            ("y", 6), 10.5, 11.4),
    Opening("Door", "Door_Storage_Corridor", "Door Storage room / Corridor", "Storage", "Corridor",
            ("y", 6), 13.5, 14.4),
    Opening("Door", "Door_Stair_OpenPlan", "Door Stair room / Open-plan office", "Stair", "OpenPlan",
            ("x", 10), 10.5, 11.4),
    Opening("Door", "Door_Corridor_Exterior", "Entrance door", "Corridor", None,
            ("x", 0), 4.5, 5.4),
]

WINDOWS = [
    Opening("Window", "Window_OfficeA_S", "Window Office A", "OfficeA", None, ("y", 0), 1.4, 2.6),
    Opening("Window", "Window_OfficeB_S", "Window Office B", "OfficeB", None, ("y", 0), 5.4, 6.6),
    Opening("Window", "Window_Meeting_S1", "Window Meeting room 1", "Meeting", None,
            ("y", 0), 8.9, 10.1),
    Opening("Window", "Window_Meeting_S2", "Window Meeting room 2", "Meeting", None,
            ("y", 0), 11.9, 13.1),
    Opening("Window", "Window_OpenPlan_N1", "Window Open-plan office N1", "OpenPlan", None,
            ("y", 12), 1.4, 2.6),
    Opening("Window", "Window_OpenPlan_N2", "Window Open-plan office N2", "OpenPlan", None,
            ("y", 12), 4.4, 5.6),
    Opening("Window", "Window_OpenPlan_N3", "Window Open-plan office N3", "OpenPlan", None,
            ("y", 12), 7.4, 8.6),
    Opening("Window", "Window_OpenPlan_W1", "Window Open-plan office W1", "OpenPlan", None,
            ("x", 0), 6.9, 8.1),
    Opening("Window", "Window_OpenPlan_W2", "Window Open-plan office W2", "OpenPlan", None,
            ("x", 0), 9.9, 11.1),
]
OPENINGS = DOORS + WINDOWS

# Ceiling lights: (room, kind, centre x, centre y). Kinds: "panel" 0.6 x 0.6, "downlight" round
# d = 0.2 (16-gon), "linear" 1.5 (x) x 0.1 (y). All 0.05 thick, z 2.75..2.80 (top at the ceiling).
LIGHTS = (
    [("Corridor", "downlight", 1.25 + 2.5 * k, 5.0) for k in range(8)]
    + [("OfficeA", "panel", 1.0, 2.0), ("OfficeA", "panel", 3.0, 2.0),
       ("OfficeB", "panel", 5.0, 2.0), ("OfficeB", "panel", 7.0, 2.0),
       ("Meeting", "panel", 9.5, 2.0), ("Meeting", "panel", 12.5, 2.0),
       ("Kitchen", "panel", 15.5, 2.0),
       ("WC", "panel", 18.5, 2.0)]
    + [("OpenPlan", "linear", x, y) for y in (8.0, 10.0) for x in (2.0, 5.0, 8.0)]
    + [("Server", "panel", 11.5, 8.0),
       ("Storage", "panel", 15.0, 9.0), ("Storage", "panel", 18.0, 9.0),
       ("Stair", "panel", 11.5, 11.0)]
)
LIGHT_Z0, LIGHT_Z1 = 2.75, 2.80
DOWNLIGHT_R, DOWNLIGHT_N = 0.1, 16

# Radiators: one under each window, 1.0 along the wall, 0.1 deep, 0.6 high; 0.1 above the floor
# (z 0.1..0.7) and 0.05 off the wall (0.05..0.15 from the wall plane), centred under the window.
RAD_LEN, RAD_DEPTH, RAD_Z0, RAD_Z1, RAD_GAP = 1.0, 0.1, 0.1, 0.7, 0.05

# Building-level installation: a cable tray in the corridor, under the ceiling.
CABLE_TRAY = (0.5, 19.5, 5.6, 5.9, 2.55, 2.65)

# Furniture: (gml:id, room, template "desk"/"chair", rotation deg about z, ref point x, y, z=0)
FURNITURE = [
    ("Desk_OfficeA_1", "OfficeA", "desk", 90, 0.5, 1.5),
    ("Chair_OfficeA_1", "OfficeA", "chair", 90, 1.2, 1.5),
    ("Desk_OfficeA_2", "OfficeA", "desk", 180, 3.0, 0.6),
    ("Chair_OfficeA_2", "OfficeA", "chair", 180, 3.0, 1.3),
    ("Desk_OfficeB_1", "OfficeB", "desk", 90, 4.5, 1.5),
    ("Chair_OfficeB_1", "OfficeB", "chair", 90, 5.2, 1.5),
    ("Desk_OfficeB_2", "OfficeB", "desk", 180, 7.0, 0.6),
    ("Chair_OfficeB_2", "OfficeB", "chair", 180, 7.0, 1.3),
    ("Desk_Meeting_1", "Meeting", "desk", 0, 11.0, 2.0),
    ("Desk_OpenPlan_1", "OpenPlan", "desk", 0, 3.0, 8.6),
    ("Chair_OpenPlan_1", "OpenPlan", "chair", 0, 3.0, 7.9),
    ("Desk_OpenPlan_2", "OpenPlan", "desk", 180, 3.0, 9.4),
    ("Chair_OpenPlan_2", "OpenPlan", "chair", 180, 3.0, 10.1),
    ("Desk_OpenPlan_3", "OpenPlan", "desk", 0, 6.5, 8.6),
    ("Chair_OpenPlan_3", "OpenPlan", "chair", 0, 6.5, 7.9),
    ("Desk_OpenPlan_4", "OpenPlan", "desk", 180, 6.5, 9.4),
    ("Chair_OpenPlan_4", "OpenPlan", "chair", 180, 6.5, 10.1),
]
DESK_TEMPLATE_ID = "DeskTemplate"  # gml:id of the MultiSurface inside the first desk

# Polygons written in a non-default coordinate encoding (everything else: posList srsDimension=3)
POS_ROOMS = {"WC"}                          # all WC boundary polygons: gml:pos sequences
COORDINATES_POLYGONS = {"Kitchen_Ceiling"}  # legacy gml:coordinates
TIN_POLYGONS = {"Stair_Ceiling"}            # gml:TriangulatedSurface with 2 gml:Triangle patches

# --------------------------------------------------------------------------------------------------
# Geometry helpers (local coordinates)
# --------------------------------------------------------------------------------------------------


def r3(v):
    """Round to the millimetre, the precision written to the file."""
    v = round(v, 3)
    return 0.0 if v == 0 else v


def P(x, y, z):
    return (r3(x), r3(y), r3(z))


def newell(ring):
    """Vector area of an open ring (normal * area)."""
    nx = ny = nz = 0.0
    for i, (x1, y1, z1) in enumerate(ring):
        x2, y2, z2 = ring[(i + 1) % len(ring)]
        nx += (y1 - y2) * (z1 + z2)
        ny += (z1 - z2) * (x1 + x2)
        nz += (x1 - x2) * (y1 + y2)
    return (nx / 2, ny / 2, nz / 2)


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def oriented(ring, normal):
    """The ring, reversed if needed so that it is counter-clockwise seen from `normal`."""
    return list(ring) if dot(newell(ring), normal) > 0 else list(reversed(ring))


class Poly:
    """A planar polygon with holes, or a TriangulatedSurface (triangles != None)."""

    def __init__(self, gml_id, exterior, interiors=(), normal=None, style="posList"):
        self.gml_id = gml_id
        self.style = style  # "posList", "pos", "coordinates", "tin"
        self.normal = normal
        if normal is not None:
            exterior = oriented(exterior, normal)
            interiors = [oriented(h, tuple(-c for c in normal)) for h in interiors]
        self.exterior = list(exterior)
        self.interiors = list(interiors)
        self.triangles = None

    def vector_area(self):
        if self.triangles is not None:
            parts = self.triangles
        else:
            parts = [self.exterior] + self.interiors
        s = [0.0, 0.0, 0.0]
        for ring in parts:
            a = newell(ring)
            s = [s[i] + a[i] for i in range(3)]
        return tuple(s)

    def area(self):
        return math.sqrt(dot(self.vector_area(), self.vector_area()))

    def points(self):
        rings = self.triangles if self.triangles is not None else [self.exterior] + self.interiors
        return [p for ring in rings for p in ring]


def plane_point(plane, s, z):
    axis, c = plane
    return P(c, s, z) if axis == "x" else P(s, c, z)


def wall_polygon(gml_id, plane, s0, s1, z0, z1, normal, openings, style="posList"):
    """Rectangular wall polygon in `plane`. Openings whose bottom lies on the wall's bottom edge
    (doors at floor level) become notches of the exterior ring (a hole may not touch the exterior
    ring); all others become holes."""
    notches = sorted((o for o in openings if abs(o.z0 - z0) < 1e-9), key=lambda o: o.s0)
    holes = [o for o in openings if abs(o.z0 - z0) >= 1e-9]
    outline = [(s0, z0)]
    for o in notches:
        assert s0 < o.s0 < o.s1 < s1
        outline += [(o.s0, z0), (o.s0, o.z1), (o.s1, o.z1), (o.s1, z0)]
    outline += [(s1, z0), (s1, z1), (s0, z1)]
    exterior = [plane_point(plane, s, z) for s, z in outline]
    interiors = []
    for o in holes:
        assert s0 < o.s0 < o.s1 < s1 and z0 < o.z0 < o.z1 < z1
        interiors.append([plane_point(plane, s, z) for s, z in
                          [(o.s0, o.z0), (o.s1, o.z0), (o.s1, o.z1), (o.s0, o.z1)]])
    return Poly(gml_id, exterior, interiors, normal, style)


def horizontal_rect(gml_id, x0, x1, y0, y1, z, normal, style="posList"):
    ring = [P(x0, y0, z), P(x1, y0, z), P(x1, y1, z), P(x0, y1, z)]
    return Poly(gml_id, ring, (), normal, style)


def box(x0, x1, y0, y1, z0, z1):
    """Six outward-facing polygons of an axis-aligned box."""
    faces = [
        ([P(x0, y0, z0), P(x1, y0, z0), P(x1, y1, z0), P(x0, y1, z0)], (0, 0, -1)),
        ([P(x0, y0, z1), P(x1, y0, z1), P(x1, y1, z1), P(x0, y1, z1)], (0, 0, 1)),
        ([P(x0, y0, z0), P(x1, y0, z0), P(x1, y0, z1), P(x0, y0, z1)], (0, -1, 0)),
        ([P(x0, y1, z0), P(x1, y1, z0), P(x1, y1, z1), P(x0, y1, z1)], (0, 1, 0)),
        ([P(x0, y0, z0), P(x0, y1, z0), P(x0, y1, z1), P(x0, y0, z1)], (-1, 0, 0)),
        ([P(x1, y0, z0), P(x1, y1, z0), P(x1, y1, z1), P(x1, y0, z1)], (1, 0, 0)),
    ]
    return [Poly(None, ring, (), n) for ring, n in faces]


def prism(cx, cy, r, n, z0, z1):
    """Outward-facing polygons of a flat n-gon cylinder (vertices on the circle of radius r)."""
    pts = [(cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n))
           for k in range(n)]
    polys = [Poly(None, [P(x, y, z0) for x, y in pts], (), (0, 0, -1)),
             Poly(None, [P(x, y, z1) for x, y in pts], (), (0, 0, 1))]
    for k in range(n):
        (xa, ya), (xb, yb) = pts[k], pts[(k + 1) % n]
        mx, my = (xa + xb) / 2 - cx, (ya + yb) / 2 - cy
        polys.append(Poly(None, [P(xa, ya, z0), P(xb, yb, z0), P(xb, yb, z1), P(xa, ya, z1)], (),
                          (mx, my, 0)))
    return polys


# --------------------------------------------------------------------------------------------------
# Model construction
# --------------------------------------------------------------------------------------------------


class Surface:
    """A boundary surface object (InteriorWallSurface, WallSurface, ...) with one polygon."""

    def __init__(self, cls, gml_id, poly, openings=(), room=None):
        self.cls, self.gml_id, self.poly = cls, gml_id, poly
        self.openings = list(openings)
        self.room = room  # room key, None for exterior surfaces


def room_sides(room):
    """(side, plane, s0, s1, inward normal) for the four walls of a room."""
    return [
        ("S", ("y", room.y0), room.x0, room.x1, (0, 1, 0)),
        ("E", ("x", room.x1), room.y0, room.y1, (-1, 0, 0)),
        ("N", ("y", room.y1), room.x0, room.x1, (0, -1, 0)),
        ("W", ("x", room.x0), room.y0, room.y1, (1, 0, 0)),
    ]


def openings_on(plane, s0, s1, room_key=None):
    out = []
    for o in OPENINGS:
        if o.plane != plane or not (s0 <= o.s0 and o.s1 <= s1):
            continue
        if room_key is not None and room_key not in (o.defined_in, o.other):
            continue
        out.append(o)
    return out


def build_openings():
    for o in OPENINGS:
        room = ROOM[o.defined_in]
        normal = next(n for _, pl, a, b, n in room_sides(room)
                      if pl == o.plane and a <= o.s0 and o.s1 <= b)
        ring = [plane_point(o.plane, s, z) for s, z in
                [(o.s0, o.z0), (o.s1, o.z0), (o.s1, o.z1), (o.s0, o.z1)]]
        o.polygon = Poly(o.poly_id, ring, (), normal)


def build_room_surfaces(room):
    pos = "pos" if room.key in POS_ROOMS else "posList"
    surfaces = []
    for side, plane, s0, s1, normal in room_sides(room):
        ops = openings_on(plane, s0, s1, room.key)
        sid = "%s_Wall_%s" % (room.key, side)
        poly = wall_polygon(sid + "_Poly", plane, s0, s1, 0.0, CEIL, normal, ops, pos)
        surfaces.append(Surface("InteriorWallSurface", sid, poly, ops, room.key))
    for cls, sid, z, normal in (("FloorSurface", room.key + "_Floor", 0.0, (0, 0, 1)),
                                ("CeilingSurface", room.key + "_Ceiling", CEIL, (0, 0, -1))):
        style = pos
        if sid in COORDINATES_POLYGONS:
            style = "coordinates"
        poly = horizontal_rect(sid + "_Poly", room.x0, room.x1, room.y0, room.y1, z, normal, style)
        if sid in TIN_POLYGONS:
            a, b, c, d = poly.exterior
            poly.style = "tin"
            poly.triangles = [[a, b, c], [a, c, d]]
        surfaces.append(Surface(cls, sid, poly, (), room.key))
    return surfaces


def build_exterior_surfaces():
    surfaces = []
    sides = [
        ("S", ("y", 0.0), 0.0, FOOT_X, (0, -1, 0)),
        ("E", ("x", FOOT_X), 0.0, FOOT_Y, (1, 0, 0)),
        ("N", ("y", FOOT_Y), 0.0, FOOT_X, (0, 1, 0)),
        ("W", ("x", 0.0), 0.0, FOOT_Y, (-1, 0, 0)),
    ]
    for side, plane, s0, s1, normal in sides:
        ops = [o for o in openings_on(plane, s0, s1) if o.other is None]
        sid = "Ext_Wall_" + side
        poly = wall_polygon(sid + "_Poly", plane, s0, s1, GROUND_Z, ROOF_Z, normal, ops)
        surfaces.append(Surface("WallSurface", sid, poly, ops))
    surfaces.append(Surface("RoofSurface", "Ext_Roof", horizontal_rect(
        "Ext_Roof_Poly", 0, FOOT_X, 0, FOOT_Y, ROOF_Z, (0, 0, 1))))
    surfaces.append(Surface("GroundSurface", "Ext_Ground", horizontal_rect(
        "Ext_Ground_Poly", 0, FOOT_X, 0, FOOT_Y, GROUND_Z, (0, 0, -1))))
    return surfaces


class Installation:
    def __init__(self, gml_id, name, cls, function, polys, room, info):
        self.gml_id, self.name, self.cls, self.function = gml_id, name, cls, function
        self.polys, self.room, self.info = polys, room, info


def build_lights():
    out, count = [], {}
    for room, kind, cx, cy in LIGHTS:
        count[room] = count.get(room, 0) + 1
        gid = "Light_%s_%d" % (room, count[room])
        if kind == "panel":
            polys = box(cx - 0.3, cx + 0.3, cy - 0.3, cy + 0.3, LIGHT_Z0, LIGHT_Z1)
            size, func = "0.6 x 0.6 x 0.05", "Ceiling panel light"
        elif kind == "linear":
            polys = box(cx - 0.75, cx + 0.75, cy - 0.05, cy + 0.05, LIGHT_Z0, LIGHT_Z1)
            size, func = "1.5 x 0.1 x 0.05", "Linear LED luminaire"
        else:
            polys = prism(cx, cy, DOWNLIGHT_R, DOWNLIGHT_N, LIGHT_Z0, LIGHT_Z1)
            size, func = "d 0.2 x 0.05 (16-gon)", "Downlight"
        out.append(Installation(gid, "Ceiling light", "Luminaire", func, polys, room,
                                (kind, cx, cy, (LIGHT_Z0 + LIGHT_Z1) / 2, size)))
    return out


def build_radiators():
    out, count = [], {}
    for w in WINDOWS:
        count[w.defined_in] = count.get(w.defined_in, 0) + 1
        gid = "Radiator_%s_%d" % (w.defined_in, count[w.defined_in])
        axis, c = w.plane
        mid = (w.s0 + w.s1) / 2
        room = ROOM[w.defined_in]
        inward = next(n for _, pl, a, b, n in room_sides(room) if pl == w.plane)
        sign = inward[0] if axis == "x" else inward[1]
        d0, d1 = c + sign * RAD_GAP, c + sign * (RAD_GAP + RAD_DEPTH)
        d0, d1 = min(d0, d1), max(d0, d1)
        s0, s1 = mid - RAD_LEN / 2, mid + RAD_LEN / 2
        if axis == "x":
            polys = box(d0, d1, s0, s1, RAD_Z0, RAD_Z1)
        else:
            polys = box(s0, s1, d0, d1, RAD_Z0, RAD_Z1)
        out.append(Installation(gid, "Radiator", "Heating", "Radiator", polys, w.defined_in,
                                ("radiator", w.gml_id)))
    return out


def build_cable_tray():
    x0, x1, y0, y1, z0, z1 = CABLE_TRAY
    return Installation("CableTray_Corridor", "Cable tray", "Electrical", "Cable tray",
                        box(x0, x1, y0, y1, z0, z1), None, ("tray",))


def desk_template():
    """Desk 1.6 x 0.8 m, top at 0.75 m, origin at the centre of the footprint on the floor; the
    user sits on the -y side. Top board z 0.72..0.75, two side panels 0.05 x 0.7 x 0.72."""
    return (box(-0.8, 0.8, -0.4, 0.4, 0.72, 0.75)
            + box(-0.8, -0.75, -0.35, 0.35, 0.0, 0.72)
            + box(0.75, 0.8, -0.35, 0.35, 0.0, 0.72))


def chair_template():
    """Chair on a 0.45 x 0.45 footprint, origin at its centre on the floor; it faces +y (the
    backrest is on the -y side). Returns (name, box) parts."""
    h = 0.225
    t = 0.04
    parts = [("seat", (-h, h, -h, h, 0.40, 0.45))]
    for i, (sx, sy) in enumerate(((-1, -1), (1, -1), (1, 1), (-1, 1))):
        xa, xb = (-h, -h + t) if sx < 0 else (h - t, h)
        ya, yb = (-h, -h + t) if sy < 0 else (h - t, h)
        parts.append(("leg%d" % (i + 1), (xa, xb, ya, yb, 0.0, 0.40)))
    parts.append(("backrest", (-h, h, -h, -h + t, 0.45, 0.90)))
    return parts


def rotation_matrix(deg):
    c = {0: 1, 90: 0, 180: -1, 270: 0}[deg]
    s = {0: 0, 90: 1, 180: 0, 270: -1}[deg]
    return [c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]


def transform(m, p, ref):
    x, y, z = p
    return tuple(m[4 * i] * x + m[4 * i + 1] * y + m[4 * i + 2] * z + m[4 * i + 3] + ref[i]
                 for i in range(3))


# --------------------------------------------------------------------------------------------------
# XML output
# --------------------------------------------------------------------------------------------------


def fmt(v):
    s = "%.3f" % v
    s = s.rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def world(p):
    return (E0 + p[0], N0 + p[1], H0 + p[2])


class Writer:
    def __init__(self):
        self.lines = []
        self.stack = []

    def _attrs(self, attrs):
        return "".join(" %s=%s" % (k, quoteattr(str(v))) for k, v in attrs)

    def open(self, tag, *attrs):
        self.lines.append("  " * len(self.stack) + "<%s%s>" % (tag, self._attrs(attrs)))
        self.stack.append(tag)

    def close(self, tag):
        assert self.stack.pop() == tag, tag
        self.lines.append("  " * len(self.stack) + "</%s>" % tag)

    def leaf(self, tag, text=None, *attrs):
        ind = "  " * len(self.stack)
        if text is None:
            self.lines.append(ind + "<%s%s/>" % (tag, self._attrs(attrs)))
        else:
            self.lines.append(ind + "<%s%s>%s</%s>" % (tag, self._attrs(attrs), escape(text), tag))

    def text(self):
        assert not self.stack
        return "\n".join(self.lines) + "\n"


def ring_points(ring, absolute, close=True):
    pts = list(ring) + ([ring[0]] if close else [])
    if absolute:
        pts = [world(p) for p in pts]
    return pts


def emit_ring(w, tag, ring, style, absolute):
    pts = ring_points(ring, absolute)
    w.open(tag)
    w.open("gml:LinearRing")
    if style == "pos":
        for p in pts:
            w.leaf("gml:pos", " ".join(fmt(c) for c in p))
    elif style == "coordinates":
        w.leaf("gml:coordinates", " ".join(",".join(fmt(c) for c in p) for p in pts),
               ("decimal", "."), ("cs", ","), ("ts", " "))
    else:
        w.leaf("gml:posList", " ".join(fmt(c) for p in pts for c in p), ("srsDimension", "3"))
    w.close("gml:LinearRing")
    w.close(tag)


def emit_polygon(w, poly, absolute=True):
    if poly.style == "tin":
        w.open("gml:TriangulatedSurface", ("gml:id", poly.gml_id))
        w.open("gml:trianglePatches")
        for tri in poly.triangles:
            w.open("gml:Triangle")
            emit_ring(w, "gml:exterior", tri, "posList", absolute)
            w.close("gml:Triangle")
        w.close("gml:trianglePatches")
        w.close("gml:TriangulatedSurface")
        return
    attrs = [("gml:id", poly.gml_id)] if poly.gml_id else []
    w.open("gml:Polygon", *attrs)
    emit_ring(w, "gml:exterior", poly.exterior, poly.style, absolute)
    for hole in poly.interiors:
        emit_ring(w, "gml:interior", hole, poly.style, absolute)
    w.close("gml:Polygon")


def emit_multisurface(w, prop, polys, gml_id=None, absolute=True):
    w.open(prop)
    w.open("gml:MultiSurface", *([("gml:id", gml_id)] if gml_id else []))
    for poly in polys:
        w.open("gml:surfaceMember")
        emit_polygon(w, poly, absolute)
        w.close("gml:surfaceMember")
    w.close("gml:MultiSurface")
    w.close(prop)


def emit_codes(w, kind, cls, function, usage=None):
    w.leaf("bldg:class", cls, ("codeSpace", CS + kind + "_class"))
    w.leaf("bldg:function", function, ("codeSpace", CS + kind + "_function"))
    if usage is not None:
        w.leaf("bldg:usage", usage, ("codeSpace", CS + kind + "_usage"))


def emit_opening(w, o, inline):
    if not inline:
        w.leaf("bldg:opening", None, ("xlink:href", "#" + o.gml_id))
        return
    tag = "bldg:" + o.kind
    w.open("bldg:opening")
    w.open(tag, ("gml:id", o.gml_id))
    w.leaf("gml:name", o.name)
    emit_multisurface(w, "bldg:lod4MultiSurface", [o.polygon])
    w.close(tag)
    w.close("bldg:opening")


def emit_boundary_surface(w, s):
    tag = "bldg:" + s.cls
    w.open("bldg:boundedBy")
    w.open(tag, ("gml:id", s.gml_id))
    emit_multisurface(w, "bldg:lod4MultiSurface", [s.poly])
    for o in s.openings:
        emit_opening(w, o, inline=(s.room is not None and o.defined_in == s.room))
    w.close(tag)
    w.close("bldg:boundedBy")


def solid_members(room, surfaces):
    """(polygon id, reversed) for the room's lod4Solid shell."""
    members = [(s.poly.gml_id, True) for s in surfaces]
    seen = set()
    for s in surfaces:
        for o in s.openings:
            if o.gml_id not in seen:
                seen.add(o.gml_id)
                members.append((o.poly_id, o.defined_in == room.key))
    return members


def emit_solid(w, room, members):
    w.open("bldg:lod4Solid")
    w.open("gml:Solid", ("gml:id", room.gml_id + "_Solid"))
    w.open("gml:exterior")
    w.open("gml:CompositeSurface")
    for pid, rev in members:
        if rev:
            w.open("gml:surfaceMember")
            w.open("gml:OrientableSurface", ("orientation", "-"))
            w.leaf("gml:baseSurface", None, ("xlink:href", "#" + pid))
            w.close("gml:OrientableSurface")
            w.close("gml:surfaceMember")
        else:
            w.leaf("gml:surfaceMember", None, ("xlink:href", "#" + pid))
    w.close("gml:CompositeSurface")
    w.close("gml:exterior")
    w.close("gml:Solid")
    w.close("bldg:lod4Solid")


def emit_installation(w, prop, inst):
    w.open(prop)
    w.open("bldg:IntBuildingInstallation", ("gml:id", inst.gml_id))
    w.leaf("gml:name", inst.name)
    emit_codes(w, "IntBuildingInstallation", inst.cls, inst.function)
    w.open("bldg:lod4Geometry")
    w.open("gml:MultiSurface")
    for poly in inst.polys:
        w.open("gml:surfaceMember")
        emit_polygon(w, poly)
        w.close("gml:surfaceMember")
    w.close("gml:MultiSurface")
    w.close("bldg:lod4Geometry")
    w.close("bldg:IntBuildingInstallation")
    w.close(prop)


def emit_furniture(w, item, state):
    gid, room, template, deg, x, y = item
    m = rotation_matrix(deg)
    w.open("bldg:interiorFurniture")
    w.open("bldg:BuildingFurniture", ("gml:id", gid))
    if template == "desk":
        w.leaf("gml:name", "Desk")
        emit_codes(w, "BuildingFurniture", "Office furniture", "Desk")
    else:
        w.leaf("gml:name", "Office chair")
        emit_codes(w, "BuildingFurniture", "Office furniture", "Chair")
    w.open("bldg:lod4ImplicitRepresentation")
    w.open("core:ImplicitGeometry")
    if template == "chair":
        w.leaf("core:mimeType", "model/obj")
    w.leaf("core:transformationMatrix", " ".join(str(v) for v in m))
    if template == "chair":
        w.leaf("core:libraryObject", CHAIR_LIBRARY_OBJECT)
    else:
        if not state.get("desk_written"):
            state["desk_written"] = True
            emit_multisurface(w, "core:relativeGMLGeometry", desk_template(), DESK_TEMPLATE_ID,
                              absolute=False)
        else:
            w.leaf("core:relativeGMLGeometry", None, ("xlink:href", "#" + DESK_TEMPLATE_ID))
    w.open("core:referencePoint")
    w.open("gml:Point")
    w.leaf("gml:pos", " ".join(fmt(c) for c in world((x, y, 0.0))), ("srsDimension", "3"))
    w.close("gml:Point")
    w.close("core:referencePoint")
    w.close("core:ImplicitGeometry")
    w.close("bldg:lod4ImplicitRepresentation")
    w.close("bldg:BuildingFurniture")
    w.close("bldg:interiorFurniture")


def emit_room(w, room, surfaces, installations, state):
    w.open("bldg:interiorRoom")
    w.open("bldg:Room", ("gml:id", room.gml_id))
    w.leaf("gml:name", room.name)
    w.open("gen:stringAttribute", ("name", "roomNumber"))
    w.leaf("gen:value", room.number)
    w.close("gen:stringAttribute")
    emit_codes(w, "Room", room.cls, room.function, room.usage)
    emit_solid(w, room, solid_members(room, surfaces))
    for s in surfaces:
        emit_boundary_surface(w, s)
    for item in FURNITURE:
        if item[1] == room.key:
            emit_furniture(w, item, state)
    for inst in installations:
        if inst.room == room.key:
            emit_installation(w, "bldg:roomInstallation", inst)
    w.close("bldg:Room")
    w.close("bldg:interiorRoom")


def write_gml(model):
    w = Writer()
    w.lines.append('<?xml version="1.0" encoding="UTF-8"?>')
    w.lines.append("<!-- Generated by scripts/make_sample_floor.py; layout and expected numbers: "
                   "data/office_floor.md -->")
    attrs = [("xmlns:" + k, v) for k, v in NS.items()]
    attrs.append(("xsi:schemaLocation", SCHEMA_LOCATION))
    w.open("core:CityModel", *attrs)
    w.leaf("gml:name", "bimloc sample LoD4 office floor")
    lo, hi = model["envelope"]
    w.open("gml:boundedBy")
    w.open("gml:Envelope", ("srsName", SRS_NAME), ("srsDimension", "3"))
    w.leaf("gml:lowerCorner", " ".join(fmt(c) for c in lo))
    w.leaf("gml:upperCorner", " ".join(fmt(c) for c in hi))
    w.close("gml:Envelope")
    w.close("gml:boundedBy")
    w.open("core:cityObjectMember")
    w.open("bldg:Building", ("gml:id", "Building_OfficeFloor"))
    w.leaf("gml:name", "Office floor sample building")
    emit_codes(w, "Building", "Commercial", "Office building", "Office")
    w.leaf("bldg:measuredHeight", "3.0", ("uom", "m"))
    w.leaf("bldg:storeysAboveGround", "1")
    w.leaf("bldg:storeyHeightsAboveGround", "3.0", ("uom", "m"))
    emit_installation(w, "bldg:interiorBuildingInstallation", model["tray"])
    for s in model["exterior"]:
        emit_boundary_surface(w, s)
    state = {}
    for room in ROOMS:
        emit_room(w, room, model["rooms"][room.key], model["installations"], state)
    w.close("bldg:Building")
    w.close("core:cityObjectMember")
    w.close("core:CityModel")
    return w.text()


def write_obj():
    lines = [
        "# bimloc chair prototype (ImplicitGeometry libraryObject of data/office_floor.gml)",
        "# Generated by scripts/make_sample_floor.py.",
        "# Units: metres. Axes: z UP (same axes as the CityGML prototype coordinates, NOT the",
        "# y-up convention of many modelling tools). Origin: centre of the 0.45 x 0.45 m footprint",
        "# on the floor. The chair faces +y; the backrest is on the -y side.",
        "# Parts: seat 0.45x0.45x0.05 (z 0.40..0.45), 4 legs 0.04x0.04x0.40, backrest 0.45x0.04x0.45",
        "# (z 0.45..0.90). Faces are counter-clockwise seen from outside (outward normals).",
    ]
    # 8 vertices per box; faces listed counter-clockwise seen from outside.
    faces = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (3, 7, 6, 2), (0, 4, 7, 3), (1, 2, 6, 5)]
    base = 0
    for name, (x0, x1, y0, y1, z0, z1) in chair_template():
        verts = [P(x0, y0, z0), P(x1, y0, z0), P(x1, y1, z0), P(x0, y1, z0),
                 P(x0, y0, z1), P(x1, y0, z1), P(x1, y1, z1), P(x0, y1, z1)]
        centre = tuple((a + b) / 2 for a, b in zip(verts[0], verts[6]))
        lines.append("o " + name)
        lines += ["v %s %s %s" % tuple(fmt(c) for c in v) for v in verts]
        for f in faces:
            ring = [verts[i] for i in f]
            out = tuple(ring[0][i] - centre[i] for i in range(3))
            assert dot(newell(ring), out) > 0, (name, f)
            lines.append("f " + " ".join(str(base + i + 1) for i in f))
        base += 8
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------------
# Build, write, validate, consistency print
# --------------------------------------------------------------------------------------------------


def build_model():
    build_openings()
    rooms = {r.key: build_room_surfaces(r) for r in ROOMS}
    exterior = build_exterior_surfaces()
    installations = build_lights() + build_radiators()
    tray = build_cable_tray()
    # Envelope over everything placed in the world (explicit and instanced geometry).
    pts = []
    for surfaces in rooms.values():
        for s in surfaces:
            pts += s.poly.points()
    for s in exterior:
        pts += s.poly.points()
    for inst in installations + [tray]:
        for poly in inst.polys:
            pts += poly.points()
    for _, _, template, deg, x, y in FURNITURE:
        m = rotation_matrix(deg)
        tpl = desk_template() if template == "desk" else [
            p for _, b in chair_template() for p in box(*b)]
        for poly in tpl:
            pts += [transform(m, p, (x, y, 0.0)) for p in poly.exterior]
    lo = world(tuple(min(p[i] for p in pts) for i in range(3)))
    hi = world(tuple(max(p[i] for p in pts) for i in range(3)))
    return {"rooms": rooms, "exterior": exterior, "installations": installations, "tray": tray,
            "envelope": (lo, hi)}


def validate(text):
    """Well-formedness, unique gml:ids, resolvable xlinks, polygon orientation."""
    root = ET.fromstring(text)
    gid = "{%s}id" % NS["gml"]
    href = "{%s}href" % NS["xlink"]
    ids = [e.get(gid) for e in root.iter() if e.get(gid) is not None]
    assert len(ids) == len(set(ids)), "duplicate gml:id"
    ids = set(ids)
    hrefs = [e.get(href) for e in root.iter() if e.get(href) is not None]
    missing = [h for h in hrefs if h[1:] not in ids]
    assert not missing, "unresolved xlinks: %s" % missing
    return root, len(ids), len(hrefs)


def check_model(model):
    """Orientation and closed room solids (from the generator's own structures)."""
    for room in ROOMS:
        surfaces = model["rooms"][room.key]
        by_id = {s.poly.gml_id: s.poly for s in surfaces}
        by_id.update({o.poly_id: o.polygon for o in OPENINGS})
        total = [0.0, 0.0, 0.0]
        vol = 0.0
        for pid, rev in solid_members(room, surfaces):
            poly = by_id[pid]
            va = poly.vector_area()
            if rev:
                va = tuple(-c for c in va)
            total = [total[i] + va[i] for i in range(3)]
            vol += dot(poly.points()[0], va) / 3.0
        assert all(abs(c) < 1e-9 for c in total), (room.key, total)
        expect = (room.x1 - room.x0) * (room.y1 - room.y0) * CEIL
        assert abs(vol - expect) < 1e-9, (room.key, vol, expect)
    return True


def consistency_print(model, root, n_ids, n_hrefs):
    def count(tag):
        ns, local = tag.split(":")
        return sum(1 for _ in root.iter("{%s}%s" % (NS[ns], local)))

    print("office_floor.gml: %d gml:ids, %d xlink:href (all resolve)" % (n_ids, n_hrefs))
    print("envelope: %s / %s" % tuple(" ".join(fmt(c) for c in p) for p in model["envelope"]))
    print("\nConsistency print (recomputed from the generator's data; the expected numbers are "
          "the hand derivation in office_floor.md):")
    areas = {}
    polys = {}

    def add(cls, poly, times=1):
        areas[cls] = areas.get(cls, 0.0) + times * poly.area()
        polys[cls] = polys.get(cls, 0) + times * (len(poly.triangles) if poly.triangles else 1)

    for surfaces in model["rooms"].values():
        for s in surfaces:
            add(s.cls, s.poly)
    for s in model["exterior"]:
        add(s.cls, s.poly)
    for o in OPENINGS:
        add(o.kind, o.polygon)
    for inst in model["installations"] + [model["tray"]]:
        for poly in inst.polys:
            add("IntBuildingInstallation", poly)
    n_desks = sum(1 for f in FURNITURE if f[2] == "desk")
    n_chairs = sum(1 for f in FURNITURE if f[2] == "chair")
    for poly in desk_template():
        add("BuildingFurniture (desks, placed)", poly, n_desks)
    for _, b in chair_template():
        for poly in box(*b):
            add("BuildingFurniture (chairs, placed, from OBJ)", poly, n_chairs)
    classes = ["Building", "Room", "InteriorWallSurface", "FloorSurface", "CeilingSurface",
               "WallSurface", "RoofSurface", "GroundSurface", "Door", "Window",
               "IntBuildingInstallation", "BuildingFurniture", "ImplicitGeometry"]
    print("  %-45s %7s %9s %14s" % ("class", "objects", "polygons", "area m2"))
    for c in classes:
        print("  %-45s %7d %9s %14s" % (c, count("bldg:" + c if c != "ImplicitGeometry"
                                                  else "core:ImplicitGeometry"),
                                         polys.get(c, ""),
                                         ("%.6f" % areas[c]) if c in areas else ""))
    for c in sorted(k for k in areas if k.startswith("BuildingFurniture (")):
        print("  %-45s %7s %9d %14.6f" % (c, "", polys[c], areas[c]))
    print("  Polygons %d, Triangles %d, gml:pos rings with pos %d, gml:coordinates %d"
          % (count("gml:Polygon"), count("gml:Triangle"),
             sum(1 for r in root.iter("{%s}LinearRing" % NS["gml"])
                 if r.find("{%s}pos" % NS["gml"]) is not None),
             count("gml:coordinates")))
    print("\n  room            floor m2  walls m2  volume m3  openings")
    for room in ROOMS:
        ss = model["rooms"][room.key]
        fl = sum(s.poly.area() for s in ss if s.cls == "FloorSurface")
        wa = sum(s.poly.area() for s in ss if s.cls == "InteriorWallSurface")
        ops = sorted({o.gml_id for s in ss for o in s.openings})
        print("  %-14s %9.3f %9.3f %10.3f  %s" % (room.key, fl, wa, fl * CEIL, ", ".join(ops)))
    dl = prism(0, 0, DOWNLIGHT_R, DOWNLIGHT_N, LIGHT_Z0, LIGHT_Z1)
    print("\n  one downlight as written (mm-rounded vertices): %.6f m2 (ideal 16-gon 0.092444)"
          % sum(p.area() for p in dl))
    print("\n  implicit placements (world bbox, local coordinates):")
    for gid, _, template, deg, x, y in FURNITURE:
        m = rotation_matrix(deg)
        tpl = desk_template() if template == "desk" else [
            p for _, b in chair_template() for p in box(*b)]
        pts = [transform(m, p, (x, y, 0.0)) for poly in tpl for p in poly.exterior]
        lo = [min(p[i] for p in pts) for i in range(3)]
        hi = [max(p[i] for p in pts) for i in range(3)]
        print("    %-18s x %s..%s  y %s..%s  z %s..%s" % (
            gid, fmt(lo[0]), fmt(hi[0]), fmt(lo[1]), fmt(hi[1]), fmt(lo[2]), fmt(hi[2])))
    back = chair_template()[-1][1]
    for gid in ("Chair_OfficeA_1", "Chair_OpenPlan_2"):
        _, _, _, deg, x, y = next(f for f in FURNITURE if f[0] == gid)
        m = rotation_matrix(deg)
        pts = [transform(m, p, (x, y, 0.0)) for poly in box(*back) for p in poly.exterior]
        print("    %s backrest: x %s..%s  y %s..%s" % (
            gid, fmt(min(p[0] for p in pts)), fmt(max(p[0] for p in pts)),
            fmt(min(p[1] for p in pts)), fmt(max(p[1] for p in pts))))


def main():
    model = build_model()
    check_model(model)
    text = write_gml(model)
    root, n_ids, n_hrefs = validate(text)
    os.makedirs(os.path.dirname(OBJ_PATH), exist_ok=True)
    with open(GML_PATH, "w", encoding="utf-8") as f:
        f.write(text)
    with open(OBJ_PATH, "w", encoding="utf-8") as f:
        f.write(write_obj())
    print("wrote %s (%d bytes)" % (os.path.relpath(GML_PATH, ROOT), len(text.encode())))
    print("wrote %s" % os.path.relpath(OBJ_PATH, ROOT))
    consistency_print(model, root, n_ids, n_hrefs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
