#!/usr/bin/env python3
"""Writes the small synthetic glTF fixtures of irrcache (standard library only; re-run to regenerate):

fixtures/analytic/  scenes with a closed-form answer, stated in asset.extras.expected:
  sky-plane.gltf    diffuse plane under a constant environment L: radiance = albedo * L
  sun-plane.gltf    diffuse plane under a directional sun at 60 deg: radiance = albedo/pi * E * cos(60)
  point-plane.gltf  diffuse plane under a point light of intensity I: radiance = albedo/pi * I cos(theta) / d^2
  quad-light.gltf   plane lit by one emissive quad: a smooth irradiance field for the gradient tests
  furnace.gltf      closed cube, every face emissive Le and diffuse albedo rho, camera inside:
                    radiance = Le * sum_{i=0}^{B+1} rho^i with B = --max-diffuse-bounces
fixtures/bad/       inputs that must give a named error or a documented warning, never a panic.
fixtures/stability/ cases where irradiance caches (or path tracers) are known to fail (tests/stability.rs).

Conventions as in shared/scenes/README.md: Y up, CCW front faces, emission from the front face,
directional lights travel along the node's -Z, scenes[0].extras.environment.radiance.
"""
import base64, json, math, os, struct, sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures")


def quat_from_to(a, b):
    """Quaternion (x, y, z, w) rotating unit vector a onto unit vector b."""
    d = sum(x * y for x, y in zip(a, b))
    if d < -0.999999:
        return [1.0, 0.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0, 0.0]
    c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    q = [c[0], c[1], c[2], 1.0 + d]
    n = math.sqrt(sum(x * x for x in q))
    return [x / n for x in q]


def look_rotation(forward, up=(0.0, 1.0, 0.0)):
    """Quaternion (x, y, z, w) of the frame with -Z = forward and +Y towards `up` (straight down: +Y = -Z)."""
    f = [c / math.sqrt(sum(x * x for x in forward)) for c in forward]
    z = [-c for c in f]
    if abs(sum(a * b for a, b in zip(z, up))) > 0.999:
        up = (0.0, 0.0, -1.0)
    x = [up[1] * z[2] - up[2] * z[1], up[2] * z[0] - up[0] * z[2], up[0] * z[1] - up[1] * z[0]]
    n = math.sqrt(sum(c * c for c in x)); x = [c / n for c in x]
    y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
    m00, m01, m02 = x[0], y[0], z[0]
    m10, m11, m12 = x[1], y[1], z[1]
    m20, m21, m22 = x[2], y[2], z[2]
    tr = m00 + m11 + m22
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s, 0.25 * s]
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2
        q = [0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s]
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2
        q = [(m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s]
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2
        q = [(m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s]
    return q


class Gltf:
    def __init__(self):
        self.bin = bytearray()
        self.g = {"asset": {"version": "2.0", "generator": "irrcache scripts/make_fixtures.py"},
                  "buffers": [], "bufferViews": [], "accessors": [], "meshes": [], "materials": [],
                  "nodes": [], "scenes": [{"nodes": []}], "scene": 0}

    def _view(self, data, target):
        while len(self.bin) % 4:
            self.bin += b"\0"
        off = len(self.bin)
        self.bin += data
        self.g["bufferViews"].append({"buffer": 0, "byteOffset": off, "byteLength": len(data), "target": target})
        return len(self.g["bufferViews"]) - 1

    def material(self, name, base, metallic=0.0, roughness=1.0, emissive=None, strength=None):
        m = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": list(base) + [1.0],
                                                     "metallicFactor": metallic, "roughnessFactor": roughness}}
        if emissive:
            m["emissiveFactor"] = list(emissive)
        if strength is not None:
            m.setdefault("extensions", {})["KHR_materials_emissive_strength"] = {"emissiveStrength": strength}
            self.g.setdefault("extensionsUsed", []).append("KHR_materials_emissive_strength")
        self.g["materials"].append(m)
        return len(self.g["materials"]) - 1

    def mesh(self, name, positions, indices=None, material=None, normals=None):
        flat = [c for p in positions for c in p]
        finite = [c for c in flat if math.isfinite(c)] or [0.0]
        pv = self._view(struct.pack("<%df" % len(flat), *flat), 34962)
        mins = [min(p[i] for p in positions if all(map(math.isfinite, p))) if any(all(map(math.isfinite, p)) for p in positions) else 0.0 for i in range(3)]
        maxs = [max(p[i] for p in positions if all(map(math.isfinite, p))) if any(all(map(math.isfinite, p)) for p in positions) else 0.0 for i in range(3)]
        self.g["accessors"].append({"bufferView": pv, "componentType": 5126, "count": len(positions), "type": "VEC3",
                                    "min": mins, "max": maxs})
        attrs = {"POSITION": len(self.g["accessors"]) - 1}
        if normals:
            nf = [c for n in normals for c in n]
            nv = self._view(struct.pack("<%df" % len(nf), *nf), 34962)
            self.g["accessors"].append({"bufferView": nv, "componentType": 5126, "count": len(normals), "type": "VEC3"})
            attrs["NORMAL"] = len(self.g["accessors"]) - 1
        prim = {"attributes": attrs, "mode": 4}
        if indices is not None:
            iv = self._view(struct.pack("<%dI" % len(indices), *indices), 34963)
            self.g["accessors"].append({"bufferView": iv, "componentType": 5125, "count": len(indices), "type": "SCALAR"})
            prim["indices"] = len(self.g["accessors"]) - 1
        if material is not None:
            prim["material"] = material
        self.g["meshes"].append({"name": name, "primitives": [prim]})
        self.node({"name": name, "mesh": len(self.g["meshes"]) - 1})

    def node(self, n):
        self.g["nodes"].append(n)
        self.g["scenes"][0]["nodes"].append(len(self.g["nodes"]) - 1)
        return len(self.g["nodes"]) - 1

    def camera(self, name, pos, forward, yfov, aspect=1.0):
        self.g.setdefault("cameras", []).append({"name": name, "type": "perspective",
                                                 "perspective": {"yfov": yfov, "aspectRatio": aspect, "znear": 0.01}})
        # look-at rotation: local -Z along forward, local +Y as close to world +Y as possible (no roll)
        q = look_rotation(forward)
        self.node({"name": name, "camera": len(self.g["cameras"]) - 1, "translation": list(pos), "rotation": q})

    def light(self, name, kind, color, intensity, pos=None, direction=None):
        ext = self.g.setdefault("extensions", {}).setdefault("KHR_lights_punctual", {"lights": []})
        ext["lights"].append({"name": name, "type": kind, "color": list(color), "intensity": intensity})
        if "KHR_lights_punctual" not in self.g.setdefault("extensionsUsed", []):
            self.g["extensionsUsed"].append("KHR_lights_punctual")
        n = {"name": name, "extensions": {"KHR_lights_punctual": {"light": len(ext["lights"]) - 1}}}
        if pos:
            n["translation"] = list(pos)
        if direction:
            n["rotation"] = quat_from_to([0.0, 0.0, -1.0], direction)
        self.node(n)

    def write(self, path, environment=None, expected=None):
        if environment is not None:
            self.g["scenes"][0]["extras"] = {"environment": {"radiance": list(environment)}}
        if expected is not None:
            self.g["asset"]["extras"] = {"expected": expected}
        self.g["buffers"] = [{"byteLength": len(self.bin),
                              "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(self.bin)).decode()}]
        with open(path, "w") as f:
            json.dump(self.g, f, indent=1)
        print("wrote", os.path.relpath(path, ROOT))


def plane(g, mat, s=100.0):
    # y = 0, CCW seen from +Y
    g.mesh("plane", [(-s, 0, -s), (-s, 0, s), (s, 0, s), (s, 0, -s)], [0, 1, 2, 0, 2, 3], mat)


def box(g, name, lo, hi, mat, inward=True, skip=()):
    """An axis-aligned box as 6 quads (faces listed by name: -x +x -y +y -z +z), normals inward or outward."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    faces = {
        "-x": [(x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)],
        "+x": [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)],
        "-y": [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],
        "+y": [(x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0)],
        "-z": [(x0, y0, z0), (x0, y1, z0), (x1, y1, z0), (x1, y0, z0)],
        "+z": [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
    }
    pos, idx = [], []
    for k, q in faces.items():
        if k in skip:
            continue
        b = len(pos)
        pos += q
        # listed CCW seen from outside; inward flips the winding
        idx += [b, b + 2, b + 1, b, b + 3, b + 2] if inward else [b, b + 1, b + 2, b, b + 2, b + 3]
    g.mesh(name, pos, idx, mat)


def quad_light(g, name, c, half, y, radiance, strength=1.0, up=False):
    lm = g.material(name, (0.0, 0.0, 0.0), emissive=radiance, strength=strength)
    (cx, cz) = c
    p = [(cx - half, y, cz - half), (cx + half, y, cz - half), (cx + half, y, cz + half), (cx - half, y, cz + half)]
    g.mesh(name, p, [0, 2, 1, 0, 3, 2] if up else [0, 1, 2, 0, 2, 3], lm)


def write_png_checker(path, n=64, check=2):
    import zlib
    raw = b""
    for y in range(n):
        raw += b"\0" + b"".join((b"\xf0\xf0\xf0" if ((x // check) + (y // check)) % 2 == 0 else b"\x20\x20\x20") for x in range(n))
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", n, n, 8, 2, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def stability(st):
    white, red, green = (0.7, 0.7, 0.7), (0.7, 0.1, 0.1), (0.1, 0.6, 0.1)
    cam = ((0.5, 0.5, -1.1), [0.0, 0.0, 1.0], 0.8)

    def room(g, skip=()):
        w = g.material("white", white)
        box(g, "room", (0, 0, 0), (1, 1, 1), w, skip=skip)
        return w

    # 1. light leaking through a thin wall: a bright room behind a 1 mm wall
    g = Gltf(); w = room(g)
    box(g, "wall", (0, 0, 0.6), (1, 1, 0.601), w, inward=False)
    quad_light(g, "bright", (0.5, 0.8), 0.1, 0.999, (1.0, 1.0, 1.0), 400.0)
    quad_light(g, "dim", (0.5, 0.3), 0.1, 0.999, (1.0, 0.9, 0.8), 8.0)
    g.camera("camera", (0.5, 0.5, 0.02), [0.0, 0.0, 1.0], 1.2)
    g.write(os.path.join(st, "thin-wall.gltf"), expected={"case": "light leaking through a thin wall"})
    # 2. a small gap: the dividing wall stops 2 mm short of the floor
    g = Gltf(); w = room(g)
    box(g, "wall", (0, 0.002, 0.6), (1, 1, 0.61), w, inward=False)
    quad_light(g, "bright", (0.5, 0.8), 0.1, 0.999, (1.0, 1.0, 1.0), 200.0)
    quad_light(g, "dim", (0.5, 0.3), 0.1, 0.999, (1.0, 0.9, 0.8), 8.0)
    g.camera("camera", (0.5, 0.5, 0.02), [0.0, -0.3, 0.95], 1.2)
    g.write(os.path.join(st, "small-gap.gltf"), expected={"case": "light through a small gap"})
    # 3. a bright small indirect source: a sunlit spot under a small skylight lights the room
    g = Gltf(); w = g.material("white", white)
    box(g, "room", (0, 0, 0), (1, 1, 1), w, skip=("+y", "-z"))
    roof = [(0, 1, 0), (1, 1, 0), (1, 1, 0.45), (0, 1, 0.45), (0, 1, 0.55), (1, 1, 0.55), (1, 1, 1), (0, 1, 1),
            (0, 1, 0.45), (0.45, 1, 0.45), (0.45, 1, 0.55), (0, 1, 0.55), (0.55, 1, 0.45), (1, 1, 0.45), (1, 1, 0.55), (0.55, 1, 0.55)]
    g.mesh("roof", roof, [0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7, 8, 9, 10, 8, 10, 11, 12, 13, 14, 12, 14, 15], w)
    g.light("sun", "directional", (1.0, 1.0, 1.0), 20.0, direction=[0.0, -1.0, 0.0])
    g.camera("camera", *cam)
    g.write(os.path.join(st, "skylight.gltf"), expected={"case": "bright small indirect source"})
    # 4. thin geometry: slats in front of the back wall
    g = Gltf(); w = room(g, skip=("-z",))
    for i in range(8):
        x = 0.1 + 0.1 * i
        box(g, "slat%d" % i, (x, 0.05, 0.7), (x + 0.004, 0.95, 0.704), w, inward=False)
    quad_light(g, "light", (0.5, 0.5), 0.15, 0.999, (1.0, 0.9, 0.8), 12.0)
    g.camera("camera", *cam)
    g.write(os.path.join(st, "thin-slats.gltf"), expected={"case": "thin geometry"})
    # 5. glossy next to diffuse: a GGX floor beside coloured diffuse walls
    g = Gltf(); w = g.material("white", white); r = g.material("red", red); gr = g.material("green", green)
    gl = g.material("glossy", (0.8, 0.8, 0.8), roughness=0.3)
    box(g, "room", (0, 0, 0), (1, 1, 1), w, skip=("-y", "-x", "+x", "-z"))
    box(g, "left", (0, 0, 0), (1, 1, 1), r, skip=("-y", "+y", "+x", "-z", "+z"))
    box(g, "right", (0, 0, 0), (1, 1, 1), gr, skip=("-y", "+y", "-x", "-z", "+z"))
    box(g, "floor", (0, 0, 0), (1, 1, 1), gl, skip=("+y", "-x", "+x", "-z", "+z"))
    quad_light(g, "light", (0.5, 0.5), 0.15, 0.999, (1.0, 0.9, 0.8), 12.0)
    g.camera("camera", *cam)
    g.write(os.path.join(st, "glossy-floor.gltf"), expected={"case": "glossy next to diffuse"})
    # 6. high-frequency albedo: a checker texture on the floor
    write_png_checker(os.path.join(st, "checker.png"))
    g = Gltf(); w = g.material("white", white)
    box(g, "room", (0, 0, 0), (1, 1, 1), w, skip=("-y", "-z"))
    fm = g.material("checker", (1.0, 1.0, 1.0))
    g.g["images"] = [{"uri": "checker.png", "mimeType": "image/png"}]
    g.g["samplers"] = [{"magFilter": 9728, "minFilter": 9728}]
    g.g["textures"] = [{"source": 0, "sampler": 0}]
    g.g["materials"][fm]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    pos = [(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)]
    flat = [c for p in pos for c in p]
    pv = g._view(struct.pack("<12f", *flat), 34962)
    g.g["accessors"].append({"bufferView": pv, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 0, 1]})
    uv = [0, 0, 8, 0, 8, 8, 0, 8]
    tv = g._view(struct.pack("<8f", *uv), 34962)
    g.g["accessors"].append({"bufferView": tv, "componentType": 5126, "count": 4, "type": "VEC2"})
    iv = g._view(struct.pack("<6I", 0, 2, 1, 0, 3, 2), 34963)
    g.g["accessors"].append({"bufferView": iv, "componentType": 5125, "count": 6, "type": "SCALAR"})
    n = len(g.g["accessors"])
    g.g["meshes"].append({"name": "floor", "primitives": [{"attributes": {"POSITION": n - 3, "TEXCOORD_0": n - 2}, "indices": n - 1, "material": fm, "mode": 4}]})
    g.node({"name": "floor", "mesh": len(g.g["meshes"]) - 1})
    quad_light(g, "light", (0.5, 0.5), 0.15, 0.999, (1.0, 0.9, 0.8), 12.0)
    g.camera("camera", (0.5, 0.6, -0.6), [0.0, -0.45, 0.9], 0.9)
    g.write(os.path.join(st, "checker-floor.gltf"), expected={"case": "high-frequency albedo"})
    # 7. a small bright light (path tracing struggles)
    g = Gltf(); w = room(g, skip=("-z",))
    box(g, "block", (0.6, 0, 0.5), (0.85, 0.3, 0.75), w, inward=False)
    quad_light(g, "tiny", (0.3, 0.5), 0.01, 0.999, (1.0, 0.9, 0.8), 2000.0)
    g.camera("camera", *cam)
    g.write(os.path.join(st, "tiny-light.gltf"), expected={"case": "small bright light"})
    # 8. mostly indirect light: the light faces the ceiling
    g = Gltf(); w = room(g, skip=("-z",))
    box(g, "block", (0.6, 0, 0.5), (0.85, 0.3, 0.75), w, inward=False)
    quad_light(g, "up", (0.5, 0.5), 0.1, 0.9, (1.0, 0.9, 0.8), 30.0, up=True)
    box(g, "shade", (0.38, 0.895, 0.38), (0.62, 0.8999, 0.62), w, inward=False)
    g.camera("camera", *cam)
    g.write(os.path.join(st, "indirect-only.gltf"), expected={"case": "mostly indirect light"})


def main():
    a = os.path.join(ROOT, "analytic")
    b = os.path.join(ROOT, "bad")
    os.makedirs(a, exist_ok=True)
    os.makedirs(b, exist_ok=True)
    down = [0.0, -1.0, 0.0]

    albedo = (0.5, 0.3, 0.8)
    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    g.camera("camera", (0, 1, 0), down, 0.5)
    env = (1.0, 0.8, 0.6)
    g.write(os.path.join(a, "sky-plane.gltf"), environment=env,
            expected={"radiance": [albedo[i] * env[i] for i in range(3)], "formula": "albedo * L_env"})

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    g.camera("camera", (0, 1, 0), down, 0.5)
    th = math.radians(60.0)
    travel = [math.sin(th), -math.cos(th), 0.0]
    color, inten = (1.0, 0.5, 0.25), 3.0
    g.light("sun", "directional", color, inten, direction=travel)
    E = [c * inten for c in color]
    g.write(os.path.join(a, "sun-plane.gltf"),
            expected={"radiance": [albedo[i] / math.pi * E[i] * math.cos(th) for i in range(3)],
                      "formula": "albedo/pi * E_sun * cos(60 deg)"})

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    g.camera("camera", (0, 1, 0), down, 0.3)
    g.light("bulb", "point", (1.0, 1.0, 1.0), 10.0, pos=(0.0, 2.0, 0.0))
    g.write(os.path.join(a, "point-plane.gltf"),
            expected={"intensity": 10.0, "light_height": 2.0, "formula": "albedo/pi * I cos(theta) / d^2 (per hit point)"})

    rho, le = (0.5, 0.25, 0.75), (1.0, 1.0, 1.0)
    g = Gltf(); m = g.material("furnace", rho, emissive=le)
    # cube [-1,1]^3 with faces pointing inward (CCW seen from inside)
    P = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]
    quads = [(0, 1, 2, 3), (5, 4, 7, 6), (4, 0, 3, 7), (1, 5, 6, 2), (4, 5, 1, 0), (3, 2, 6, 7)]
    idx = []
    for q in quads:
        idx += [q[0], q[1], q[2], q[0], q[2], q[3]]
    g.mesh("cube", P, idx, m)
    g.camera("camera", (0.1, 0.2, 0.3), [0.3, -0.2, -0.93], 1.2)
    g.write(os.path.join(a, "furnace.gltf"),
            expected={"albedo": list(rho), "emission": list(le), "formula": "Le * sum_{i=0}^{B+1} albedo^i"})

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    lm = g.material("light", (0.0, 0.0, 0.0), emissive=(1.0, 0.8, 0.5), strength=4.0)
    # a 0.6 x 0.6 emitter at height 1, off to +x, facing down (CCW seen from below)
    g.mesh("light", [(0.2, 1, -0.3), (0.8, 1, -0.3), (0.8, 1, 0.3), (0.2, 1, 0.3)], [0, 1, 2, 0, 2, 3], lm)
    g.camera("camera", (0, 0.5, 1.5), [0.0, -0.3, -0.95], 0.8)
    g.write(os.path.join(a, "quad-light.gltf"),
            expected={"formula": "irradiance field of a Lambertian emitter over a plane (gradients test)"})

    st = os.path.join(ROOT, "stability")
    os.makedirs(st, exist_ok=True)
    stability(st)

    # ---- bad inputs
    with open(os.path.join(b, "broken.gltf"), "w") as f:
        f.write('{"asset": {"version": "2.0"}, "meshes": [ {"primitives": [')
    with open(os.path.join(b, "not-a-png.png"), "wb") as f:
        f.write(b"this is not a PNG file")
    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    g.g["images"] = [{"uri": "not-a-png.png", "mimeType": "image/png"}]
    g.g["textures"] = [{"source": 0}]
    g.g["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    g.camera("camera", (0, 1, 0), down, 0.5)
    g.write(os.path.join(b, "bad-texture.gltf"), environment=env)

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    g.mesh("nan", [(0, 0.5, 0), (float("nan"), 0.5, 1), (1, 0.5, 0), (0, 0.6, 0), (float("inf"), 0.6, 1), (1, 0.6, 0)], None, m)
    g.camera("camera", (0, 1, 0), down, 0.5)
    g.write(os.path.join(b, "nan-vertices.gltf"), environment=env)

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    # a collinear triangle, one with a repeated vertex, one of zero size
    g.mesh("degenerate", [(0, 0.5, 0), (0.5, 0.5, 0), (1, 0.5, 0), (0, 0.6, 0), (0, 0.6, 0), (1, 0.6, 1), (2, 2, 2), (2, 2, 2), (2, 2, 2)], None, m)
    g.camera("camera", (0, 1, 0), down, 0.5)
    g.write(os.path.join(b, "degenerate.gltf"), environment=env)

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    # a sliver: kept by the loader (not degenerate), but d00*d11 - d01^2 cancels to 0 in f32
    g.mesh("sliver", [(-1, 0.5, 0), (1, 0.5, 0), (0, 0.5, 1e-5)], None, m)
    g.camera("camera", (0, 1, 0), down, 0.5)
    g.write(os.path.join(b, "sliver.gltf"), environment=env)

    g = Gltf(); m = g.material("grey", albedo)
    g.mesh("degenerate", [(0, 0.5, 0), (0.5, 0.5, 0), (1, 0.5, 0)], None, m)
    g.write(os.path.join(b, "only-degenerate.gltf"), environment=env)

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    g.camera("camera", (0, 1, 0), down, 0.5)
    g.write(os.path.join(b, "no-lights.gltf"))

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    g.write(os.path.join(b, "no-camera.gltf"), environment=env)

    g = Gltf(); m = g.material("grey", albedo); plane(g, m)
    g.camera("camera", (0, 1, 0), down, 0.5)
    g.write(os.path.join(b, "missing-buffer.gltf"), environment=env)
    with open(os.path.join(b, "missing-buffer.gltf")) as f:
        d = json.load(f)
    d["buffers"][0]["uri"] = "does-not-exist.bin"
    with open(os.path.join(b, "missing-buffer.gltf"), "w") as f:
        json.dump(d, f, indent=1)


if __name__ == "__main__":
    sys.exit(main())
