//! The scene model and its glTF 2.0 loader, modelled no further than the benchmark scenes need.
//!
//! Everything is flattened into world space at load time (node transforms, instancing), as flat arrays indexed
//! by u32, so the same arrays feed Embree, obvhs and (later) GPU buffers. Conventions (shared/scenes/README.md):
//! - emission = emissiveFactor × KHR_materials_emissive_strength [W/(sr m²)], front face only (the side of the
//!   geometric normal of a counter-clockwise triangle);
//! - KHR_lights_punctual `directional`: intensity × color = irradiance [W/m²] on a surface facing it, travelling
//!   along the node's −Z; `point`: intensity [cd] read as W/sr;
//! - `scenes[0].extras.environment.radiance` = [r,g,b] constant radiance of every escaping ray.
//! Bad input never panics: a missing file, a broken glTF, an undecodable texture is a [`SceneError`] naming it;
//! non-finite or degenerate triangles are dropped and counted in [`LoadStats`].
use glam::{Mat3, Mat4, Quat, Vec2, Vec3};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("scene file not found: {0}")]
    NotFound(PathBuf),
    #[error("cannot read glTF {path}: {msg}")]
    Gltf { path: String, msg: String },
    #[error("glTF {path}: buffer {index} cannot be loaded: {msg}")]
    Buffer { path: String, index: usize, msg: String },
    #[error("glTF {path}: texture image {index} ({name}) does not decode: {msg}")]
    Texture { path: String, index: usize, name: String, msg: String },
    #[error("glTF {path}: mesh {mesh} primitive {prim}: {msg}")]
    Mesh { path: String, mesh: usize, prim: usize, msg: String },
    #[error("glTF {path}: no camera named {name:?} (cameras: {available})")]
    NoSuchCamera { path: String, name: String, available: String },
    #[error("glTF {path}: the scene has no triangles left to render ({dropped} dropped as degenerate or non-finite)")]
    Empty { path: String, dropped: usize },
}

/// Surface model of one material (glTF metallic-roughness, reduced to what the scenes use).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    pub base_color: Vec3,
    /// index into `Scene::textures`, multiplied with `base_color`
    pub base_color_texture: Option<u32>,
    pub metallic: f32,
    pub roughness: f32,
    /// KHR_materials_ior (default 1.5): dielectric F0 = ((ior−1)/(ior+1))²
    pub ior: f32,
    /// emitted radiance (front face only)
    pub emission: Vec3,
}

impl Material {
    /// metallic 0 and roughness 1 is pure Lambertian (no 4 % specular lobe).
    pub fn is_lambertian(&self) -> bool {
        self.metallic == 0.0 && self.roughness >= 1.0
    }
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

impl Default for Material {
    fn default() -> Self {
        Material { base_color: Vec3::splat(0.8), base_color_texture: None, metallic: 0.0, roughness: 1.0, ior: 1.5, emission: Vec3::ZERO }
    }
}

/// A decoded texture, linear RGB (sRGB decoded), sampled bilinearly with repeat wrap (the samplers of the scenes).
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Vec3>,
}

impl Texture {
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        let (w, h) = (self.width as i64, self.height as i64);
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let fetch = |ix: i64, iy: i64| {
            let ix = ix.rem_euclid(w) as usize;
            let iy = iy.rem_euclid(h) as usize;
            self.texels[iy * w as usize + ix]
        };
        let (ix, iy) = (x0 as i64, y0 as i64);
        let a = fetch(ix, iy).lerp(fetch(ix + 1, iy), fx);
        let b = fetch(ix, iy + 1).lerp(fetch(ix + 1, iy + 1), fx);
        a.lerp(b, fy)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// unit direction the light travels in (node −Z)
    pub direction: Vec3,
    /// irradiance on a surface facing the light [W/m²]
    pub irradiance: Vec3,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    /// radiant intensity [W/sr]
    pub intensity: Vec3,
}

/// A pinhole camera in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    pub position: Vec3,
    /// unit vectors: image right, image up, forward (the camera's local +X, +Y, −Z)
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
    pub yfov: f32,
    /// the glTF's aspect ratio, if it states one (used to derive a default height)
    pub aspect: Option<f32>,
}

impl Camera {
    /// Direction through image position (px, py) in pixels (y down) of a w×h image; the same mapping is used
    /// by every renderer we compare with (see scripts/mitsuba_reference.py).
    #[inline]
    pub fn direction(&self, px: f32, py: f32, w: u32, h: u32) -> Vec3 {
        let t = (0.5 * self.yfov).tan();
        let sx = (2.0 * px / w as f32 - 1.0) * t * (w as f32 / h as f32);
        let sy = (1.0 - 2.0 * py / h as f32) * t;
        (self.right * sx + self.up * sy + self.forward).normalize()
    }

    /// Image height for `width` from the glTF's aspect ratio (square when it states none).
    pub fn height_for(&self, width: u32) -> u32 {
        self.aspect.map_or(width, |a| ((width as f32 / a).round() as u32).max(1))
    }

    /// A camera framing a bounding box, looking along −Z (used when the glTF has none).
    pub fn framing(lo: Vec3, hi: Vec3) -> Camera {
        let c = 0.5 * (lo + hi);
        let r = 0.5 * (hi - lo).length().max(1e-3);
        let yfov = 45f32.to_radians();
        let dist = r / (0.5 * yfov).sin();
        Camera { name: "framing".into(), position: c + Vec3::Z * dist, right: Vec3::X, up: Vec3::Y, forward: -Vec3::Z, yfov, aspect: None }
    }
}

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LoadStats {
    pub triangles: usize,
    pub dropped_degenerate: usize,
    pub dropped_non_finite: usize,
    pub emissive_triangles: usize,
    pub warnings: Vec<String>,
}

/// A triangle scene in world space.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub positions: Vec<Vec3>,
    /// per-vertex shading normals (flat when the glTF has none)
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    /// vertex indices, counter-clockwise seen from the front
    pub triangles: Vec<[u32; 3]>,
    pub tri_material: Vec<u32>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub suns: Vec<DirectionalLight>,
    pub points: Vec<PointLight>,
    pub environment: Vec3,
    pub cameras: Vec<Camera>,
    pub stats: LoadStats,
    /// per-triangle packed shading data (derived from the arrays above at load)
    pub shading: Vec<crate::surface::TriShading>,
    /// FNV-1a over the geometry, materials and lights: caches built for a scene are refused for another
    pub hash: u64,
}

/// The Cornell box fixture, built into the binary (`irrcache render` with no scene).
pub const CORNELL_BOX_GLB: &[u8] = include_bytes!("../../fixtures/cornell-box/cornell-box.glb");

impl Scene {
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        if !path.exists() {
            return Err(SceneError::NotFound(path.to_path_buf()));
        }
        let pstr = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| SceneError::Gltf { path: pstr.clone(), msg: e.to_string() })?;
        let base = path.parent().map(Path::to_path_buf);
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Self::from_slice(&bytes, base.as_deref(), &pstr, &name)
    }

    pub fn cornell_box() -> Scene {
        Self::from_slice(CORNELL_BOX_GLB, None, "<built-in cornell-box.glb>", "cornell-box").expect("built-in Cornell box loads")
    }

    /// Load from glTF/GLB bytes; `base` resolves relative URIs (None: only embedded data).
    pub fn from_slice(bytes: &[u8], base: Option<&Path>, label: &str, name: &str) -> Result<Scene, SceneError> {
        let gerr = |msg: String| SceneError::Gltf { path: label.to_string(), msg };
        let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| gerr(e.to_string()))?;
        let doc = gltf.document;
        let mut blob = gltf.blob;
        // buffers
        let mut buffers: Vec<Vec<u8>> = Vec::new();
        for b in doc.buffers() {
            let data = match b.source() {
                gltf::buffer::Source::Bin => blob.take().ok_or_else(|| SceneError::Buffer { path: label.into(), index: b.index(), msg: "GLB has no BIN chunk".into() })?,
                gltf::buffer::Source::Uri(uri) => read_uri(uri, base).map_err(|msg| SceneError::Buffer { path: label.into(), index: b.index(), msg })?,
            };
            if data.len() < b.length() {
                return Err(SceneError::Buffer { path: label.into(), index: b.index(), msg: format!("{} bytes, the glTF says {}", data.len(), b.length()) });
            }
            buffers.push(data);
        }
        // textures (only those used as base colour), decoded as sRGB
        let mut image_to_texture: Vec<Option<u32>> = vec![None; doc.images().len()];
        let mut textures = Vec::new();
        let mut materials = Vec::new();
        for m in doc.materials() {
            let pbr = m.pbr_metallic_roughness();
            let bc = pbr.base_color_factor();
            let mut tex = None;
            if let Some(info) = pbr.base_color_texture() {
                let img = info.texture().source();
                let idx = img.index();
                if image_to_texture[idx].is_none() {
                    let t = decode_image(&img, &buffers, base).map_err(|msg| SceneError::Texture {
                        path: label.into(),
                        index: idx,
                        name: img.name().map(str::to_string).or_else(|| match img.source() {
                            gltf::image::Source::Uri { uri, .. } => Some(uri.to_string()),
                            _ => None,
                        }).unwrap_or_else(|| "embedded".into()),
                        msg,
                    })?;
                    image_to_texture[idx] = Some(textures.len() as u32);
                    textures.push(t);
                }
                tex = image_to_texture[idx];
            }
            let strength = m.emissive_strength().unwrap_or(1.0);
            let e = Vec3::from(m.emissive_factor()) * strength;
            materials.push(Material {
                base_color: Vec3::new(bc[0], bc[1], bc[2]),
                base_color_texture: tex,
                metallic: pbr.metallic_factor().clamp(0.0, 1.0),
                roughness: pbr.roughness_factor().clamp(0.0, 1.0),
                ior: m.ior().unwrap_or(1.5),
                emission: if e.is_finite() { e.max(Vec3::ZERO) } else { Vec3::ZERO },
            });
        }
        let default_material = materials.len() as u32;
        materials.push(Material::default());

        let mut s = Scene {
            name: name.to_string(),
            positions: vec![],
            normals: vec![],
            uvs: vec![],
            triangles: vec![],
            tri_material: vec![],
            materials,
            textures,
            suns: vec![],
            points: vec![],
            environment: Vec3::ZERO,
            cameras: vec![],
            stats: LoadStats::default(),
            shading: vec![],
            hash: 0,
        };
        let scene = doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| gerr("the glTF has no scene".into()))?;
        if let Some(env) = scene.extras().as_ref().and_then(|raw| serde_json::from_str::<serde_json::Value>(raw.get()).ok()) {
            if let Some(r) = env.pointer("/environment/radiance").and_then(|v| v.as_array()) {
                let v: Vec<f32> = r.iter().filter_map(|x| x.as_f64()).map(|x| x as f32).collect();
                if v.len() == 3 && v.iter().all(|x| x.is_finite() && *x >= 0.0) {
                    s.environment = Vec3::new(v[0], v[1], v[2]);
                } else {
                    s.stats.warnings.push("scenes[0].extras.environment.radiance is not 3 finite non-negative numbers; ignored".into());
                }
            }
        }
        // depth-first in file order (reverse push), so "the first camera node" is the first in the file
        let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
        stack.reverse();
        while let Some((node, parent)) = stack.pop() {
            let local = match node.transform() {
                gltf::scene::Transform::Matrix { matrix } => Mat4::from_cols_array_2d(&matrix),
                gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
                    Mat4::from_scale_rotation_translation(Vec3::from(scale), Quat::from_array(rotation), Vec3::from(translation))
                }
            };
            let world = parent * local;
            let first = stack.len();
            stack.extend(node.children().map(|c| (c, world)));
            stack[first..].reverse();
            if let Some(mesh) = node.mesh() {
                s.add_mesh(&mesh, world, &buffers, default_material, label)?;
            }
            if let Some(cam) = node.camera() {
                if let gltf::camera::Projection::Perspective(p) = cam.projection() {
                    let (_, rot, pos) = world.to_scale_rotation_translation();
                    let name = node.name().or(cam.name()).unwrap_or("camera").to_string();
                    s.cameras.push(Camera {
                        name,
                        position: pos,
                        right: (rot * Vec3::X).normalize(),
                        up: (rot * Vec3::Y).normalize(),
                        forward: (rot * -Vec3::Z).normalize(),
                        yfov: p.yfov(),
                        aspect: p.aspect_ratio(),
                    });
                } else {
                    s.stats.warnings.push(format!("camera {:?} is orthographic; ignored", cam.name()));
                }
            }
            if let Some(light) = node.light() {
                let c = Vec3::from(light.color()) * light.intensity();
                match light.kind() {
                    gltf::khr_lights_punctual::Kind::Directional => {
                        let d = world.transform_vector3(-Vec3::Z).normalize();
                        s.suns.push(DirectionalLight { direction: d, irradiance: c });
                    }
                    gltf::khr_lights_punctual::Kind::Point => {
                        s.points.push(PointLight { position: world.transform_point3(Vec3::ZERO), intensity: c });
                    }
                    gltf::khr_lights_punctual::Kind::Spot { .. } => s.stats.warnings.push("spot lights are not modelled; ignored".into()),
                }
            }
        }
        s.stats.triangles = s.triangles.len();
        s.stats.emissive_triangles = s.tri_material.iter().filter(|&&m| s.materials[m as usize].is_emissive()).count();
        if s.triangles.is_empty() {
            return Err(SceneError::Empty { path: label.into(), dropped: s.stats.dropped_degenerate + s.stats.dropped_non_finite });
        }
        if s.stats.dropped_degenerate > 0 {
            s.stats.warnings.push(format!("{} degenerate triangles dropped", s.stats.dropped_degenerate));
        }
        if s.stats.dropped_non_finite > 0 {
            s.stats.warnings.push(format!("{} triangles with NaN or infinite vertices dropped", s.stats.dropped_non_finite));
        }
        if s.stats.emissive_triangles == 0 && s.suns.is_empty() && s.points.is_empty() && s.environment == Vec3::ZERO {
            s.stats.warnings.push("the scene has no lights: the image will be black".into());
        }
        s.shading = crate::surface::TriShading::build(&s);
        s.hash = s.compute_hash();
        Ok(s)
    }

    fn add_mesh(&mut self, mesh: &gltf::Mesh, world: Mat4, buffers: &[Vec<u8>], default_material: u32, label: &str) -> Result<(), SceneError> {
        let nmat = Mat3::from_mat4(world).inverse().transpose();
        let flip = Mat3::from_mat4(world).determinant() < 0.0; // mirrored instance: keep the front face CCW
        for prim in mesh.primitives() {
            let merr = |msg: String| SceneError::Mesh { path: label.into(), mesh: mesh.index(), prim: prim.index(), msg };
            if prim.mode() != gltf::mesh::Mode::Triangles {
                self.stats.warnings.push(format!("mesh {} primitive {}: mode {:?} is not triangles; skipped", mesh.index(), prim.index(), prim.mode()));
                continue;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|v| v.as_slice()));
            let pos: Vec<Vec3> = reader.read_positions().ok_or_else(|| merr("no POSITION attribute".into()))?.map(|p| world.transform_point3(Vec3::from(p))).collect();
            let nrm: Option<Vec<Vec3>> = reader.read_normals().map(|it| it.map(|n| (nmat * Vec3::from(n)).normalize_or_zero()).collect());
            let uv: Option<Vec<Vec2>> = reader.read_tex_coords(0).map(|t| t.into_f32().map(Vec2::from).collect());
            let idx: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..pos.len() as u32).collect(),
            };
            if idx.len() % 3 != 0 {
                return Err(merr(format!("{} indices is not a multiple of 3", idx.len())));
            }
            if let Some(&bad) = idx.iter().find(|&&i| i as usize >= pos.len()) {
                return Err(merr(format!("index {bad} out of range ({} vertices)", pos.len())));
            }
            let mat = prim.material().index().map(|i| i as u32).unwrap_or(default_material);
            for t in idx.chunks_exact(3) {
                let (a, b, c) = if flip { (t[0], t[2], t[1]) } else { (t[0], t[1], t[2]) };
                let (p0, p1, p2) = (pos[a as usize], pos[b as usize], pos[c as usize]);
                if !(p0.is_finite() && p1.is_finite() && p2.is_finite()) {
                    self.stats.dropped_non_finite += 1;
                    continue;
                }
                let ng = (p1 - p0).cross(p2 - p0);
                // relative threshold: area tiny against the edge lengths (zero area, collinear, repeated vertices)
                let scale = (p1 - p0).length_squared().max((p2 - p0).length_squared()).max((p2 - p1).length_squared());
                if !(ng.length_squared() > 1e-12 * scale * scale) || scale == 0.0 {
                    self.stats.dropped_degenerate += 1;
                    continue;
                }
                let ngn = ng.normalize();
                let base = self.positions.len() as u32;
                for (k, &vi) in [a, b, c].iter().enumerate() {
                    self.positions.push([p0, p1, p2][k]);
                    let n = nrm.as_ref().map(|n| n[vi as usize]).filter(|n| n.is_finite() && n.length_squared() > 0.5).unwrap_or(ngn);
                    self.normals.push(n);
                    self.uvs.push(uv.as_ref().map(|u| u[vi as usize]).filter(|u| u.is_finite()).unwrap_or(Vec2::ZERO));
                }
                self.triangles.push([base, base + 1, base + 2]);
                self.tri_material.push(mat);
            }
        }
        Ok(())
    }

    pub fn camera(&self, name: Option<&str>) -> Result<Camera, SceneError> {
        match name {
            Some(n) => self.cameras.iter().find(|c| c.name == n).cloned().ok_or_else(|| SceneError::NoSuchCamera {
                path: self.name.clone(),
                name: n.to_string(),
                available: self.cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", "),
            }),
            None => Ok(self.cameras.first().cloned().unwrap_or_else(|| {
                let (lo, hi) = self.bounds();
                Camera::framing(lo, hi)
            })),
        }
    }

    pub fn bounds(&self) -> (Vec3, Vec3) {
        self.positions.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
    }

    #[inline]
    pub fn tri_vertices(&self, prim: u32) -> [Vec3; 3] {
        let t = self.triangles[prim as usize];
        [self.positions[t[0] as usize], self.positions[t[1] as usize], self.positions[t[2] as usize]]
    }

    /// Base colour at a surface point (factor × texture).
    #[inline]
    pub fn albedo(&self, mat: &Material, uv: Vec2) -> Vec3 {
        match mat.base_color_texture {
            Some(t) => mat.base_color * self.textures[t as usize].sample(uv),
            None => mat.base_color,
        }
    }

    fn compute_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h ^= b as u64;
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        eat(bytemuck::cast_slice(&self.positions.iter().map(|p| p.to_array()).collect::<Vec<_>>()));
        eat(bytemuck::cast_slice(&self.triangles));
        eat(bytemuck::cast_slice(&self.tri_material));
        for m in &self.materials {
            eat(bytemuck::cast_slice(&[m.base_color.x, m.base_color.y, m.base_color.z, m.metallic, m.roughness, m.ior, m.emission.x, m.emission.y, m.emission.z]));
        }
        for l in &self.suns {
            eat(bytemuck::cast_slice(&[l.direction.to_array(), l.irradiance.to_array()]));
        }
        for l in &self.points {
            eat(bytemuck::cast_slice(&[l.position.to_array(), l.intensity.to_array()]));
        }
        eat(bytemuck::cast_slice(&self.environment.to_array()));
        h
    }
}

fn read_uri(uri: &str, base: Option<&Path>) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let comma = rest.find(',').ok_or("malformed data URI")?;
        let (meta, data) = (&rest[..comma], &rest[comma + 1..]);
        if !meta.ends_with(";base64") {
            return Err("only base64 data URIs are supported".into());
        }
        return base64_decode(data).ok_or_else(|| "invalid base64 in data URI".into());
    }
    let base = base.ok_or("external URI in a scene that has no directory")?;
    let decoded = percent_decode(uri);
    let p = base.join(&decoded);
    std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let Ok(v) = u8::from_str_radix(&s[i + 1..i + 3], 16) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let bytes: Vec<u8> = s.bytes().filter(|c| !c.is_ascii_whitespace() && *c != b'=').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let mut acc = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            acc |= val(c)? << (18 - 6 * i);
        }
        let n = chunk.len();
        if n < 2 {
            return None;
        }
        out.push((acc >> 16) as u8);
        if n > 2 {
            out.push((acc >> 8) as u8);
        }
        if n > 3 {
            out.push(acc as u8);
        }
    }
    Some(out)
}

fn decode_image(img: &gltf::Image, buffers: &[Vec<u8>], base: Option<&Path>) -> Result<Texture, String> {
    let bytes = match img.source() {
        gltf::image::Source::Uri { uri, .. } => read_uri(uri, base)?,
        gltf::image::Source::View { view, .. } => {
            let buf = buffers.get(view.buffer().index()).ok_or("buffer view out of range")?;
            buf.get(view.offset()..view.offset() + view.length()).ok_or("buffer view out of range")?.to_vec()
        }
    };
    let dynimg = image::load_from_memory(&bytes).map_err(|e| e.to_string())?;
    let rgb = dynimg.to_rgb8();
    let lut: Vec<f32> = (0..256).map(|i| srgb_to_linear(i as f32 / 255.0)).collect();
    Ok(Texture {
        width: rgb.width(),
        height: rgb.height(),
        texels: rgb.pixels().map(|p| Vec3::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize])).collect(),
    })
}

pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}
