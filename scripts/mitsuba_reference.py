#!/usr/bin/env python3
"""Independent reference render of the Cornell box fixture with Mitsuba 3.

What it does
------------
Loads ``fixtures/cornell-box/cornell-box.gltf`` (+ ``cornell-box.bin``) with a small
glTF 2.0 reader of its own (json + numpy; Mitsuba 3 has no glTF loader), builds one
``mi.Mesh`` per glTF primitive, and renders the scene K times with distinct seeds using
Mitsuba 3 (variant ``scalar_rgb``).  It then writes, to ``--out`` (default
``fixtures/cornell-box/reference/``):

* ``mitsuba-<W>-mean.exr``   per-pixel mean of the K renders (linear RGB, float32,
  channels exactly ``R``, ``G``, ``B``),
* ``mitsuba-<W>-stderr.exr`` per-pixel standard error of that mean, per channel
  (sample std of the K renders with ddof=1, divided by sqrt(K)),
* ``mitsuba-<W>.json``       the settings, Mitsuba version, timings and summary numbers.

(``<W>`` is the width; the defaults are 64x64.)  The Rust tests read the committed EXRs;
they never run this script.

Install / run
-------------
    python3 -m venv /tmp/mitsuba-venv
    /tmp/mitsuba-venv/bin/pip install mitsuba numpy      # tested with mitsuba 3.9.1
    /tmp/mitsuba-venv/bin/python scripts/mitsuba_reference.py \
        [--width 64 --height 64 --spp S --renders K --threads 2 --out DIR]

Conventions matched to irrcache
-------------------------------
* Geometry: positions and indices straight from the glTF (node TRS is applied if a mesh
  node has one; this fixture has none).  No vertex normals are given to Mitsuba, so
  shading uses the flat face normal cross(p1-p0, p2-p0) of the CCW winding; the script
  asserts that it agrees in sign with the glTF NORMAL attribute.
* Materials: every material is metallic 0 / roughness 1, so a Lambertian ``diffuse``
  with reflectance = baseColorFactor.rgb (linear), wrapped in ``twosided`` because
  irrcache shades both sides of a surface as Lambertian (normal flipped toward the
  incoming ray).
* Light: the material with an emissiveFactor gets an ``area`` emitter with radiance
  emissiveFactor x KHR_materials_emissive_strength (= (17, 12, 4) W/(sr m^2)).  Mitsuba's
  area emitter is one-sided: it emits only on the side the face normal points to
  (CCW normal, -Y here), like irrcache.  The light also reflects with its baseColor (0.78).
* No environment: escaping rays carry 0.
* Camera: the glTF camera node (translation, rotation quaternion, yfov; glTF cameras look
  along local -Z, local +Y up, local +X is image-right) becomes a ``perspective`` sensor,
  fov_axis 'y', fov = degrees(yfov), to_world = look_at(o, o + forward, up).  Mitsuba's
  look_at makes camera +X = cross(up, forward) point to image-LEFT, which here equals
  glTF image-right negated, as required.  The script checks numerically that
  ``sensor.sample_ray`` gives exactly irrcache's ray
  normalize(right*sx + up*sy + forward), sx = (2(x+u)/W - 1) tan(yfov/2) W/H,
  sy = (1 - 2(y+v)/H) tan(yfov/2), pixel row y = 0 at the top, for a set of (x, y, u, v).
* Pixel filter: ``box`` reconstruction filter with ``independent`` sampler, i.e. each pixel is
  the plain average of uniformly jittered samples inside it.
* Integrator: ``path``, max_depth = 4 (Mitsuba counts path segments, the emitter hit
  included: longest path camera -> x1 -> x2 -> x3 -> light, i.e. the primary hit plus 2
  further bounces, plus next-event estimation at x3), rr_depth = 100 (no Russian roulette
  at these depths), hide_emitters = false.
* Orientation check: the red wall (x ~ 0.556) must be on the left of the image, green on
  the right, the light at the top; asserted on the result.
"""

import argparse
import json
import math
import os
import struct
import sys
import time

import numpy as np

# node transforms as the shared reader computes them (scripts/mitsuba_scene.py, which follows scene.rs)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mitsuba_scene import node_local  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_GLTF = os.path.join(ROOT, "fixtures", "cornell-box", "cornell-box.gltf")
DEFAULT_OUT = os.path.join(ROOT, "fixtures", "cornell-box", "reference")

COMPONENT = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2),
             5125: ("I", 4), 5126: ("f", 4)}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


# ----------------------------------------------------------------------------- glTF reading
def load_gltf(path):
    with open(path) as f:
        doc = json.load(f)
    base = os.path.dirname(path)
    buffers = []
    for b in doc["buffers"]:
        uri = b["uri"]
        if uri.startswith("data:"):
            raise SystemExit("data: URIs not supported by this small reader")
        with open(os.path.join(base, uri), "rb") as f:
            data = f.read()
        assert len(data) >= b["byteLength"], "buffer shorter than byteLength"
        buffers.append(data)
    return doc, buffers


def read_accessor(doc, buffers, index):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    fmt, size = COMPONENT[acc["componentType"]]
    n = NCOMP[acc["type"]]
    count = acc["count"]
    stride = view.get("byteStride", size * n)
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    data = buffers[view["buffer"]]
    out = np.empty((count, n), dtype=np.float64 if fmt == "f" else np.int64)
    for i in range(count):
        out[i] = struct.unpack_from("<" + fmt * n, data, start + i * stride)
    return out if n > 1 else out[:, 0]


def walk_nodes(doc):
    """Yield (node_index, node, world_matrix) for every node of the default scene."""
    scene = doc["scenes"][doc.get("scene", 0)]
    stack = [(i, np.eye(4)) for i in scene["nodes"]]
    while stack:
        i, parent = stack.pop()
        node = doc["nodes"][i]
        world = parent @ node_local(node)
        yield i, node, world
        for c in node.get("children", []):
            stack.append((c, world))


def scene_description(gltf_path):
    doc, buffers = load_gltf(gltf_path)
    meshes = []   # dicts: name, positions (n,3), faces (m,3), normals (n,3) or None, material
    camera = None
    for _, node, world in walk_nodes(doc):
        if "mesh" in node:
            nonidentity = not np.allclose(world, np.eye(4))
            for p_i, prim in enumerate(doc["meshes"][node["mesh"]]["primitives"]):
                assert prim.get("mode", 4) == 4, "only triangle lists are supported"
                pos = read_accessor(doc, buffers, prim["attributes"]["POSITION"])
                pos = (world[:3, :3] @ pos.T).T + world[:3, 3]
                nrm = None
                if "NORMAL" in prim["attributes"]:
                    nrm = read_accessor(doc, buffers, prim["attributes"]["NORMAL"])
                    nm = np.linalg.inv(world[:3, :3]).T
                    nrm = (nm @ nrm.T).T
                    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
                if "indices" in prim:
                    idx = read_accessor(doc, buffers, prim["indices"]).reshape(-1, 3)
                else:
                    idx = np.arange(len(pos)).reshape(-1, 3)
                if np.linalg.det(world[:3, :3]) < 0:
                    idx = idx[:, [0, 2, 1]]  # mirrored node: keep the CCW-front convention
                meshes.append(dict(name=f"{node.get('name', 'mesh')}_{p_i}", positions=pos,
                                   faces=idx, normals=nrm, material=prim.get("material"),
                                   node_transform=bool(nonidentity)))
        if "camera" in node:
            cam = doc["cameras"][node["camera"]]
            assert cam["type"] == "perspective"
            assert camera is None, "more than one camera node"
            r = world[:3, :3] / np.linalg.norm(world[:3, :3], axis=0)
            camera = dict(name=node.get("name"), origin=world[:3, 3].copy(),
                          right=r @ np.array([1.0, 0, 0]), up=r @ np.array([0, 1.0, 0]),
                          forward=r @ np.array([0, 0, -1.0]),
                          yfov=cam["perspective"]["yfov"],
                          aspect=cam["perspective"].get("aspectRatio"))
    assert camera is not None, "no camera node"
    materials = []
    for m in doc["materials"]:
        pbr = m.get("pbrMetallicRoughness", {})
        base = pbr.get("baseColorFactor", [1, 1, 1, 1])[:3]
        assert "baseColorTexture" not in pbr, "textures not supported"
        metallic, rough = pbr.get("metallicFactor", 1.0), pbr.get("roughnessFactor", 1.0)
        assert metallic == 0.0 and rough == 1.0, f"material {m.get('name')} is not Lambertian"
        ef = m.get("emissiveFactor", [0, 0, 0])
        strength = m.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get(
            "emissiveStrength", 1.0)
        materials.append(dict(name=m.get("name"), base=[float(c) for c in base],
                              emission=[float(c) * float(strength) for c in ef]))
    return meshes, materials, camera


# ----------------------------------------------------------------------------- Mitsuba scene
def build_scene(mi, meshes, materials, camera, width, height, max_depth, rr_depth):
    scene = {"type": "scene", "integrator": {"type": "path", "max_depth": max_depth,
                                             "rr_depth": rr_depth, "hide_emitters": False}}
    o, f, u = camera["origin"], camera["forward"], camera["up"]
    scene["sensor"] = {
        "type": "perspective",
        "fov_axis": "y",
        "fov": math.degrees(camera["yfov"]),
        "near_clip": 1e-3,
        "far_clip": 1e3,
        "to_world": mi.ScalarTransform4f().look_at(origin=o.tolist(), target=(o + f).tolist(),
                                                   up=u.tolist()),
        "sampler": {"type": "independent", "sample_count": 1},
        "film": {"type": "hdrfilm", "width": width, "height": height,
                 "pixel_format": "rgb", "component_format": "float32",
                 "rfilter": {"type": "box"}},
    }
    n_emitters = 0
    for k, m in enumerate(meshes):
        mat = materials[m["material"]]
        props = mi.Properties()
        props["bsdf"] = mi.load_dict({"type": "twosided", "material": {
            "type": "diffuse", "reflectance": {"type": "rgb", "value": mat["base"]}}})
        if any(c > 0 for c in mat["emission"]):
            props["emitter"] = mi.load_dict({"type": "area", "radiance": {
                "type": "rgb", "value": mat["emission"]}})
            n_emitters += 1
        nv, nf = len(m["positions"]), len(m["faces"])
        mesh = mi.Mesh(m["name"], nv, nf, props, has_vertex_normals=False)
        params = mi.traverse(mesh)
        params["vertex_positions"] = type(params["vertex_positions"])(
            m["positions"].astype(np.float32).ravel().tolist())
        params["faces"] = type(params["faces"])(m["faces"].astype(np.uint32).ravel().tolist())
        params.update()
        # Flat face normals from the winding must agree with the glTF NORMAL attribute.
        if m["normals"] is not None:
            for fi in range(nf):
                fn = np.array(mesh.face_normal(fi))
                for vi in m["faces"][fi]:
                    d = float(fn @ m["normals"][vi])
                    assert d > 0.999, f"{m['name']} face {fi}: face normal {fn} vs glTF " \
                                      f"normal {m['normals'][vi]} (dot {d})"
        scene[f"mesh_{k:02d}_{m['name']}"] = mesh
    assert n_emitters >= 1, "no emissive material"
    return mi.load_dict(scene)


def check_camera(mi, scene, camera, width, height):
    """Mitsuba's primary rays must equal irrcache's pinhole mapping."""
    sensor = scene.sensors()[0]
    t = math.tan(camera["yfov"] / 2)
    aspect = width / height
    worst = 0.0
    rng = np.random.default_rng(1)
    pts = [(0, 0, 0.0, 0.0), (width - 1, height - 1, 0.999, 0.999), (0, height - 1, 0.5, 0.5),
           (width - 1, 0, 0.25, 0.75), (width // 2, height // 2, 0.0, 0.0)]
    pts += [(int(rng.integers(width)), int(rng.integers(height)), *rng.random(2)) for _ in range(20)]
    for x, y, uu, vv in pts:
        sx = (2 * (x + uu) / width - 1) * t * aspect
        sy = (1 - 2 * (y + vv) / height) * t
        d = camera["right"] * sx + camera["up"] * sy + camera["forward"]
        d /= np.linalg.norm(d)
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f((x + uu) / width, (y + vv) / height),
                                   mi.Point2f(0.5, 0.5))
        md = np.array(ray.d)
        mo = np.array(ray.o)
        worst = max(worst, float(np.abs(md - d).max()))
        # Mitsuba starts the ray on the near plane along the same line through the origin.
        off = mo - camera["origin"]
        assert np.linalg.norm(np.cross(off, d)) < 1e-5, "ray does not pass through the eye"
    assert worst < 1e-5, f"camera mismatch: max |d_mitsuba - d_irrcache| = {worst}"
    return worst


def orientation_checks(img, materials):
    h, w, _ = img.shape
    left, right = img[:, :10, :].mean(axis=(0, 1)), img[:, -10:, :].mean(axis=(0, 1))
    top, bottom = img[:max(2, h // 16)].mean(), img[-max(2, h // 16):].mean()
    names = [m["name"] for m in materials]
    assert "red" in names and "green" in names
    assert left[0] > right[0], f"red wall not on the left: left {left}, right {right}"
    assert right[1] > left[1], f"green wall not on the right: left {left}, right {right}"
    assert left[0] > left[1] and right[1] > right[0]
    # The light (radiance 17,12,4) is the brightest thing; it must sit in the top quarter.
    lum = img.sum(axis=2)
    ys, _ = np.unravel_index(np.argmax(lum), lum.shape)
    assert ys < h // 4, f"brightest pixel at row {ys}, expected the light near the top"
    return dict(left10_mean_rgb=left.tolist(), right10_mean_rgb=right.tolist(),
                brightest_row=int(ys), top_mean=float(top), bottom_mean=float(bottom))


def write_exr(mi, path, img):
    bmp = mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32), mi.Bitmap.PixelFormat.RGB)
    bmp.write(path)
    back = mi.Bitmap(path)
    names = [back.struct_()[i].name for i in range(back.channel_count())]
    assert names == ["R", "G", "B"], f"{path}: channel names {names}"
    arr = np.array(back)
    assert arr.shape == img.shape and np.allclose(arr, img, rtol=0, atol=0), "EXR round trip"
    return names


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gltf", default=DEFAULT_GLTF)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--height", type=int, default=64)
    ap.add_argument("--spp", type=int, default=8192, help="samples per pixel of each render")
    ap.add_argument("--renders", type=int, default=16, help="independent renders K")
    ap.add_argument("--max-depth", type=int, default=4)
    ap.add_argument("--rr-depth", type=int, default=100)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed-base", type=int, default=1000)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--prefix", default=None, help="file prefix (default mitsuba-<width>)")
    args = ap.parse_args()

    import drjit as dr
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    dr.set_thread_count(args.threads)

    meshes, materials, camera = scene_description(args.gltf)
    if camera["aspect"] is not None:
        assert abs(camera["aspect"] - args.width / args.height) < 1e-6, \
            "image aspect differs from the glTF camera's aspectRatio"
    scene = build_scene(mi, meshes, materials, camera, args.width, args.height,
                        args.max_depth, args.rr_depth)
    cam_err = check_camera(mi, scene, camera, args.width, args.height)
    print(f"mitsuba {mi.__version__} {mi.variant()}, {len(meshes)} meshes, "
          f"{sum(len(m['faces']) for m in meshes)} triangles, camera max dir err {cam_err:.2e}",
          flush=True)

    renders = []
    t0 = time.time()
    for k in range(args.renders):
        t1 = time.time()
        img = np.array(mi.render(scene, seed=args.seed_base + k, spp=args.spp), dtype=np.float64)
        renders.append(img[:, :, :3])
        print(f"render {k + 1}/{args.renders}: seed {args.seed_base + k}, {args.spp} spp, "
              f"{time.time() - t1:.1f} s, mean {img[:, :, :3].mean(axis=(0, 1))}", flush=True)
    seconds = time.time() - t0
    stack = np.stack(renders)
    mean = stack.mean(axis=0)
    stderr = stack.std(axis=0, ddof=1) / math.sqrt(args.renders) if args.renders > 1 \
        else np.zeros_like(mean)

    orient = orientation_checks(mean, materials)
    mean_rgb = mean.mean(axis=(0, 1))
    rel = stderr / np.maximum(mean, 1e-12)
    lit = mean > 1e-6
    mean_rel_stderr = float(rel[lit].mean())
    rel_stderr_of_image_mean = (stack.mean(axis=(1, 2)).std(axis=0, ddof=1)
                                / math.sqrt(args.renders) / mean_rgb).tolist()

    os.makedirs(args.out, exist_ok=True)
    prefix = args.prefix or f"mitsuba-{args.width}"
    mean_path = os.path.join(args.out, f"{prefix}-mean.exr")
    err_path = os.path.join(args.out, f"{prefix}-stderr.exr")
    names = write_exr(mi, mean_path, mean.astype(np.float32))
    write_exr(mi, err_path, stderr.astype(np.float32))

    info = {
        "renderer": "Mitsuba 3",
        "mitsuba_version": mi.__version__,
        "variant": mi.variant(),
        "scene": os.path.relpath(args.gltf, ROOT),
        "width": args.width,
        "height": args.height,
        "spp_per_render": args.spp,
        "renders": args.renders,
        "total_spp": args.spp * args.renders,
        "seeds": [args.seed_base + k for k in range(args.renders)],
        "threads": args.threads,
        "max_depth": args.max_depth,
        "max_depth_meaning": "Mitsuba path segments incl. the emitter hit: longest path "
                             "camera->x1->x2->x3->light (primary hit + 2 further bounces, "
                             "next-event estimation at x1..x3)",
        "rr_depth": args.rr_depth,
        "hide_emitters": False,
        "integrator": "path",
        "sampler": "independent",
        "rfilter": "box",
        "film": "hdrfilm rgb float32",
        "sensor": {"type": "perspective", "fov_axis": "y", "fov_deg": math.degrees(camera["yfov"]),
                   "yfov_rad": camera["yfov"], "origin": camera["origin"].tolist(),
                   "forward": camera["forward"].tolist(), "up": camera["up"].tolist(),
                   "image_right": camera["right"].tolist(),
                   "max_dir_error_vs_irrcache_mapping": cam_err},
        "bsdf": "twosided(diffuse(baseColorFactor.rgb)) for every material",
        "emitter": "area (one-sided, front = CCW normal) radiance = emissiveFactor x "
                   "emissiveStrength on the emissive material's mesh",
        "materials": materials,
        "environment": "none (escaping rays = 0)",
        "seconds": round(seconds, 2),
        "mean_rgb": mean_rgb.tolist(),
        "mean_relative_stderr_over_pixels": mean_rel_stderr,
        "relative_stderr_of_image_mean_rgb": rel_stderr_of_image_mean,
        "orientation": orient,
        "files": {"mean": os.path.basename(mean_path), "stderr": os.path.basename(err_path),
                  "channels": names},
        "stderr_definition": "sample std (ddof=1) of the K renders / sqrt(K), per pixel and channel",
        "script": "scripts/mitsuba_reference.py",
    }
    json_path = os.path.join(args.out, f"{prefix}.json")
    with open(json_path, "w") as f:
        json.dump(info, f, indent=2)
        f.write("\n")
    print(json.dumps({k: info[k] for k in ("seconds", "mean_rgb", "mean_relative_stderr_over_pixels",
                                           "relative_stderr_of_image_mean_rgb", "orientation")},
                     indent=1))
    for p in (mean_path, err_path, json_path):
        print(f"{p}: {os.path.getsize(p)} bytes")


if __name__ == "__main__":
    sys.exit(main())
