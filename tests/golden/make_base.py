#!/usr/bin/env python3
"""Writes the unmarked base meshes of the golden compatibility data (tests/golden/README.md).

An icosahedron split once (80 faces), displaced by a smooth asymmetric function, then split twice
more (1,280 faces, 642 vertices) and given finer bumps: a semi-regular mesh with J = 3 levels,
small enough for the repository. The same shape as data/blob.obj (scripts/make_sample.py) at a
lower resolution. Deterministic; the outputs are committed, this script documents how.
Usage: python3 tests/golden/make_base.py DIR   (writes DIR/base.obj and DIR/base.ply)
"""
import math
import os
import struct
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from make_sample import coarse_shape, icosahedron, split  # noqa: E402  (the blob's own construction)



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
