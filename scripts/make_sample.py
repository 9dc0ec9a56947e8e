#!/usr/bin/env python3
"""Writes data/blob.obj, the semi-regular sample of the README's main job.

An icosahedron split 3 times (1280 faces) and displaced by a smooth asymmetric function, then
split 3 more times (81,920 faces) and given finer bumps, so that every wavelet level carries
detail, as in a remeshed scan. 1-to-4 midpoint splits: the hierarchy has J = 6 levels.
Deterministic; the file is committed, so this script only documents how it was made.
Usage: python3 scripts/make_sample.py > data/blob.obj
"""
import math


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
    s = 1 + 0.012 * math.sin(11 * x + 2) * math.cos(9 * y) + 0.006 * math.sin(23 * z + 5 * x) * math.cos(19 * y + 1)
    return [s * x, s * y, s * z]


def main():
    v, f = icosahedron()
    for _ in range(3):
        v, f = split(v, f)
    v = [coarse_shape(p) for p in v]
    for _ in range(3):
        v, f = split(v, f)
    v = [bumps(p) for p in v]
    print("# wm sample: a displaced, 6 times 1-to-4 subdivided icosahedron (scripts/make_sample.py)")
    for p in v:
        print("v %.7g %.7g %.7g" % tuple(p))
    for a, b, c in f:
        print("f %d %d %d" % (a + 1, b + 1, c + 1))


if __name__ == "__main__":
    main()
