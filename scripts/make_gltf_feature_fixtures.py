#!/usr/bin/env python3
"""Writes the small glTF fixtures of the glTF features irrcache models beyond the core (standard library only;
re-run to regenerate; our own files, CC0 as the rest of fixtures/):

fixtures/analytic/spot-plane.gltf     diffuse plane under a tilted spot light (KHR_lights_punctual `spot`):
                                      radiance = albedo/pi * I falloff(theta) cos(theta_p) / d^2
fixtures/gltf-features/uv-transform.gltf  a textured quad whose base-colour texture is read through
                                      KHR_texture_transform (offset, rotation, scale, its texCoord override to set 1)
fixtures/gltf-features/texcoord1.gltf a textured quad whose base-colour texture names TEXCOORD_1
fixtures/gltf-features/vertex-colors.gltf  quads with COLOR_0 (float vec3, normalized u8 vec4, normalized u16
                                      vec4), one of them also textured
"""
import base64, importlib.util, json, math, os, struct, sys, zlib

HERE = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("make_fixtures", os.path.join(HERE, "make_fixtures.py"))
mf = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mf)
ROOT = mf.ROOT


def png_rgb(w, h, pixel):
    """A small RGB PNG (8 bits, no filter) with pixel(x, y) -> (r, g, b) bytes."""
    raw = b"".join(b"\0" + bytes(c for x in range(w) for c in pixel(x, y)) for y in range(h))
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


# a 4x4 texture with a distinct colour per texel (sRGB bytes), so a wrong UV reads a wrong colour
def texel4(x, y):
    return (40 + 60 * x, 40 + 60 * y, 220 - 50 * ((x + y) % 4))


def accessor(g, data, ctype, count, typ, fmt, normalized=False):
    v = g._view(struct.pack("<" + fmt * (len(data)), *data), 34962)
    a = {"bufferView": v, "componentType": ctype, "count": count, "type": typ}
    if normalized:
        a["normalized"] = True
    g.g["accessors"].append(a)
    return len(g.g["accessors"]) - 1


def quad(g, name, x0, z0, s, material, attrs=None, y=0.0):
    """A square of side s at height y, CCW seen from +Y, vertices (x0,z0), (x0,z0+s), (x0+s,z0+s), (x0+s,z0)."""
    P = [(x0, y, z0), (x0, y, z0 + s), (x0 + s, y, z0 + s), (x0 + s, y, z0)]
    flat = [c for p in P for c in p]
    pa = accessor(g, flat, 5126, 4, "VEC3", "f")
    g.g["accessors"][pa]["min"] = [min(p[i] for p in P) for i in range(3)]
    g.g["accessors"][pa]["max"] = [max(p[i] for p in P) for i in range(3)]
    ia = g._view(struct.pack("<6I", 0, 1, 2, 0, 2, 3), 34963)
    g.g["accessors"].append({"bufferView": ia, "componentType": 5125, "count": 6, "type": "SCALAR"})
    prim = {"attributes": {"POSITION": pa, **(attrs or {})}, "mode": 4, "indices": len(g.g["accessors"]) - 1,
            "material": material}
    g.g["meshes"].append({"name": name, "primitives": [prim]})
    g.node({"name": name, "mesh": len(g.g["meshes"]) - 1})


def texture(g):
    data = png_rgb(4, 4, texel4)
    v = g._view(data, None)
    del g.g["bufferViews"][v]["target"]
    g.g["images"] = [{"bufferView": v, "mimeType": "image/png"}]
    g.g["samplers"] = [{"magFilter": 9729, "minFilter": 9729}]
    g.g["textures"] = [{"source": 0, "sampler": 0}]


def main():
    a = os.path.join(ROOT, "analytic")
    f = os.path.join(ROOT, "gltf-features")
    os.makedirs(f, exist_ok=True)
    down = [0.0, -1.0, 0.0]
    albedo = (0.5, 0.3, 0.8)

    # ---- a tilted spot over a plane: inside its inner cone, in its falloff, and outside its outer cone
    g = mf.Gltf(); m = g.material("grey", albedo); mf.plane(g, m)
    g.camera("camera", (0, 4, 0), down, 1.0)
    axis = [0.25, -1.0, 0.1]
    n = math.sqrt(sum(c * c for c in axis)); axis = [c / n for c in axis]
    g.light("spot", "spot", (1.0, 0.8, 0.6), 20.0, pos=(0.0, 2.0, 0.0), direction=axis)
    g.g["extensions"]["KHR_lights_punctual"]["lights"][-1]["spot"] = {"innerConeAngle": 0.3, "outerConeAngle": 0.6}
    g.write(os.path.join(a, "spot-plane.gltf"),
            expected={"intensity": [20.0, 16.0, 12.0], "position": [0.0, 2.0, 0.0], "axis": axis,
                      "inner": 0.3, "outer": 0.6,
                      "formula": "albedo/pi * I t^2 cos(theta_p) / d^2, t = clamp((cos a - cos outer)/(cos inner - cos outer), 0, 1)"})

    # ---- KHR_texture_transform: UVs (0..1) on set 0 are a decoy; the transform names set 1 (texCoord override)
    g = mf.Gltf(); texture(g)
    m = g.material("textured", (1.0, 1.0, 1.0))
    tt = {"offset": [0.25, -0.5], "rotation": 0.4, "scale": [1.5, 0.75], "texCoord": 1}
    g.g["materials"][m]["pbrMetallicRoughness"]["baseColorTexture"] = {
        "index": 0, "texCoord": 0, "extensions": {"KHR_texture_transform": tt}}
    uv0 = [0.9, 0.9] * 4
    uv1 = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0]
    attrs = {"TEXCOORD_0": accessor(g, uv0, 5126, 4, "VEC2", "f"), "TEXCOORD_1": accessor(g, uv1, 5126, 4, "VEC2", "f")}
    quad(g, "quad", -1.0, -1.0, 2.0, m, attrs)
    g.camera("camera", (0, 2, 0), down, 1.0)
    g.g.setdefault("extensionsUsed", []).append("KHR_texture_transform")
    g.write(os.path.join(f, "uv-transform.gltf"), environment=(1.0, 1.0, 1.0),
            expected={"transform": tt, "formula": "uv' = T R S uv (the README's matrix read by rows, as its example)"})

    # ---- texCoord 1 without a transform, stored as normalized u16
    g = mf.Gltf(); texture(g)
    m = g.material("textured", (1.0, 1.0, 1.0))
    g.g["materials"][m]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0, "texCoord": 1}
    uv1 = [0, 0, 0, 65535, 65535, 65535, 65535, 0]
    attrs = {"TEXCOORD_0": accessor(g, uv0, 5126, 4, "VEC2", "f"),
             "TEXCOORD_1": accessor(g, uv1, 5123, 4, "VEC2", "H", normalized=True)}
    quad(g, "quad", -1.0, -1.0, 2.0, m, attrs)
    g.camera("camera", (0, 2, 0), down, 1.0)
    g.write(os.path.join(f, "texcoord1.gltf"), environment=(1.0, 1.0, 1.0))

    # ---- COLOR_0: float vec3, normalized u8 vec4, normalized u16 vec4 on a textured material
    g = mf.Gltf(); texture(g)
    plain = g.material("white", (0.9, 0.8, 0.7))
    tex = g.material("textured", (1.0, 0.9, 0.8))
    g.g["materials"][tex]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    c3 = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]
    quad(g, "float", -1.0, -1.0, 1.0, plain, {"COLOR_0": accessor(g, c3, 5126, 4, "VEC3", "f")})
    c8 = [255, 128, 0, 255, 0, 255, 64, 255, 32, 32, 255, 255, 255, 255, 255, 255]
    quad(g, "u8", 0.0, -1.0, 1.0, plain, {"COLOR_0": accessor(g, c8, 5121, 4, "VEC4", "B", normalized=True)})
    c16 = [65535, 32768, 16384, 65535, 16384, 65535, 32768, 65535, 0, 0, 65535, 65535, 65535, 65535, 65535, 65535]
    uv = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 0.0]
    quad(g, "u16-textured", -1.0, 0.0, 1.0, tex, {"COLOR_0": accessor(g, c16, 5123, 4, "VEC4", "H", normalized=True),
                                                 "TEXCOORD_0": accessor(g, uv, 5126, 4, "VEC2", "f")})
    quad(g, "uncoloured", 0.0, 0.0, 1.0, plain)
    g.camera("camera", (0, 2, 0), down, 1.0)
    g.write(os.path.join(f, "vertex-colors.gltf"), environment=(1.0, 1.0, 1.0))


if __name__ == "__main__":
    sys.exit(main())
