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
        # choose the rotation taking local -Z to forward
        q = quat_from_to([0.0, 0.0, -1.0], forward)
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
