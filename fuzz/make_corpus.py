#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets into fuzz/corpus/<target>/ (docs/reliability.md).

Small meshes made here (an icosahedron and its 1-to-4 splits, made by this project, MIT), in every
variant each reader knows: OBJ with polygons, relative and slashed indices, vt/vn, groups,
continuation lines and comments; PLY ascii and binary in both byte orders, with lists, extra
properties and triangle strips; OFF variants; ASCII and binary STL; glTF with a data URI and
GLB (written by the built wm tools); Draco bitstreams taken from a GLB compressed by
gltf-transform; EXT_meshopt_compression streams taken from GLBs compressed by gltfpack and
gltf-transform; .wmc streams after each tool. Deterministic given the tools.
Usage: python3 fuzz/make_corpus.py BUILD_DIR   (from the repository root)
"""
import json
import math
import os
import struct
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
from make_sample import icosahedron as integer_icosahedron, split  # noqa: E402  (the blob's own construction)


def icosahedron():
    v, f = integer_icosahedron()
    return [list(map(float, p)) for p in v], f

BUILD = sys.argv[1] if len(sys.argv) > 1 else "build"
OUT = "fuzz/corpus"


def lumpy(v):
    out = []
    for x, y, z in v:
        r = math.sqrt(x * x + y * y + z * z)
        s = 1 + 0.2 * x / r + 0.1 * (y / r) ** 3 + 0.05 * z / r
        out.append([round(1.3 * s * x / r, 5), round(s * y / r, 5), round(0.7 * s * z / r, 5)])
    return out


def mesh(levels):
    v, f = icosahedron()
    for _ in range(levels):
        v, f = split(v, f)
    return lumpy(v), f


def put(target, name, data):
    os.makedirs(os.path.join(OUT, target), exist_ok=True)
    with open(os.path.join(OUT, target, name), "wb") as o:
        o.write(data if isinstance(data, bytes) else data.encode())


def obj_text(v, f, extras=False):
    s = "# seed\nmtllib m.mtl\no thing\n" if extras else ""
    for p in v:
        s += "v %g %g %g\n" % tuple(p)
    if extras:
        s += "vt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\ng part\nusemtl red\ns 1\n"
        for a, b, c in f:
            s += "f %d/1/1 %d/2/1 %d/3/1\n" % (a + 1, b + 1, c + 1)
    else:
        for a, b, c in f:
            s += "f %d %d %d\n" % (a + 1, b + 1, c + 1)
    return s


def ply_bytes(v, f, encoding, strips=False):
    head = "ply\nformat %s 1.0\ncomment seed\nelement vertex %d\n" % (encoding, len(v))
    head += "property float x\nproperty float y\nproperty float z\nproperty uchar red\n"
    if strips:
        head += "element tristrips 1\nproperty list int int vertex_indices\n"
    else:
        head += "element face %d\nproperty list uchar int vertex_indices\n" % len(f)
    head += "end_header\n"
    if encoding == "ascii":
        body = "".join("%g %g %g 200\n" % tuple(p) for p in v)
        if strips:
            body += "7 0 1 2 3 -1 4 5\n"
        else:
            body += "".join("3 %d %d %d\n" % t for t in f)
        return (head + body).encode()
    e = "<" if encoding == "binary_little_endian" else ">"
    body = b"".join(struct.pack(e + "3fB", *p, 200) for p in v)
    if strips:
        body += struct.pack(e + "i", 7) + struct.pack(e + "7i", 0, 1, 2, 3, -1, 4, 5)
    else:
        body += b"".join(struct.pack(e + "B3i", 3, *t) for t in f)
    return head.encode() + body


def off_text(v, f, kind="OFF"):
    s = "%s\n# seed\n%d %d 0\n" % (kind, len(v), len(f))
    for p in v:
        s += "%g %g %g" % tuple(p) + (" 1 0 0 1" if kind == "COFF" else "") + "\n"
    for t in f:
        s += "3 %d %d %d\n" % t
    return s


def stl_ascii(v, f):
    s = "solid seed\n"
    for t in f:
        s += "facet normal 0 0 1\n outer loop\n"
        for i in t:
            s += "  vertex %g %g %g\n" % tuple(v[i])
        s += " endloop\nendfacet\n"
    return s + "endsolid seed\n"


def stl_binary(v, f):
    out = b"seed binary stl".ljust(80, b" ") + struct.pack("<I", len(f))
    for t in f:
        out += struct.pack("<3f", 0, 0, 1)
        for i in t:
            out += struct.pack("<3f", *v[i])
        out += b"\0\0"
    return out


def tool(name, *args, stdin=None):
    return subprocess.run([os.path.join(BUILD, name), *args], input=stdin, capture_output=True, check=True).stdout


def draco_payload(glb):
    """The Draco bitstream of a one-primitive GLB, as the draco target's input: counts + bytes."""
    jlen = struct.unpack("<I", glb[12:16])[0]
    doc = json.loads(glb[20:20 + jlen])
    bin_start = 20 + jlen + 8
    prim = doc["meshes"][0]["primitives"][0]
    view = doc["bufferViews"][prim["extensions"]["KHR_draco_mesh_compression"]["bufferView"]]
    data = glb[bin_start + view.get("byteOffset", 0):bin_start + view.get("byteOffset", 0) + view["byteLength"]]
    vcount = doc["accessors"][prim["attributes"]["POSITION"]]["count"]
    icount = doc["accessors"][prim["indices"]]["count"]
    return struct.pack("<II", vcount, icount) + data


MESHOPT_POSITIONS = {(5126, False, "NONE"): 0, (5126, False, "EXPONENTIAL"): 1, (5123, False, "NONE"): 2,
                     (5122, True, "NONE"): 3}


def meshopt_payload(glb):
    """The two EXT_meshopt_compression streams of a one-primitive GLB, as the meshopt target's input:
    layout flags (fuzz/targets.hpp meshopt_layout), counts, vertex-stream length, the streams."""
    jlen = struct.unpack("<I", glb[12:16])[0]
    doc = json.loads(glb[20:20 + jlen])
    bin_start = 20 + jlen + 8
    prim = doc["meshes"][0]["primitives"][0]

    def stream(accessor):
        acc = doc["accessors"][accessor]
        ext = doc["bufferViews"][acc["bufferView"]]["extensions"]["EXT_meshopt_compression"]
        start = bin_start + ext.get("byteOffset", 0)
        return acc, ext, glb[start:start + ext["byteLength"]]

    pacc, pext, vdata = stream(prim["attributes"]["POSITION"])
    iacc, iext, idata = stream(prim["indices"])
    flags = MESHOPT_POSITIONS[(pacc["componentType"], pacc.get("normalized", False), pext.get("filter", "NONE"))]
    flags |= (4 if iext["mode"] == "INDICES" else 0) | (8 if iext["byteStride"] == 4 else 0)
    return struct.pack("<BIII", flags, pacc["count"], iacc["count"], len(vdata)) + vdata + idata


def meshopt_corpus(n, glb_path):
    """gltfpack -c, -cc, -c -vpf (float positions, EXPONENTIAL filter) and gltf-transform meshopt of
    one GLB: the whole files seed the glb target, their streams the meshopt target."""
    variants = [("_c", ["gltfpack", "-c"]), ("_cc", ["gltfpack", "-cc"]), ("_cf", ["gltfpack", "-c", "-vpf"]),
                ("_gt", ["gltf-transform", "meshopt"])]
    for suffix, cmd in variants:
        out = os.path.join(os.path.dirname(glb_path), n + suffix + ".glb")
        args = [cmd[0], "-i", glb_path, "-o", out, *cmd[1:]] if cmd[0] == "gltfpack" else [*cmd, glb_path, out]
        subprocess.run(["npx", "--no-install", *args], capture_output=True, check=True)
        with open(out, "rb") as i:
            mglb = i.read()
        if n != "ico2":
            put("glb", n + "_meshopt" + suffix + ".glb", mglb)
        put("meshopt", n + suffix + ".mo", meshopt_payload(mglb))


def main():
    tmp = "/tmp/wm-fuzz-corpus"
    os.makedirs(tmp, exist_ok=True)
    for lv in (0, 1, 2):
        v, f = mesh(lv)
        n = "ico%d" % lv
        put("obj", n + ".obj", obj_text(v, f))
        put("ply", n + "_le.ply", ply_bytes(v, f, "binary_little_endian"))
        put("off", n + ".off", off_text(v, f))
        put("stl", n + "_bin.stl", stl_binary(v, f))
        if lv < 2:
            put("obj", n + "_attrs.obj", obj_text(v, f, extras=True))
            put("ply", n + "_ascii.ply", ply_bytes(v, f, "ascii"))
            put("ply", n + "_be.ply", ply_bytes(v, f, "binary_big_endian"))
            put("off", n + "_c.off", off_text(v, f, "COFF"))
            put("stl", n + "_ascii.stl", stl_ascii(v, f))
        with open(os.path.join(tmp, n + ".ply"), "wb") as o:
            o.write(ply_bytes(v, f, "binary_little_endian"))
        glb = tool("wm-attack", "--format", "glb", os.path.join(tmp, n + ".ply"), "scale", "--factor", "1")
        gltf = tool("wm-attack", "--format", "gltf", os.path.join(tmp, n + ".ply"), "scale", "--factor", "1")
        put("glb", n + ".glb", glb)
        put("gltf", n + ".gltf", gltf)
        if lv == 2:
            put("chain_ply", n + ".ply", ply_bytes(v, f, "binary_little_endian"))
            put("chain_glb", n + ".glb", glb)
        with open(os.path.join(tmp, n + ".glb"), "wb") as o:
            o.write(glb)
        subprocess.run(["npx", "gltf-transform", "draco", os.path.join(tmp, n + ".glb"),
                        os.path.join(tmp, n + "_draco.glb")], capture_output=True, check=True)
        with open(os.path.join(tmp, n + "_draco.glb"), "rb") as i:
            dglb = i.read()
        put("glb", n + "_draco.glb", dglb)
        put("draco", n + ".drc", draco_payload(dglb))
        meshopt_corpus(n, os.path.join(tmp, n + ".glb"))
        src = os.path.join(tmp, n + ".ply")
        norm = tool("wm-normalize", src)
        put("wmc", n + "_normalized.wmc", norm)
        if lv >= 1:
            analysed = tool("wm-analyze", stdin=norm)
            put("wmc", n + "_analysed.wmc", analysed)
            if lv == 2:
                put("wmc", n + "_marked.wmc", tool("wm-embed", "-q", "--key", "seed", "--level", "1", stdin=analysed))


if __name__ == "__main__":
    main()
