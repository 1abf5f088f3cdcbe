#!/usr/bin/env python3
"""Writes scenes/manylights: a room lit by 64 lights, for measuring light selection.

    python3 scripts/make-manylights.py [OUT_DIR]   # default scenes/manylights

One 3DS file (a 10 x 10 x 4 m room, walls facing in, four boxes on the floor,
an 8 x 8 grid of 0.2 m ceiling tiles facing down) and two configs:
  manylights.cfg   every tile is an area light, powers spread over 30x
                   (most are dim, a few bright), colours varied;
  pointlights.cfg  64 point lights just under the tiles instead (Sibenik-like
                   point lighting), the tiles plain grey.
Deterministic: the same file every run.
"""
import os
import struct
import sys

ROOM = (10.0, 10.0, 4.0)
GRID = 8
TILE = 0.2


def chunk(cid, payload=b"", children=()):
    body = payload + b"".join(children)
    return struct.pack("<HI", cid, 6 + len(body)) + body


def text(s):
    return s.encode("ascii") + b"\0"


def rgb(c):
    return chunk(0x0010, struct.pack("<3f", *c))


def material(name, diffuse):
    return chunk(0xAFFF, children=[chunk(0xA000, text(name)), chunk(0xA020, children=[rgb(diffuse)]),
                                   chunk(0xA030, children=[rgb((0, 0, 0))])])


def mesh(name, vertices, faces, material_name):
    v = struct.pack("<H", len(vertices)) + b"".join(struct.pack("<3f", *p) for p in vertices)
    f = struct.pack("<H", len(faces)) + b"".join(struct.pack("<4H", *t, 7) for t in faces)
    group = chunk(0x4130, text(material_name) + struct.pack("<H", len(faces)) +
                  b"".join(struct.pack("<H", i) for i in range(len(faces))))
    trimesh = chunk(0x4100, children=[chunk(0x4110, v), chunk(0x4120, f, [group])])
    return chunk(0x4000, text(name), [trimesh])


def quad(a, b, c, d):
    """Two triangles a b c, a c d: facing (b - a) x (c - a)."""
    return [a, b, c, d], [(0, 1, 2), (0, 2, 3)]


def box(x0, y0, x1, y1, height):
    """Five faces facing out (no bottom)."""
    vs, fs = [], []
    def add(q):
        base = len(vs)
        v, f = quad(*q)
        vs.extend(v)
        fs.extend(tuple(base + i for i in t) for t in f)
    h = height
    add([(x0, y0, h), (x1, y0, h), (x1, y1, h), (x0, y1, h)])              # top, +z
    add([(x0, y0, 0), (x1, y0, 0), (x1, y0, h), (x0, y0, h)])              # -y
    add([(x1, y1, 0), (x0, y1, 0), (x0, y1, h), (x1, y1, h)])              # +y
    add([(x0, y1, 0), (x0, y0, 0), (x0, y0, h), (x0, y1, h)])              # -x
    add([(x1, y0, 0), (x1, y1, 0), (x1, y1, h), (x1, y0, h)])              # +x
    return vs, fs


def hash01(i, salt):
    h = (i * 0x9E3779B1 + salt * 0x85EBCA77) & 0xFFFFFFFF
    h ^= h >> 15
    h = (h * 0x2C1B3C6D) & 0xFFFFFFFF
    h ^= h >> 12
    return h / 2**32


def tiles():
    """(name, centre, colour, share of the lights' power) for each ceiling tile."""
    out = []
    for j in range(GRID):
        for i in range(GRID):
            k = j * GRID + i
            centre = ((i + 0.5) * ROOM[0] / GRID, (j + 0.5) * ROOM[1] / GRID, ROOM[2] - 0.01)
            colour = (0.5 + 0.5 * hash01(k, 1), 0.5 + 0.5 * hash01(k, 2), 0.5 + 0.5 * hash01(k, 3))
            weight = 1.0 + 29.0 * hash01(k, 4) ** 4  # most near 1, a few up to 30
            out.append((f"light{k:02d}", centre, colour, weight))
    return out


def write_3ds(path):
    X, Y, Z = ROOM
    objects = []
    walls = [
        ("floor", [(0, 0, 0), (X, 0, 0), (X, Y, 0), (0, Y, 0)], "white"),
        ("ceiling", [(0, 0, Z), (0, Y, Z), (X, Y, Z), (X, 0, Z)], "white"),
        ("wallsouth", [(0, 0, 0), (0, 0, Z), (X, 0, Z), (X, 0, 0)], "white"),
        ("wallnorth", [(0, Y, 0), (X, Y, 0), (X, Y, Z), (0, Y, Z)], "white"),
        ("wallwest", [(0, 0, 0), (0, Y, 0), (0, Y, Z), (0, 0, Z)], "red"),
        ("walleast", [(X, 0, 0), (X, 0, Z), (X, Y, Z), (X, Y, 0)], "green"),
    ]
    for name, corners, mat in walls:
        v, f = quad(*corners)
        objects.append(mesh(name, v, f, mat))
    for n, (x0, y0, x1, y1, h) in enumerate([(2, 2, 3.5, 3.5, 1.5), (6, 2.5, 7, 3.5, 2.5),
                                             (3, 6, 4, 8, 1.0), (6.5, 6.5, 8, 8, 2.0)]):
        v, f = box(x0, y0, x1, y1, h)
        objects.append(mesh(f"box{n}", v, f, "white"))
    for name, (cx, cy, cz), _, _ in tiles():
        r = TILE / 2
        v, f = quad((cx - r, cy - r, cz), (cx - r, cy + r, cz), (cx + r, cy + r, cz), (cx + r, cy - r, cz))
        objects.append(mesh(name, v, f, name))
    materials = [material("white", (0.7, 0.7, 0.7)), material("red", (0.6, 0.1, 0.1)),
                 material("green", (0.1, 0.5, 0.1))]
    materials += [material(name, colour) for name, _, colour, _ in tiles()]
    editor = chunk(0x3D3D, children=[chunk(0x3D3E, struct.pack("<I", 3))] + materials + objects)
    with open(path, "wb") as f:
        f.write(chunk(0x4D4D, children=[chunk(0x0002, struct.pack("<I", 3)), editor]))


def camera():
    return ("CREATE CAMERA\nname=view\nposition=0.6 0.6 2.6\ntarget=6 6 1\nfov=60\nup=0 0 1\n\n")


def materials_cfg(emitting):
    out = ""
    for name, diffuse in [("white", "0.7 0.7 0.7"), ("red", "0.6 0.1 0.1"), ("green", "0.1 0.5 0.1")]:
        out += (f"MODIFY MATERIAL\nname={name}\ndiffuse={diffuse}\nspecular=0 0 0\nexponent=1\n"
                "reflection=0\nrefraction=0\nior=1\n\n")
    for name, _, colour, _ in tiles():
        d = " ".join(f"{c:.4f}" for c in colour) if emitting else "0.5 0.5 0.5"
        out += (f"MODIFY MATERIAL\nname={name}\ndiffuse={d}\nspecular=0 0 0\nexponent=1\n"
                "reflection=0\nrefraction=0\nior=1\n\n")
    return out


TOTAL_POWER = 250.0  # W over all lights: a room lit to about 1 at range 1


def write_configs(out_dir):
    lights = tiles()
    total_weight = sum(w for *_, w in lights)
    area = camera() + materials_cfg(True)
    for name, _, _, w in lights:
        area += f"CREATE AREALIGHT\nname={name}\nintensity={TOTAL_POWER * w / total_weight:.6g}\n\n"
    with open(os.path.join(out_dir, "manylights.cfg"), "w") as f:
        f.write(area)
    point = camera() + materials_cfg(False)
    for name, (cx, cy, cz), colour, w in lights:
        # A point light's flux is 4 pi I: the same total power as the area lights.
        i = TOTAL_POWER * w / total_weight / (4 * 3.141592653589793)
        c = " ".join(f"{i * ch:.6g}" for ch in colour)
        point += f"CREATE LIGHT\nname=p{name}\nposition={cx} {cy} {cz - 0.3}\ncolor={c}\n\n"
    with open(os.path.join(out_dir, "pointlights.cfg"), "w") as f:
        f.write(point)


def main():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "scenes", "manylights")
    os.makedirs(out_dir, exist_ok=True)
    write_3ds(os.path.join(out_dir, "manylights.3ds"))
    write_configs(out_dir)
    print(f"wrote {out_dir}/manylights.3ds, manylights.cfg, pointlights.cfg")


if __name__ == "__main__":
    main()
