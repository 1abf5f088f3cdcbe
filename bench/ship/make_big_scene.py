#!/usr/bin/env python3
"""Writes a large 3DS scene for the shipping benchmark: COPIES copies of a
model's geometry (default: the Dabrovic Sponza of the shared data, 16 copies,
about 1.06 million triangles) beside links to its texture maps.

Copy i is scaled by 1 + i/64, turned by i * 22.5 degrees about the vertical
axis and moved aside, and its texture coordinates are offset by i/COPIES, so
that no vertex, normal or texture coordinate of one copy repeats another's:
the payloads compress as much as real geometry of that size would, not as a
repeated block would. Materials are kept once; the keyframer section is
dropped (objects stay where their vertices put them).

    bench/ship/make_big_scene.py OUT_DIR [--model FILE.3ds] [--copies N]
"""
import argparse
import math
import os
import struct
import sys

MAIN, EDITOR, OBJECT, TRIMESH = 0x4D4D, 0x3D3D, 0x4000, 0x4100
VERTICES, TEXCOORDS, KEYFRAMER = 0x4110, 0x4140, 0xB000
CONTAINERS = {MAIN, EDITOR, TRIMESH}


def chunks(data, start, end):
    """(id, start of body, end) of each chunk in data[start:end]."""
    pos = start
    while pos + 6 <= end:
        cid, length = struct.unpack_from("<HI", data, pos)
        if length < 6 or pos + length > end:
            raise ValueError(f"chunk 0x{cid:04X} at {pos} has a bad length {length}")
        yield cid, pos + 6, pos + length
        pos += length


def chunk(cid, body):
    return struct.pack("<HI", cid, len(body) + 6) + body


def transform_object(data, body, end, copy, copies):
    """The body of object chunk data[body:end], as copy `copy`."""
    name_end = data.index(b"\0", body)
    name = data[body:name_end].decode("latin-1")
    out = (name[:6] + f"_{copy:02d}").encode("latin-1")[:10] + b"\0"
    scale = 1 + copy / 64
    angle = math.radians(copy * 22.5)
    c, s = math.cos(angle), math.sin(angle)
    shift = 60.0 * (copy % 4), 60.0 * (copy // 4)
    for cid, b, e in chunks(data, name_end + 1, end):
        if cid != TRIMESH:
            out += data[b - 6:e]
            continue
        mesh = b""
        for mid, mb, me in chunks(data, b, e):
            if mid == VERTICES:
                (n,) = struct.unpack_from("<H", data, mb)
                v = struct.unpack_from(f"<{3 * n}f", data, mb + 2)
                moved = []
                for i in range(n):
                    x, y, z = v[3 * i] * scale, v[3 * i + 1] * scale, v[3 * i + 2] * scale
                    moved += [c * x - s * y + shift[0], s * x + c * y + shift[1], z]
                mesh += chunk(mid, struct.pack("<H", n) + struct.pack(f"<{3 * n}f", *moved))
            elif mid == TEXCOORDS:
                (n,) = struct.unpack_from("<H", data, mb)
                uv = list(struct.unpack_from(f"<{2 * n}f", data, mb + 2))
                uv = [t + copy / copies for t in uv]
                mesh += chunk(mid, struct.pack("<H", n) + struct.pack(f"<{2 * n}f", *uv))
            else:
                mesh += data[mb - 6:me]
        out += chunk(TRIMESH, mesh)
    return out


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    default = os.path.join(here, "..", "..", "..", "shared", "real3ds", "sponza-dabrovic",
                           "sponza.3ds")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir")
    parser.add_argument("--model", default=default)
    parser.add_argument("--copies", type=int, default=16)
    args = parser.parse_args()
    data = open(args.model, "rb").read()
    cid, body, end = next(chunks(data, 0, len(data)))
    if cid != MAIN:
        sys.exit(f"{args.model}: not a 3DS file")
    main_body = b""
    for cid, b, e in chunks(data, body, end):
        if cid == KEYFRAMER:
            continue
        if cid != EDITOR:
            main_body += data[b - 6:e]
            continue
        editor = b""
        objects = [(b2, e2) for c2, b2, e2 in chunks(data, b, e) if c2 == OBJECT]
        for c2, b2, e2 in chunks(data, b, e):
            if c2 != OBJECT:
                editor += data[b2 - 6:e2]
        for copy in range(args.copies):
            for b2, e2 in objects:
                editor += chunk(OBJECT, transform_object(data, b2, e2, copy, args.copies))
        main_body += chunk(EDITOR, editor)
    os.makedirs(args.out_dir, exist_ok=True)
    name = os.path.splitext(os.path.basename(args.model))[0]
    out = os.path.join(args.out_dir, f"{name}-x{args.copies}.3ds")
    with open(out, "wb") as f:
        f.write(chunk(MAIN, main_body))
    model_dir = os.path.dirname(os.path.abspath(args.model))
    for entry in os.listdir(model_dir):
        if entry.lower().endswith((".jpg", ".jpeg", ".png", ".tga", ".bmp", ".tif", ".tiff")):
            link = os.path.join(args.out_dir, entry)
            if not os.path.lexists(link):
                os.symlink(os.path.join(model_dir, entry), link)
    print(out)


if __name__ == "__main__":
    main()
