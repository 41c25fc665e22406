#!/usr/bin/env python3
"""Writes the seed corpus of fuzz_map_loader: small maps (yaml text, NUL, image bytes) covering the modes,
negate, the image formats and channel counts map_server maps come in.

    make_corpus.py --out DIR
"""
import argparse
import os
import struct
import zlib

W, H = 16, 12


def room():
    """A grey room: unknown outside, occupied walls, free inside, one grey cell per row for scale/raw."""
    px = []
    for y in range(H):
        for x in range(W):
            if x in (0, W - 1) or y in (0, H - 1):
                v = 205
            elif x in (1, W - 2) or y in (1, H - 2):
                v = 0
            else:
                v = 254 if x != y else 100
            px.append(v)
    return px


def pgm_binary(px):
    return b"P5\n# map\n%d %d\n255\n" % (W, H) + bytes(px)


def pgm_ascii(px):
    rows = [" ".join(str(v) for v in px[y * W:(y + 1) * W]) for y in range(H)]
    return ("P2\n%d %d\n255\n" % (W, H) + "\n".join(rows) + "\n").encode()


def png(px, channels):
    colour_type = {1: 0, 2: 4, 3: 2, 4: 6}[channels]
    raw = b""
    for y in range(H):
        raw += b"\x00"
        for x in range(W):
            v = px[y * W + x]
            sample = {1: [v], 2: [v, 0 if v == 205 else 255], 3: [v, v, 255 - v if v == 100 else v],
                      4: [v, v, v, 128]}[channels]
            raw += bytes(sample)

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 8, colour_type, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def bmp24(px):
    row = (3 * W + 3) & ~3
    body = b""
    for y in reversed(range(H)):  # bottom-up
        line = b"".join(bytes([v, v, v]) for v in px[y * W:(y + 1) * W])
        body += line + b"\x00" * (row - len(line))
    header = struct.pack("<2sIHHI", b"BM", 54 + len(body), 0, 0, 54)
    info = struct.pack("<IiiHHIIiiII", 40, W, H, 1, 24, 0, len(body), 2835, 2835, 0, 0)
    return header + info + body


def yaml(mode=None, negate=0, resolution="0.05", origin="[-0.4, -0.3, 0.0]", extra=""):
    text = ("image: map.pgm\nresolution: %s\norigin: %s\nnegate: %d\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
            % (resolution, origin, negate))
    if mode:
        text += "mode: %s\n" % mode
    return (text + extra).encode()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    out = ap.parse_args().out
    os.makedirs(out, exist_ok=True)
    px = room()
    seeds = {
        "trinary_pgm": yaml("trinary") + b"\0" + pgm_binary(px),
        "raw_ascii_pgm_negate": yaml("raw", negate=1) + b"\0" + pgm_ascii(px),
        "scale_grey_alpha_png": yaml("scale") + b"\0" + png(px, 2),
        "trinary_rgba_png": yaml(None, resolution="0.050000001", origin="[1e3, -2.5e2, 1.5707963]") + b"\0" + png(px, 4),
        "scale_rgb_png": yaml("scale", negate=1) + b"\0" + png(px, 3),
        "trinary_bmp_flow_style": b"{image: map.pgm, resolution: 0.1, origin: [0, 0, 0], negate: false, "
                                  b"occupied_thresh: 0.65, free_thresh: 0.196}\n\0" + bmp24(px),
        "trinary_grey_png_comments": yaml("trinary", extra="# written by map_saver\n") + b"\0" + png(px, 1),
    }
    for name, data in seeds.items():
        open(os.path.join(out, name), "wb").write(data)


if __name__ == "__main__":
    main()
