#!/usr/bin/env python3
"""Writes the binary mesh fixtures next to this script (they are committed; rerun only to change them).

cube_binary_le.ply  binary_little_endian: float32 x y z among skipped properties (a list included),
                    12 triangles with list uint8 int32 vertex_indices, then a skipped edge element.
cube_binary_be.ply  binary_big_endian: double x y z, 6 quads with list uchar uint vertex_index.
cube_binary.stl     12 triangles; the 80-byte header starts with "solid" on purpose.
truncated.stl       binary STL whose header announces 12 triangles but holds 3 and a half.
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

# Unit cube [0,1]^3, faces counter-clockwise seen from outside.
V = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
QUADS = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (3, 7, 6, 2), (0, 4, 7, 3), (1, 2, 6, 5)]
TRIS = [t for a, b, c, d in QUADS for t in ((a, b, c), (a, c, d))]


def write(name, data):
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(data)


def ply_le():
    header = (
        "ply\n"
        "format binary_little_endian 1.0\n"
        "comment float32 coordinates between skipped properties\n"
        "element vertex 8\n"
        "property uint8 red\n"
        "property float32 x\n"
        "property float32 y\n"
        "property list uint8 float32 texcoord\n"
        "property float32 z\n"
        "property int16 flags\n"
        "element face 12\n"
        "property list uint8 int32 vertex_indices\n"
        "property uchar material\n"
        "element edge 3\n"
        "property int vertex1\n"
        "property int vertex2\n"
        "end_header\n"
    ).encode()
    body = b""
    for i, (x, y, z) in enumerate(V):
        body += struct.pack("<Bff", 200, x, y) + struct.pack("<Bff", 2, 0.25, 0.75) + struct.pack("<fh", z, -i)
    for t in TRIS:
        body += struct.pack("<B3iB", 3, *t, 9)
    for e in ((0, 1), (1, 2), (2, 3)):
        body += struct.pack("<ii", *e)
    write("cube_binary_le.ply", header + body)


def ply_be():
    header = (
        "ply\n"
        "format binary_big_endian 1.0\n"
        "element vertex 8\n"
        "property double x\n"
        "property double y\n"
        "property double z\n"
        "element face 6\n"
        "property list uchar uint vertex_index\n"
        "end_header\n"
    ).encode()
    body = b"".join(struct.pack(">ddd", *v) for v in V)
    body += b"".join(struct.pack(">B4I", 4, *q) for q in QUADS)
    write("cube_binary_be.ply", header + body)


def stl_records(tris):
    out = b""
    for t in tris:
        out += struct.pack("<3f", 0, 0, 0)  # normal left zero: readers must not depend on it
        for i in t:
            out += struct.pack("<3f", *V[i])
        out += struct.pack("<H", 0)
    return out


def stl():
    header = b"solid cube (binary STL whose header starts with solid)".ljust(80, b" ")
    write("cube_binary.stl", header + struct.pack("<I", len(TRIS)) + stl_records(TRIS))
    header = b"binary cube, truncated".ljust(80, b" ")
    data = header + struct.pack("<I", len(TRIS)) + stl_records(TRIS[:4])
    write("truncated.stl", data[: 84 + 3 * 50 + 25])


if __name__ == "__main__":
    ply_le()
    ply_be()
    stl()
