#!/usr/bin/env python3
"""Writes the unmarked base meshes of the golden compatibility data (tests/golden/README.md).

An icosahedron split once (80 faces), displaced by a smooth asymmetric function, then split twice
more (1,280 faces, 642 vertices) and given finer bumps: a semi-regular mesh with J = 3 levels,
small enough for the repository. The same shape as data/blob.obj (scripts/make_sample.py) at a
lower resolution. Deterministic; the outputs are committed, this script documents how.
Usage: python3 tests/golden/make_base.py DIR   (writes DIR/base.obj and DIR/base.ply)
"""
import math
import struct
import sys


def icosahedron():
    t = (1 + math.sqrt(5)) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    return [list(p) for p in v], f


def split(v, f):
    mid = {}

    def m(a, b):
        k = (min(a, b), max(a, b))
        if k not in mid:
            mid[k] = len(v)
            v.append([(v[a][i] + v[b][i]) / 2 for i in range(3)])
        return mid[k]

    out = []
    for a, b, c in f:
        ab, bc, ca = m(a, b), m(b, c), m(c, a)
        out += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    return v, out


def coarse_shape(p):
    r = math.sqrt(sum(x * x for x in p))
    x, y, z = (c / r for c in p)
    s = 1 + 0.3 * x + 0.35 * x ** 3 + 0.25 * y ** 3 + 0.2 * z ** 3 + 0.1 * x * y + 0.15 * y * z
    return [1.6 * s * x, 1.1 * s * y, 0.8 * s * z]


def bumps(p):
    x, y, z = p
    s = 1 + 0.02 * math.sin(7 * x + 2) * math.cos(5 * y) + 0.01 * math.sin(13 * z + 3 * x)
    return [s * x, s * y, s * z]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    v, f = icosahedron()
    v, f = split(v, f)
    v = [coarse_shape(p) for p in v]
    for _ in range(2):
        v, f = split(v, f)
    v = [[float("%.7g" % c) for c in bumps(p)] for p in v]
    with open(out + "/base.obj", "w") as o:
        o.write("# wm golden base: a displaced, 3 times 1-to-4 subdivided icosahedron\n")
        for p in v:
            o.write("v %.7g %.7g %.7g\n" % tuple(p))
        for a, b, c in f:
            o.write("f %d %d %d\n" % (a + 1, b + 1, c + 1))
    with open(out + "/base.ply", "wb") as o:
        o.write(("ply\nformat binary_little_endian 1.0\ncomment wm golden base\n"
                 "element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
                 "element face %d\nproperty list uchar int vertex_indices\nend_header\n"
                 % (len(v), len(f))).encode())
        for p in v:
            o.write(struct.pack("<3f", *p))
        for t in f:
            o.write(struct.pack("<B3i", 3, *t))


main()
