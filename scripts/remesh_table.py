#!/usr/bin/env python3
"""Measures the remesher's quality table (docs/remesh.md, issue 10 item 1 and 2) in one run.

Usage: scripts/remesh_table.py [--build DIR] [--data DIR] [--only NAME[,NAME]] [--levels 4,5]
                               [--factor 2] [--ssp] [--extra "ARGS"] [--tsv FILE]

For every mesh of common-3d-test-models and the glTF assets Duck, CesiumMilkTruck, CesiumMan and
Fox (from the shared data folder, WM_SHARED_DATA or --data) and every J of --levels, it runs
`wm-remesh -J J --faces factor·F --json` (F = the input's face count, read from a J = 0 run),
then `wm-analyze --info --json` on the output (the levels strict recovery finds) and prints one
row: output and base faces, recovered levels, MRMS and Hausdorff in % of the bbox diagonal
(wm-compare's figures, from the remesher's --json), flipped and degenerate faces, seconds, and
the components passed through. fandisk is run with --feature-angle 50 (its sharp edges kept).
--ssp adds the rows against SSP: its bunny with --base-faces 500 at J = 2 and 3.
--extra passes further options to every wm-remesh run (e.g. "--repair-flips 3").
Run it niced on a shared machine; it writes only into a temporary folder (and --tsv).
"""
import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

MESHES = [  # name, path under the data folder, output extension, extra options
    ("stanford-bunny", "common-3d-test-models/stanford-bunny.obj", "obj", []),
    ("fandisk", "common-3d-test-models/fandisk.obj", "obj", ["--feature-angle", "50"]),
    ("spot", "common-3d-test-models/spot.obj", "obj", []),
    ("cow", "common-3d-test-models/cow.obj", "obj", []),
    ("alligator", "common-3d-test-models/alligator.obj", "obj", []),
    ("igea", "common-3d-test-models/igea.ply", "ply", []),
    ("Duck", "gltf-draco-testdata/Duck/glTF/Duck.gltf", "glb", []),
    ("CesiumMilkTruck", "gltf-draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf", "glb", []),
    ("CesiumMan", "gltf-draco-testdata/CesiumMan/glTF-Binary/CesiumMan.glb", "glb", []),
    ("Fox", "gltf-draco-testdata/Fox/glTF/Fox.gltf", "glb", []),
]
SSP_INPUT = "multigrid-subdiv-remesh-bunny/input/bunny.obj"


def run_json(cmd):
    """Runs cmd; returns (parsed first JSON line or None, stderr, seconds)."""
    t = time.time()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    dt = time.time() - t
    for line in p.stdout.splitlines():
        line = line.strip()
        if line.startswith("{"):
            return json.loads(line), p.stderr, dt
    return None, p.stderr, dt


def input_faces(build, path):
    j, _, _ = run_json([os.path.join(build, "wm-remesh"), "-J", "0", "--base-faces", "4000000000", "--json", "-q",
                        "--format", "obj", path, "-o", os.devnull])
    if not j or "components" not in j:
        return None
    return sum(c["input_faces"] for c in j["components"])


def one_row(build, tmp, name, path, ext, opts, levels, size_args):
    out = os.path.join(tmp, f"{name}-J{levels}.{ext}")
    cmd = [os.path.join(build, "wm-remesh"), "-J", str(levels), "--json", "-q"] + size_args + opts + [path, "-o", out]
    j, err, dt = run_json(cmd)
    row = {"mesh": name, "J": levels}
    if not j or j.get("status") != "ok":
        row["error"] = (j or {}).get("error", err.strip().splitlines()[-1] if err.strip() else "no output")
        return row
    info, _, _ = run_json([os.path.join(build, "wm-analyze"), "--info", "--json", "-q", out])
    comps = j["components"]
    row.update({
        "faces": j["faces"],
        "base": sum(c["base_faces"] for c in comps if c["remeshed"]),
        "recovered": (info or {}).get("levels", (info or {}).get("depth", "?")) if info and info.get("status") == "ok"
        else "no",
        "mrms": j.get("mrms_percent"),
        "hausdorff": j.get("hausdorff_percent"),
        "flips": j["flipped_faces"],
        "degenerate": j["degenerate_faces"],
        "seconds": round(dt, 1),
        "passed": sum(1 for c in comps if not c["remeshed"]),
        "components": len(comps),
    })
    return row


def fmt(x, digits):
    return "—" if x is None else (f"{x:.{digits}g}" if isinstance(x, float) else str(x))


def print_row(r, stream):
    if "error" in r:
        print(f"| {r['mesh']} | {r['J']} | {r.get('size', '')} | refused: {r['error'][:150]} |||||||", file=stream)
    else:
        print(f"| {r['mesh']} | {r['J']} | {r['faces']} | {r['base']} | {r['recovered']} | {fmt(r['mrms'], 3)} | "
              f"{fmt(r['hausdorff'], 3)} | {r['flips']} | {r['degenerate']} | {r['passed']}/{r['components']} | "
              f"{r['seconds']} |", file=stream)
    stream.flush()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--data", default=os.environ.get("WM_SHARED_DATA", os.path.join(ROOT, "..", "shared", "data")))
    ap.add_argument("--only", default="")
    ap.add_argument("--levels", default="4,5")
    ap.add_argument("--factor", type=float, default=2.0)
    ap.add_argument("--ssp", action="store_true")
    ap.add_argument("--extra", default="")
    ap.add_argument("--tsv", default="")
    a = ap.parse_args()
    extra = shlex.split(a.extra)
    only = set(filter(None, a.only.split(",")))
    rows = []
    print("| mesh | J | output faces | base | levels found | MRMS % | Hausdorff % | flips | degenerate | passed through | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name, rel, ext, opts in MESHES:
            if only and name not in only:
                continue
            path = os.path.join(a.data, rel)
            if not os.path.exists(path):
                print(f"| {name} | missing: {path} |", file=sys.stdout)
                continue
            f = input_faces(a.build, path)
            for levels in [int(x) for x in a.levels.split(",")]:
                size = [] if f is None else ["--faces", str(int(a.factor * f))]
                r = one_row(a.build, tmp, name, path, ext, opts + extra, levels, size)
                r["input_faces"] = f
                rows.append(r)
                print_row(r, sys.stdout)
        if a.ssp and (not only or "ssp" in only):
            path = os.path.join(a.data, SSP_INPUT)
            for levels in (3, 2):
                r = one_row(a.build, tmp, "ssp-bunny", path, "obj", extra, levels, ["--base-faces", "500"])
                rows.append(r)
                print_row(r, sys.stdout)
    if a.tsv:
        keys = ["mesh", "J", "input_faces", "faces", "base", "recovered", "mrms", "hausdorff", "flips", "degenerate",
                "passed", "components", "seconds", "error"]
        with open(a.tsv, "w") as o:
            o.write("\t".join(keys) + "\n")
            for r in rows:
                o.write("\t".join(str(r.get(k, "")) for k in keys) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
