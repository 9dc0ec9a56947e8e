#!/usr/bin/env python3
"""png_rmse.py A.png B.png: RMSE (0-255 scale) of two 8-bit RGB/RGBA PNG images of the same size
over their colour channels, and the share of pixels that differ; standard library only (zlib).
Used by scripts/render-compare."""
import struct, sys, zlib

def read_png(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path + ": not a PNG"
    pos, idat, w = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0, path + ": only 8-bit RGB/RGBA, not interlaced"
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * bpp
    out = bytearray(h * stride)
    prev = bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1: line[i] = (line[i] + a) & 255
            elif f == 2: line[i] = (line[i] + b) & 255
            elif f == 3: line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c; pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return w, h, bpp, out

def rmse(p, q):
    w1, h1, b1, a = read_png(p)
    w2, h2, b2, b = read_png(q)
    assert (w1, h1) == (w2, h2), "sizes differ"
    s, n, diff_px = 0, 0, 0
    for i in range(w1 * h1):
        d = [a[i * b1 + k] - b[i * b2 + k] for k in range(3)]
        s += sum(x * x for x in d); n += 3
        if any(d): diff_px += 1
    return (s / n) ** 0.5, diff_px / (w1 * h1)

if __name__ == "__main__":
    e, frac = rmse(sys.argv[1], sys.argv[2])
    print("rmse %.3f (0-255), pixels differing %.2f %%" % (e, 100 * frac))
