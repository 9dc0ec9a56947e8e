#!/usr/bin/env python3
"""Writes the benchmark inputs (docs/benchmarks.md) into a cache folder, reproducibly.

The source is a semi-regular remesh of the Stanford bunny (subdiv_remesh/output_s2.obj of
HTDerekLiu/surface_multigrid_code: a 499-face base split twice, 7,984 faces, open surface). It
is GPL data: the outputs are not committed; this script remakes them byte for byte.
Each input is output_s2 split further by the project's 1-to-4 midpoint split
(scripts/make_sample.py:split, the same as `wm-attack subdivide --scheme midpoint`), then every
vertex moved by a small smooth displacement (0.1 % of the bounding-box diagonal) so that the
finest levels carry wavelet detail, as a remesh of a scan does:
  bunny-j6.ply   4 more splits: 2,043,904 faces, J = 6 over the 499-face base (binary float PLY,
                 the layout MeshLab writes: float x y z, list uchar int vertex_indices)
  bunny-j6.glb   the same mesh as GLB (float POSITION, uint32 indices, one primitive)
  bunny-j4.ply   2 more splits: 127,744 faces, J = 4 (the key scan's mesh)
  tiny.ply       output_s1 split once: 7,984 faces, J = 2, and tiny.glb (the quick form)
Usage: make_inputs.py SOURCE_DIR CACHE_DIR [--quick]
SOURCE_DIR holds output_s1.obj and output_s2.obj. An existing output is kept (the script is
deterministic), so a second run costs nothing. --quick writes the tiny files only.
"""
import json
import math
import os
import struct
import sys
from array import array

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
from make_sample import split  # noqa: E402  (the project's 1-to-4 midpoint split)


def read_obj(path):
    """Vertices and triangles of a plain OBJ (v and f lines; f a/b/c forms keep the index)."""
    v, f = [], []
    with open(path, encoding="ascii") as src:
        for line in src:
            t = line.split()
            if not t:
                continue
            if t[0] == "v":
                v.append([float(t[1]), float(t[2]), float(t[3])])
            elif t[0] == "f":
                f.append(tuple(int(x.split("/")[0]) - 1 for x in t[1:4]))
    return v, f


def displace(v):
    """Every vertex moved by a smooth field of amplitude 0.1 % of the bounding-box diagonal."""
    lo = [min(p[i] for p in v) for i in range(3)]
    hi = [max(p[i] for p in v) for i in range(3)]
    diag = math.sqrt(sum((hi[i] - lo[i]) ** 2 for i in range(3)))
    a, k = 0.001 * diag, 2 * math.pi * 12 / diag
    out = []
    for x, y, z in v:
        out.append([x + a * math.sin(k * y + 1) * math.cos(k * z),
                    y + a * math.sin(k * z + 2) * math.cos(k * x),
                    z + a * math.sin(k * x + 3) * math.cos(k * y)])
    return out


def mesh(source, splits):
    v, f = read_obj(source)
    for _ in range(splits):
        v, f = split(v, f)
    return displace(v), f


def positions(v):
    return array("f", (c for p in v for c in p))


def write_atomic(path, chunks):
    tmp = path + ".tmp"
    with open(tmp, "wb") as out:
        for c in chunks:
            out.write(c)
    os.replace(tmp, path)


def write_ply(path, v, f):
    header = ("ply\nformat binary_little_endian 1.0\ncomment wm bench/make_inputs.py\n"
              "element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
              "element face %d\nproperty list uchar int vertex_indices\nend_header\n"
              % (len(v), len(f))).encode("ascii")
    pos = positions(v)
    if sys.byteorder != "little":
        pos.byteswap()
    face = struct.Struct("<Biii")
    write_atomic(path, [header, pos.tobytes(), b"".join(face.pack(3, a, b, c) for a, b, c in f)])


def write_glb(path, v, f):
    pos = positions(v)
    idx = array("I", (i for t in f for i in t))
    if sys.byteorder != "little":
        pos.byteswap()
        idx.byteswap()
    pos_bytes, idx_bytes = pos.tobytes(), idx.tobytes()
    lo = [min(p[i] for p in v) for i in range(3)]
    hi = [max(p[i] for p in v) for i in range(3)]
    # min/max as the float32 values stored (the validator compares them exactly)
    lo = list(array("f", lo))
    hi = list(array("f", hi))
    gltf = {
        "asset": {"version": "2.0", "generator": "wm bench/make_inputs.py"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "buffers": [{"byteLength": len(pos_bytes) + len(idx_bytes)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos_bytes), "target": 34962},
            {"buffer": 0, "byteOffset": len(pos_bytes), "byteLength": len(idx_bytes), "target": 34963}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(v), "type": "VEC3",
             "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5125, "count": 3 * len(f), "type": "SCALAR"}],
    }
    js = json.dumps(gltf, separators=(",", ":")).encode("ascii")
    js += b" " * (-len(js) % 4)
    binary = pos_bytes + idx_bytes  # both multiples of 4
    total = 12 + 8 + len(js) + 8 + len(binary)
    write_atomic(path, [struct.pack("<III", 0x46546C67, 2, total),
                        struct.pack("<II", len(js), 0x4E4F534A), js,
                        struct.pack("<II", len(binary), 0x004E4942), binary])


def main(argv):
    if len(argv) not in (2, 3) or (len(argv) == 3 and argv[2] != "--quick"):
        print("usage: make_inputs.py SOURCE_DIR CACHE_DIR [--quick]", file=sys.stderr)
        return 2
    src, cache = argv[0], argv[1]
    os.makedirs(cache, exist_ok=True)
    jobs = [("tiny.ply", "output_s1.obj", 1, True)]
    if len(argv) == 2:
        jobs += [("bunny-j4.ply", "output_s2.obj", 2, False), ("bunny-j6.ply", "output_s2.obj", 4, True)]
    for name, source, splits, glb in jobs:
        ply = os.path.join(cache, name)
        glb_path = ply[:-4] + ".glb"
        if os.path.exists(ply) and (not glb or os.path.exists(glb_path)):
            continue
        v, f = mesh(os.path.join(src, source), splits)
        write_ply(ply, v, f)
        if glb:
            write_glb(glb_path, v, f)
        print("%s: %d vertices, %d faces" % (ply, len(v), len(f)), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
