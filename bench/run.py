#!/usr/bin/env python3
"""Times the wm tools as whole processes on real files, beside reference programs in the same run.

Usage: bench/run.py [--runs N] [--quick] [--build DIR] [--cache DIR] [--data DIR] [--output FILE]

Each row runs a command N times (default 3) and reports the median wall time, the median CPU
time (user + system, of the process and everything it waited for), the peak resident memory of
the largest process (GNU time's %M) and that peak per face of the input. Its reference
(`cp` of the same file, `gltf-transform copy`, meshlabserver, or the one-shot command) is timed
in the same run, so the ratio holds on a busy machine better than either figure. The inputs are
made by bench/make_inputs.py into the cache folder (not committed: the bunny is GPL data).
The markdown table goes to --output (default: stdout); notes and progress go to stderr.

--quick: the 7,984-face input, one run, 100 keys: it checks that every row runs and that the
table is well formed (the test suite runs it) and says nothing about speed.
A reference program that is not installed (npx gltf-transform, meshlabserver with Xvfb: see
bench/setup.sh) gives its row "not installed" instead of a time. Exit 0, or 77 when the source
remesh is not under --data, 3 when an input cannot be made, 1 when a command fails.
"""
import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
GAMMA = "0.0015"  # the fixed strength of the rows without the MRMS search (about what it picks here)
TIME = "/usr/bin/time"  # GNU time (Debian package time, bench/setup.sh)
TAUBIN = ("0.6307", "-0.6352", "10")  # wm-attack taubin's defaults: lambda, mu, iterations

MLX = """<!DOCTYPE FilterScript>
<FilterScript>
 <filter name="Taubin Smooth">
  <Param type="RichFloat" value="{0}" name="lambda"/>
  <Param type="RichFloat" value="{1}" name="mu"/>
  <Param type="RichInt" value="{2}" name="stepSmoothNum"/>
  <Param type="RichBool" value="false" name="Selected"/>
 </filter>
</FilterScript>
"""


class Result:
    """Medians of N runs of one command: wall and CPU seconds, peak RSS in bytes."""

    def __init__(self, wall, cpu, rss):
        self.wall, self.cpu, self.rss = wall, cpu, rss


def run_once(argv, env, stdin=None, stdout=None):
    """One run: (wall seconds, CPU seconds, peak RSS bytes). A failing command stops the bench.

    GNU time runs the command: the peak it reports is the command's own (a child forked from this
    Python process would carry Python's resident set into its ru_maxrss).
    """
    fd, report = tempfile.mkstemp(prefix="wm-bench-time-")
    os.close(fd)
    fin = open(stdin, "rb") if stdin else subprocess.DEVNULL
    fout = open(stdout, "wb") if stdout else subprocess.DEVNULL
    try:
        start = time.perf_counter()
        p = subprocess.run([TIME, "-f", "%U %S %M", "-o", report] + argv, stdin=fin, stdout=fout,
                           stderr=subprocess.PIPE, env=env, check=False)
        wall = time.perf_counter() - start
        with open(report) as f:
            user, system, kib = f.read().split()[-3:]
    finally:
        os.unlink(report)
        if stdin:
            fin.close()
        if stdout:
            fout.close()
    if p.returncode != 0:
        sys.exit("bench: %s: exit %d: %s" % (" ".join(argv), p.returncode, p.stderr.decode(errors="replace").strip()))
    return wall, float(user) + float(system), int(kib) * 1024


def measure(argv, runs, env, stdin=None, stdout=None):
    rows = [run_once(argv, env, stdin, stdout) for _ in range(runs)]
    return Result(statistics.median(r[0] for r in rows), statistics.median(r[1] for r in rows),
                  max(r[2] for r in rows))


def shell(command):
    return ["bash", "-o", "pipefail", "-c", command]


class Bench:
    """The rows of the table, each measured beside its reference."""

    def __init__(self, args, tmp):
        self.args, self.tmp = args, tmp
        self.tool = lambda name: os.path.join(args.build, name)
        self.env = dict(os.environ, LC_ALL="C")
        self.rows = []
        self.key = os.path.join(tmp, "key.txt")
        with open(os.open(self.key, os.O_WRONLY | os.O_CREAT, 0o600), "w") as k:
            k.write("bench key\n")

    def time(self, argv, stdin=None, stdout=None):
        print("bench: %s" % " ".join(argv), file=sys.stderr)
        return measure(argv, self.args.runs, self.env, stdin, stdout)

    def row(self, what, result, faces, ref_name, ref, note=""):
        self.rows.append((what, result, faces, ref_name, ref, note))

    def out(self, name):
        return os.path.join(self.tmp, name)

    # -- the sections --------------------------------------------------------------------------

    def ply_rows(self, ply, faces):
        cp = self.time(["cp", ply, self.out("copy.ply")])
        self.row("`cp` of the PLY", cp, faces, "", None)
        embed = [self.tool("wm-embed"), "-q", "--key-file", self.key]
        marked = self.out("marked.ply")
        r = self.time(embed + [ply, "-o", marked])
        self.row("`wm-embed` (default: γ searched for the MRMS budget)", r, faces, "cp", cp)
        one = self.time(embed + ["--threads", "1", "--gamma", GAMMA, ply, "-o", marked])
        self.row("`wm-embed --gamma %s --threads 1`" % GAMMA, one, faces, "cp", cp)
        two = self.time(embed + ["--threads", "2", "--gamma", GAMMA, ply, "-o", marked])
        self.row("`wm-embed --gamma %s --threads 2`" % GAMMA, two, faces, "cp", cp)
        self.row("second core, embed: 2 threads", two, faces, "1 thread", one)
        self.detect_rows(marked, faces, cp)
        self.chain_rows(ply, faces, embed + ["--gamma", GAMMA], two)

    def detect_rows(self, marked, faces, cp):
        detect = [self.tool("wm-detect"), "-q", "--key-file", self.key]
        for feature in ("", "modulus"):
            extra = ["--feature", feature] if feature else []
            label = " --feature modulus" if feature else ""
            one = self.time(detect + extra + ["--threads", "1", marked])
            self.row("`wm-detect%s --threads 1` (all levels)" % label, one, faces, "cp", cp)
            two = self.time(detect + extra + ["--threads", "2", marked])
            self.row("`wm-detect%s --threads 2` (all levels)" % label, two, faces, "cp", cp)
            self.row("second core, detect%s: 2 threads" % label, two, faces, "1 thread", one)

    def chain_rows(self, ply, faces, embed, one_shot):
        t = self.tool
        chain = "%s %s | %s | %s | %s -o %s" % (
            t("wm-normalize"), ply, t("wm-analyze"), " ".join(embed), t("wm-synthesize"), self.out("chain.ply"))
        r = self.time(shell(chain))
        self.row("staged chain `wm-normalize \\| wm-analyze \\| wm-embed \\| wm-synthesize`", r, faces,
                 "one-shot wm-embed", one_shot)
        n, a = self.out("n.wmc"), self.out("a.wmc")
        run_once([t("wm-normalize"), ply, "-o", n], self.env)
        run_once([t("wm-analyze"), n, "-o", a], self.env)
        size = os.path.getsize(ply)
        self.sizes = [(".wmc of wm-normalize", os.path.getsize(n), size), (".wmc of wm-analyze", os.path.getsize(a), size)]

    def glb_rows(self, glb, faces):
        cli = os.path.join(ROOT, "node_modules", ".bin", "gltf-transform")
        copy = None
        if shutil.which("node") and os.path.exists(cli):  # node directly: npx adds its own start-up
            copy = self.time(["node", os.path.realpath(cli), "copy", glb, self.out("copy.glb")])
        self.row("`gltf-transform copy` of the GLB", copy, faces, "", None, "" if copy else "not installed")
        r = self.time([self.tool("wm-embed"), "-q", "--key-file", self.key, "--gamma", GAMMA, glb, "-o", self.out("m.glb")])
        self.row("`wm-embed --gamma %s` of the GLB" % GAMMA, r, faces, "gltf-transform copy", copy)

    def scan_rows(self, ply, faces, keys, level):
        detect = [self.tool("wm-detect"), "-q"]
        marked = self.out("scan.ply")
        run_once([self.tool("wm-embed"), "-q", "--key-file", self.key, "--gamma", GAMMA, "--level", level, ply,
                  "-o", marked], self.env)
        r = self.time(detect + ["--random-keys", str(keys), "--seed", "1", "--level", level, marked])
        self.row("`wm-detect --random-keys %d --level %s`" % (keys, level), r, faces, "", None)

    def taubin_rows(self, ply, faces, xvfb):
        r = self.time([self.tool("wm-attack"), "taubin", "--lambda", TAUBIN[0], "--mu", TAUBIN[1],
                       "--iterations", TAUBIN[2], ply, "-o", self.out("taubin.ply")])
        ml = None
        if xvfb:
            mlx = self.out("taubin.mlx")
            with open(mlx, "w") as f:
                f.write(MLX.format(*TAUBIN))
            ml = self.time(["meshlabserver", "-i", ply, "-o", self.out("taubin-ml.ply"), "-s", mlx])
        self.row("`meshlabserver` Taubin Smooth, 10 steps", ml, faces, "", None, "" if ml else "not installed")
        self.row("`wm-attack taubin --iterations 10`", r, faces, "meshlabserver", ml)


def start_xvfb(env):
    """An Xvfb server for meshlabserver (it needs an OpenGL context), or None."""
    if not (shutil.which("meshlabserver") and shutil.which("Xvfb")):
        return None
    r, w = os.pipe()
    p = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "640x480x24", "-nolisten", "tcp"],
                         pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        display = f.readline().strip()
    if not display:
        p.kill()
        p.wait()
        return None
    env["DISPLAY"] = ":" + display
    return p


def seconds(x):
    return "%.3f s" % x if x < 10 else "%.1f s" % x


def table(rows, sizes, runs):
    out = ["| what | faces | wall (median of %d) | CPU | peak RSS | B/face | reference | ratio |" % runs,
           "|---|---|---|---|---|---|---|---|"]
    for what, r, faces, ref_name, ref, note in rows:
        if r is None:
            out.append("| %s | %d | %s | | | | | |" % (what, faces, note))
            continue
        ratio = ""
        if ref_name and ref is not None:
            ratio = "%.2f×" % (r.wall / ref.wall) if ref.wall > 0 else ""
        elif ref_name:
            ratio = "no reference"
        if ratio.endswith("×") and r.wall < ref.wall:
            ratio += " (%.1f× faster)" % (ref.wall / r.wall) if r.wall > 0 else ""
        if what.startswith("second core"):  # the speed-up of the second thread
            ratio = "%.2f× faster" % (ref.wall / r.wall) if r.wall > 0 else ""
        out.append("| %s | %d | %s | %s | %.0f MiB | %.0f | %s | %s |" % (
            what, faces, seconds(r.wall), seconds(r.cpu), r.rss / 2 ** 20, r.rss / faces, ref_name, ratio))
    out.append("")
    out.append("| stream | size | input | ratio |")
    out.append("|---|---|---|---|")
    for what, size, ref in sizes:
        out.append("| %s | %.1f MB | %.1f MB | %.2f× |" % (what, size / 1e6, ref / 1e6, size / ref))
    return "\n".join(out) + "\n"


def malformed(text):
    """Why the markdown tables are not well formed, or None: every row has its header's cells,
    every measured cell holds a figure, every unmeasured row says why."""
    for block in text.strip().split("\n\n"):
        lines = block.split("\n")
        cells = lambda line: [c.strip() for c in line.replace("\\|", "/").strip("|").split("|")]
        width = len(cells(lines[0]))
        if len(lines) < 3 or set(lines[1]) != set("|-") or len(cells(lines[1])) != width:
            return "table without a header: " + lines[0]
        for line in lines[2:]:
            c = cells(line)
            if len(c) != width:
                return "row with %d cells, header %d: %s" % (len(c), width, line)
            figures = all(re.fullmatch(r"\d+\.\d+ s", x) for x in c[2:4]) and re.fullmatch(r"\d+ MiB", c[4])
            if width == 8 and not (figures and c[1].isdigit() and c[5].isdigit()) and c[2] != "not installed":
                return "row without its figures: " + line
    return None


def parse(argv):
    p = argparse.ArgumentParser(description="Times the wm tools as whole processes (docs/benchmarks.md).")
    p.add_argument("--runs", type=int, default=3, help="runs per row; the median is reported (default 3)")
    p.add_argument("--quick", action="store_true", help="the tiny input, one run: checks the script and the table")
    p.add_argument("--build", default=os.path.join(ROOT, "build"), help="the folder of the built tools")
    p.add_argument("--cache", default=os.path.join(ROOT, "build", "bench-cache"), help="where the inputs are made")
    p.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data"),
                   help="the folder holding multigrid-subdiv-remesh-bunny/")
    p.add_argument("--output", help="write the markdown table here (default: stdout)")
    a = p.parse_args(argv)
    if a.runs < 1:
        p.error("--runs must be at least 1")
    if a.quick:
        a.runs = 1
    return a


def faces_of(ply):
    with open(ply, "rb") as f:
        for line in f:
            if line.startswith(b"element face"):
                return int(line.split()[2])
    raise ValueError(ply + ": no face element")


def main(argv):
    args = parse(argv)
    src = os.path.join(args.data, "multigrid-subdiv-remesh-bunny", "subdiv_remesh")
    if not os.path.isfile(os.path.join(src, "output_s2.obj")):
        print("bench: %s: the source remesh is not there (--data)" % src, file=sys.stderr)
        return 77  # the test suite's "skipped"
    make = [sys.executable, os.path.join(HERE, "make_inputs.py"), src, args.cache] + (["--quick"] if args.quick else [])
    if subprocess.call(make) != 0:
        return 3
    c = lambda name: os.path.join(args.cache, name)
    big, scan = (c("tiny.ply"), c("tiny.ply")) if args.quick else (c("bunny-j6.ply"), c("bunny-j4.ply"))
    glb = c("tiny.glb") if args.quick else c("bunny-j6.glb")
    with tempfile.TemporaryDirectory(prefix="wm-bench-") as tmp:
        b = Bench(args, tmp)
        xvfb = start_xvfb(b.env)
        try:
            b.ply_rows(big, faces_of(big))
            b.glb_rows(glb, faces_of(big))
            b.scan_rows(scan, faces_of(scan), 100 if args.quick else 10000, "1" if args.quick else "2")
            b.taubin_rows(big, faces_of(big), xvfb)
        finally:
            if xvfb:
                xvfb.terminate()
                xvfb.wait()
        text = table(b.rows, b.sizes, args.runs)
    why = malformed(text)
    if why:
        sys.stderr.write(text)
        sys.exit("bench: internal error: " + why)
    if args.output:
        with open(args.output, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
