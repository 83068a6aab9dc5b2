#!/usr/bin/env python3
"""Fog measures of rendered pictures (docs/draft-tf.md, "Default opacity").

    python3 tools/tf_contrast.py A.png [B.png ...]      # standard library only

Each PNG (8-bit RGBA, rendered over a transparent background, "background": [0, 0, 0, 0])
is read, and over its *footprint* (the pixels whose alpha > 0.02, where the data is) prints:
- `saturated`: the fraction of the footprint whose alpha > 0.95 (the picture is a wall:
  nothing behind the front layer shows);
- `luma_std`: the standard deviation of the luminance Y = 0.2126 R + 0.7152 G + 0.0722 B
  (the PNG's values in [0, 1], composited over black) over the footprint: how much the
  picture varies, its contrast;
- `mean_alpha`: the mean alpha over the footprint (how much of what is behind is hidden);
- `footprint`: the footprint's fraction of the image.
"""
import struct
import sys
import zlib


def read_png(path):
    with open(path, "rb") as fh:
        data = fh.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    pos, idat, w = 8, b"", None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and ctype == 6, f"{path}: expected 8-bit RGBA"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = 4 * w
    rows, prev = [], bytearray(stride)
    for r in range(h):
        f = raw[r * (stride + 1)]
        line = bytearray(raw[r * (stride + 1) + 1:(r + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - 4] if i >= 4 else 0
            b = prev[i]
            c = prev[i - 4] if i >= 4 else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
        rows.append(line)
        prev = line
    return w, h, rows


def measures(path):
    w, h, rows = read_png(path)
    ys, sat, n, asum = [], 0, 0, 0.0
    for line in rows:
        for i in range(0, len(line), 4):
            r, g, b, a = (x / 255.0 for x in line[i:i + 4])
            if a <= 0.02:
                continue
            n += 1
            sat += a > 0.95
            asum += a
            ys.append(a * (0.2126 * r + 0.7152 * g + 0.0722 * b))
    mean = sum(ys) / max(n, 1)
    std = (sum((y - mean) ** 2 for y in ys) / max(n, 1)) ** 0.5
    return {"saturated": sat / max(n, 1), "mean_alpha": asum / max(n, 1), "luma_std": std, "footprint": n / (w * h)}


for p in sys.argv[1:]:
    m = measures(p)
    print(f"{p}: saturated {m['saturated']:.3f}  mean_alpha {m['mean_alpha']:.3f}  luma_std {m['luma_std']:.4f}  footprint {m['footprint']:.3f}")
