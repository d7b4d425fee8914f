#!/usr/bin/env python3
"""glTF 2.0 (.gltf + .bin, or .glb) -> Mitsuba 3 scene, with irrcache's conventions.

A small reader of its own (json + numpy; Mitsuba 3 has no glTF loader) that flattens a glTF the way
``reference/src/scene.rs`` does, and a builder of the matching Mitsuba scene.  Used by
``scripts/bench-vs-mitsuba.sh`` (``scripts/bench_vs_mitsuba.py``); runs with any Mitsuba variant
(``scalar_rgb``, ``llvm_ad_rgb``).

What is read, as irrcache reads it (scene.rs is the truth; shared/scenes/README.md the conventions):

* Nodes: the default scene's node graph, depth-first in file order, world = parent x local (TRS or
  column-major ``matrix``).  A mesh under a mirroring transform (det < 0) has its winding reversed so the
  front face stays counter-clockwise.
* Triangles: ``mode`` 4 only, un-indexed (three vertices per triangle, as irrcache stores them); a triangle
  is dropped when non-finite or degenerate by scene.rs's test |e1 x e2|^2 <= 1e-12 max|edge|^4.
* Shading normals: the glTF NORMAL attribute through the inverse-transpose of the node matrix, normalised;
  a missing or degenerate one (|n|^2 <= 0.5 after normalisation) falls back to the triangle's geometric
  normal, per corner (irrcache's rule).  Emissive meshes get no vertex normals: their emitting side is
  then the geometric CCW side in Mitsuba as in irrcache (the script checks their NORMALs agree).
* Materials: metallic 0 and roughness 1 is Lambertian -> ``twosided(diffuse(baseColorFactor.rgb))``
  (irrcache reflects on both sides).  Anything else has irrcache's GGX + Schlick-Fresnel mixture, which
  Mitsuba has no exact twin for: a dielectric becomes ``twosided(diffuse(base))`` (or, asked,
  ``roughplastic``; see bsdf_dict), a metal ``twosided(roughconductor)``; each is listed in
  ``approximations``.  Textures are refused (use the *-notex.glb files).
* Emission: emissiveFactor x KHR_materials_emissive_strength -> ``area`` emitter (one-sided, CCW front).
* KHR_lights_punctual: ``directional`` -> ``directional`` (travel direction = node world -Z, irradiance =
  color x intensity); ``point`` -> ``point`` (intensity [cd] read as W/sr); spot is ignored (irrcache too).
* ``scenes[0].extras.environment.radiance`` -> ``constant`` emitter.
* Light selection: every emitter gets ``sampling_weight`` = irrcache's power estimate (lights.rs: area
  pi A lum(Le), sun pi r^2 lum(E), point 4 pi lum(I), environment 4 pi^2 r^2 lum(L), r = half the diagonal
  of the scene's bounding box), so both renderers pick lights with the same probabilities.
* Camera: the named camera node, else the first in traversal order (irrcache's default); glTF cameras look
  along local -Z with +Y up; -> ``perspective`` sensor, fov_axis 'y', fov = degrees(yfov), to_world =
  look_at(o, o + forward, up) (Mitsuba's camera +X then points image-left, which is what glTF's image-right
  negated needs).  ``check_camera`` verifies sensor.sample_ray against irrcache's pinhole mapping.
* Image height: round(width / aspectRatio) when the camera states one, else square (Camera::height_for).
"""

import base64
import json
import math
import os
import struct

import numpy as np

COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
             5126: np.float32}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
LUM = np.array([0.2126, 0.7152, 0.0722])


def luminance(c):
    return float(LUM @ np.asarray(c, dtype=np.float64))


# ----------------------------------------------------------------------------- glTF reading
def load_gltf(path):
    """(json document, list of buffers as bytes) from a .gltf (+ external or data: buffers) or a .glb."""
    with open(path, "rb") as f:
        raw = f.read()
    base = os.path.dirname(os.path.abspath(path))
    glb_bin = None
    if raw[:4] == b"glTF":
        version, length = struct.unpack_from("<II", raw, 4)
        assert version == 2, f"{path}: glb version {version}"
        off, doc = 12, None
        while off < min(length, len(raw)):
            clen, ctype = struct.unpack_from("<II", raw, off)
            chunk = raw[off + 8: off + 8 + clen]
            if ctype == 0x4E4F534A:    # JSON
                doc = json.loads(chunk.decode("utf-8"))
            elif ctype == 0x004E4942:  # BIN
                glb_bin = chunk
            off += 8 + clen + (-clen % 4)
        assert doc is not None, f"{path}: glb without a JSON chunk"
    else:
        doc = json.loads(raw.decode("utf-8"))
    buffers = []
    for i, b in enumerate(doc.get("buffers", [])):
        uri = b.get("uri")
        if uri is None:
            assert i == 0 and glb_bin is not None, "a buffer without uri must be the glb BIN chunk"
            data = glb_bin
        elif uri.startswith("data:"):
            data = base64.b64decode(uri.split(",", 1)[1])
        else:
            from urllib.parse import unquote
            with open(os.path.join(base, unquote(uri)), "rb") as f:
                data = f.read()
        assert len(data) >= b["byteLength"], "buffer shorter than byteLength"
        buffers.append(data)
    return doc, buffers


def read_accessor(doc, buffers, index):
    """An accessor as a float64 (count, n) array (n == 1: (count,)); normalized integers mapped as glTF says."""
    acc = doc["accessors"][index]
    assert "sparse" not in acc, "sparse accessors are not supported by this small reader"
    dt = np.dtype(COMPONENT[acc["componentType"]]).newbyteorder("<")
    n = NCOMP[acc["type"]]
    count = acc["count"]
    if "bufferView" not in acc:
        out = np.zeros((count, n))
    else:
        view = doc["bufferViews"][acc["bufferView"]]
        stride = view.get("byteStride", dt.itemsize * n)
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        data = buffers[view["buffer"]]
        arr = np.ndarray(shape=(count, n), dtype=dt, buffer=data, offset=start,
                         strides=(stride, dt.itemsize))
        out = arr.astype(np.float64)
        if acc.get("normalized", False):
            lim = {np.int8: 127.0, np.uint8: 255.0, np.int16: 32767.0, np.uint16: 65535.0}[dt.type]
            out = np.maximum(out / lim, -1.0)
    return out if n > 1 else out[:, 0]


def quat_to_mat(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def node_local(node):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
    m = np.eye(4)
    t = np.array(node.get("translation", [0, 0, 0]), dtype=np.float64)
    q = np.array(node.get("rotation", [0, 0, 0, 1]), dtype=np.float64)
    q = q / np.linalg.norm(q)
    s = np.array(node.get("scale", [1, 1, 1]), dtype=np.float64)
    m[:3, :3] = quat_to_mat(q) @ np.diag(s)
    m[:3, 3] = t
    return m


def walk_nodes(doc):
    """(node_index, node, world) for every node of the default scene, depth-first in file order (scene.rs)."""
    scene = doc["scenes"][doc.get("scene", 0)]
    stack = [(i, np.eye(4)) for i in scene["nodes"]][::-1]
    while stack:
        i, parent = stack.pop()
        node = doc["nodes"][i]
        world = parent @ node_local(node)
        yield i, node, world
        stack.extend([(c, world) for c in node.get("children", [])][::-1])


def describe(path, camera_name=None):
    """Flatten a glTF into world-space triangles grouped by material, lights, environment and camera."""
    doc, buffers = load_gltf(path)
    materials = []
    for k, m in enumerate(doc.get("materials", [])):
        pbr = m.get("pbrMetallicRoughness", {})
        assert "baseColorTexture" not in pbr, \
            f"material {m.get('name', k)} has a base colour texture (use the *-notex.glb scene)"
        ext = m.get("extensions", {})
        strength = ext.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
        ef = np.array(m.get("emissiveFactor", [0, 0, 0]), dtype=np.float64)
        materials.append(dict(
            name=m.get("name", f"material{k}"),
            base=[float(c) for c in pbr.get("baseColorFactor", [1, 1, 1, 1])[:3]],
            metallic=min(max(float(pbr.get("metallicFactor", 1.0)), 0.0), 1.0),
            roughness=min(max(float(pbr.get("roughnessFactor", 1.0)), 0.0), 1.0),
            ior=float(ext.get("KHR_materials_ior", {}).get("ior", 1.5)),
            emission=(ef * float(strength)).tolist()))
    default_material = len(materials)
    # glTF's default material (no material index): irrcache's Material::default
    materials.append(dict(name="default", base=[0.8, 0.8, 0.8], metallic=0.0, roughness=1.0, ior=1.5,
                          emission=[0.0, 0.0, 0.0]))
    groups = {}   # material index -> lists of (positions (m,3,3), normals (m,3,3))
    dropped = dict(degenerate=0, non_finite=0)
    cameras, suns, points, ignored = [], [], [], []
    lights_ext = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    for _, node, world in walk_nodes(doc):
        if "mesh" in node:
            l3 = world[:3, :3]
            nmat = np.linalg.inv(l3).T
            flip = np.linalg.det(l3) < 0
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                assert prim.get("mode", 4) == 4, "only triangle lists are supported"
                pos = read_accessor(doc, buffers, prim["attributes"]["POSITION"])
                pos = pos @ l3.T + world[:3, 3]
                nrm = None
                if "NORMAL" in prim["attributes"]:
                    nrm = read_accessor(doc, buffers, prim["attributes"]["NORMAL"]) @ nmat.T
                if "indices" in prim:
                    idx = read_accessor(doc, buffers, prim["indices"]).astype(np.int64).reshape(-1, 3)
                else:
                    idx = np.arange(len(pos) // 3 * 3).reshape(-1, 3)
                if flip:
                    idx = idx[:, [0, 2, 1]]
                p = pos[idx]                                  # (m, 3, 3)
                finite = np.isfinite(p).all(axis=(1, 2))
                e1, e2, e3 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 2] - p[:, 1]
                ng = np.cross(e1, e2)
                scale = np.maximum(np.maximum((e1 * e1).sum(1), (e2 * e2).sum(1)), (e3 * e3).sum(1))
                with np.errstate(invalid="ignore", over="ignore"):
                    good = ((ng * ng).sum(1) > 1e-12 * scale * scale) & (scale != 0)
                dropped["non_finite"] += int((~finite).sum())
                dropped["degenerate"] += int((finite & ~good).sum())
                keep = finite & good
                p, ng, idx = p[keep], ng[keep], idx[keep]
                ngn = ng / np.linalg.norm(ng, axis=1, keepdims=True)
                n = np.repeat(ngn[:, None, :], 3, axis=1)
                if nrm is not None:
                    nv = nrm[idx]                              # (m, 3, 3)
                    ln = np.linalg.norm(nv, axis=2, keepdims=True)
                    with np.errstate(invalid="ignore", divide="ignore"):
                        nv = np.where(ln > 0, nv / ln, 0.0)
                    ok = np.isfinite(nv).all(axis=2) & ((nv * nv).sum(axis=2) > 0.5)
                    n = np.where(ok[:, :, None], nv, n)
                mat = prim.get("material", default_material)
                groups.setdefault(mat, []).append((p, n))
        if "camera" in node:
            cam = doc["cameras"][node["camera"]]
            if cam.get("type") == "perspective":
                l3 = world[:3, :3]
                r = l3 / np.linalg.norm(l3, axis=0)
                persp = cam["perspective"]
                cameras.append(dict(
                    name=node.get("name") or cam.get("name") or "camera", origin=world[:3, 3].copy(),
                    right=r @ np.array([1.0, 0, 0]), up=r @ np.array([0, 1.0, 0]),
                    forward=r @ np.array([0, 0, -1.0]), yfov=float(persp["yfov"]),
                    aspect=persp.get("aspectRatio")))
        li = node.get("extensions", {}).get("KHR_lights_punctual", {}).get("light")
        if li is not None:
            light = lights_ext[li]
            c = np.array(light.get("color", [1, 1, 1]), dtype=np.float64) * float(light.get("intensity", 1.0))
            if light["type"] == "directional":
                d = world[:3, :3] @ np.array([0, 0, -1.0])
                suns.append(dict(direction=(d / np.linalg.norm(d)).tolist(), irradiance=c.tolist()))
            elif light["type"] == "point":
                points.append(dict(position=world[:3, 3].tolist(), intensity=c.tolist()))
            else:
                ignored.append(f"{light['type']} light {light.get('name')} (not modelled by irrcache)")
    env = [0.0, 0.0, 0.0]
    extras = doc["scenes"][doc.get("scene", 0)].get("extras", {})
    r_env = extras.get("environment", {}).get("radiance") if isinstance(extras, dict) else None
    if isinstance(r_env, list) and len(r_env) == 3:
        env = [float(v) for v in r_env]
    meshes = []
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for mat, parts in sorted(groups.items()):
        p = np.concatenate([a for a, _ in parts])
        n = np.concatenate([b for _, b in parts])
        if len(p) == 0:
            continue
        lo, hi = np.minimum(lo, p.reshape(-1, 3).min(0)), np.maximum(hi, p.reshape(-1, 3).max(0))
        area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
        meshes.append(dict(material=mat, positions=p, normals=n, triangles=len(p), area=float(area)))
    assert meshes, "no triangles"
    if camera_name is None:
        assert cameras, "no perspective camera (irrcache would frame the bounds; not reproduced here)"
        camera = cameras[0]
    else:
        found = [c for c in cameras if c["name"] == camera_name]
        assert found, f"no camera {camera_name!r} (cameras: {[c['name'] for c in cameras]})"
        camera = found[0]
    return dict(path=path, materials=materials, meshes=meshes, suns=suns, points=points,
                environment=env, camera=camera, cameras=[c["name"] for c in cameras],
                bounds=(lo, hi), dropped=dropped, ignored=ignored,
                triangles=int(sum(m["triangles"] for m in meshes)))


def height_for(camera, width):
    a = camera["aspect"]
    return width if a is None else max(1, int(math.floor(width / a + 0.5)))


def light_weights(desc):
    """irrcache's light-selection power per emitter (lights.rs), in the order build_scene adds them."""
    lo, hi = desc["bounds"]
    r = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    w = []
    for m in desc["meshes"]:
        e = desc["materials"][m["material"]]["emission"]
        if max(e) > 0:
            w.append(math.pi * m["area"] * max(luminance(e), 1e-6))
    w += [math.pi * r * r * max(luminance(s["irradiance"]), 1e-6) for s in desc["suns"]]
    w += [4 * math.pi * max(luminance(p["intensity"]), 1e-6) for p in desc["points"]]
    if max(desc["environment"]) > 0:
        w.append(4 * math.pi ** 2 * r * r * max(luminance(desc["environment"]), 1e-6))
    return w


def bsdf_dict(mat, glossy="diffuse"):
    """(Mitsuba BSDF dict, None or a note of what was approximated) for one material.

    irrcache's non-Lambertian dielectric (bsdf.rs: Lambert x (1 - Schlick F(v.h)) + GGX x F, F0 from the
    ior) has no Mitsuba twin.  glossy="diffuse" (default) renders it as a Lambertian with its base colour:
    at roughness 0.6 (Sponza's sp_00_svod, the only such material in the benchmark scenes) that matches
    irrcache's image mean to 0.01 %; glossy="roughplastic" keeps a GGX lobe but loses energy to
    roughplastic's internal-reflection model (Sponza 3.5 % darker than irrcache)."""
    base = {"type": "rgb", "value": mat["base"]}
    if mat["metallic"] == 0.0 and mat["roughness"] >= 1.0:
        return {"type": "twosided", "material": {"type": "diffuse", "reflectance": base}}, None
    what = f"{mat['name']} (metallic {mat['metallic']}, roughness {mat['roughness']}; irrcache: GGX mixture)"
    if mat["metallic"] >= 1.0:
        inner = {"type": "roughconductor", "distribution": "ggx", "material": "none",
                 "alpha": max(mat["roughness"] ** 2, 1e-3), "specular_reflectance": base}
        return {"type": "twosided", "material": inner}, what + " -> roughconductor(ggx)"
    if glossy == "roughplastic":
        inner = {"type": "roughplastic", "distribution": "ggx", "int_ior": mat["ior"], "ext_ior": 1.0,
                 "alpha": max(mat["roughness"] ** 2, 1e-3), "diffuse_reflectance": base,
                 "nonlinear": False}
        note = f" -> roughplastic(ggx, alpha {max(mat['roughness'] ** 2, 1e-3):.3f}, int_ior {mat['ior']})"
    else:
        inner, note = {"type": "diffuse", "reflectance": base}, " -> diffuse(baseColor)"
    if 0.0 < mat["metallic"] < 1.0:
        note += " (its metallic part ignored)"
    return {"type": "twosided", "material": inner}, what + note


def build_scene(mi, desc, width, height, max_depth, rr_depth, spp=1, samples_per_pass=None,
                light_weights_on=True, glossy="diffuse", robust=False):
    """The Mitsuba scene (mi.Scene) and a dict of what was approximated. `robust`: Embree's robust
    (watertight) triangle tests, as irrcache always builds its Embree scene (RTC_SCENE_FLAG_ROBUST);
    Mitsuba's default is off."""
    cam = desc["camera"]
    integrator = {"type": "path", "max_depth": max_depth, "rr_depth": rr_depth, "hide_emitters": False}
    if samples_per_pass:
        integrator["samples_per_pass"] = samples_per_pass
    o, f, u = cam["origin"], cam["forward"], cam["up"]
    lo, hi = desc["bounds"]
    ext = float(np.linalg.norm(hi - lo))
    scene = {"type": "scene", "embree_use_robust_intersections": bool(robust), "integrator": integrator, "sensor": {
        "type": "perspective", "fov_axis": "y", "fov": math.degrees(cam["yfov"]),
        "near_clip": 1e-4 * max(ext, 1e-3), "far_clip": 10.0 * max(ext, 1.0) + float(np.linalg.norm(o)),
        "to_world": mi.ScalarTransform4f().look_at(origin=o.tolist(), target=(o + f).tolist(), up=u.tolist()),
        "sampler": {"type": "independent", "sample_count": spp},
        "film": {"type": "hdrfilm", "width": width, "height": height, "pixel_format": "rgb",
                 "component_format": "float32", "rfilter": {"type": "box"}}}}
    weights = light_weights(desc) if light_weights_on else None
    wi = 0

    def weighted(d):
        nonlocal wi
        if weights is not None:
            d["sampling_weight"] = float(weights[wi])
        wi += 1
        return d

    approximations = []
    for k, m in enumerate(desc["meshes"]):
        mat = desc["materials"][m["material"]]
        bsdf, approx = bsdf_dict(mat, glossy)
        if approx:
            approximations.append(approx)
        props = mi.Properties()
        props["bsdf"] = mi.load_dict(bsdf)
        emissive = max(mat["emission"]) > 0
        if emissive:
            props["emitter"] = mi.load_dict(weighted({"type": "area", "radiance": {
                "type": "rgb", "value": mat["emission"]}}))
            # the emitting side must be the CCW side for both renderers
            fn = np.cross(m["positions"][:, 1] - m["positions"][:, 0], m["positions"][:, 2] - m["positions"][:, 0])
            fn /= np.linalg.norm(fn, axis=1, keepdims=True)
            d = np.einsum("ij,ikj->ik", fn, m["normals"])
            assert (d > 0.999).all(), f"emissive mesh {mat['name']}: NORMAL disagrees with the CCW face normal"
        nt = m["triangles"]
        mesh = mi.Mesh(f"m{k:03d}_{mat['name']}", 3 * nt, nt, props, has_vertex_normals=not emissive)
        params = mi.traverse(mesh)
        params["vertex_positions"] = type(params["vertex_positions"])(m["positions"].astype(np.float32).ravel())
        params["faces"] = type(params["faces"])(np.arange(3 * nt, dtype=np.uint32))
        if not emissive:
            params["vertex_normals"] = type(params["vertex_normals"])(m["normals"].astype(np.float32).ravel())
        params.update()
        scene[f"mesh_{k:03d}"] = mesh
    for k, s in enumerate(desc["suns"]):
        scene[f"sun_{k}"] = weighted({"type": "directional", "direction": s["direction"],
                                      "irradiance": {"type": "rgb", "value": s["irradiance"]}})
    for k, p in enumerate(desc["points"]):
        scene[f"point_{k}"] = weighted({"type": "point", "position": p["position"],
                                        "intensity": {"type": "rgb", "value": p["intensity"]}})
    if max(desc["environment"]) > 0:
        scene["environment"] = weighted({"type": "constant", "radiance": {
            "type": "rgb", "value": desc["environment"]}})
    assert wi >= 1, "the scene has no lights"
    return mi.load_dict(scene), dict(approximations=approximations, light_weights=weights)


def check_camera(mi, scene, camera, width, height):
    """Mitsuba's primary rays must equal irrcache's pinhole mapping (Camera::direction); max |d| error."""
    sensor = scene.sensors()[0]
    t = math.tan(camera["yfov"] / 2)
    aspect = width / height
    rng = np.random.default_rng(1)
    pts = [(0, 0, 0.0, 0.0), (width - 1, height - 1, 0.999, 0.999), (0, height - 1, 0.5, 0.5),
           (width - 1, 0, 0.25, 0.75), (width // 2, height // 2, 0.0, 0.0)]
    pts += [(int(rng.integers(width)), int(rng.integers(height)), *rng.random(2)) for _ in range(20)]
    worst = 0.0
    for x, y, uu, vv in pts:
        sx = (2 * (x + uu) / width - 1) * t * aspect
        sy = (1 - 2 * (y + vv) / height) * t
        d = camera["right"] * sx + camera["up"] * sy + camera["forward"]
        d /= np.linalg.norm(d)
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(float((x + uu) / width), float((y + vv) / height)),
                                   mi.Point2f(0.5, 0.5))
        md = np.array(ray.d, dtype=np.float64).reshape(-1)[:3]
        mo = np.array(ray.o, dtype=np.float64).reshape(-1)[:3]
        worst = max(worst, float(np.abs(md - d).max()))
        off = mo - camera["origin"]
        assert np.linalg.norm(np.cross(off, d)) < 1e-4 * max(1.0, np.linalg.norm(off)), \
            "ray does not pass through the eye"
    assert worst < 1e-5, f"camera mismatch: max |d_mitsuba - d_irrcache| = {worst}"
    return worst
