//! The scene model and its glTF 2.0 loader (`scene/loader.rs`; URIs in `scene/uri.rs`). What a file uses and the
//! renderer does not model is named, one warning per feature ([`features::unmodelled`]).
//!
//! Everything is flattened into world space at load time (node transforms, instancing), as flat arrays indexed
//! by u32, so the same arrays feed Embree, obvhs and (later) GPU buffers. Conventions (shared/scenes/README.md):
//! - emission = emissiveFactor × KHR_materials_emissive_strength [W/(sr m²)], front face only (the side of the
//!   geometric normal of a counter-clockwise triangle);
//! - KHR_lights_punctual `directional`: intensity × color = irradiance [W/m²] on a surface facing it, travelling
//!   along the node's −Z; `point`: intensity [cd] read as W/sr; `spot`: a point light shining along the node's −Z,
//!   its intensity × the spec's cone falloff ([`SpotCone`]);
//! - `scenes[0].extras.environment.radiance` = [r,g,b] constant radiance of every escaping ray.
//!
//! Bad input never panics: a missing file, a broken glTF, an undecodable texture is a [`SceneError`] naming it;
//! non-finite or degenerate triangles are dropped and counted in [`LoadStats`]. Hostile input is refused before
//! it costs memory or time ([`LoadLimits`]): the node graph is walked with an on-stack set and a depth limit (a
//! cycle is an error naming the node) and its instancing counted before anything is flattened; every accessor is
//! validated before it is read (type and component type per attribute, count, stride, range within its view;
//! sparse accessors are applied); URIs stay inside the scene's folder and name regular files of bounded size;
//! camera, light and emission values are range-checked (a base colour above 1 is a warning).

pub mod features;
mod loader;
mod uri;
use crate::files::human_bytes;
use crate::ray::{Hit, Ray};
use crate::surface::{SurfaceHit, TriHot, TriShading, NO_COLOR};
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
    #[error("glTF {path}: node {node}: {msg}")]
    Node { path: String, node: String, msg: String },
    #[error("glTF {path}: material {material}: {msg}")]
    Material { path: String, material: String, msg: String },
    #[error("glTF {path}: the scene is too large: {msg}")]
    TooLarge { path: String, msg: String },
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
    /// Has a diffuse lobe (metallic < 1): where the irradiance cache serves indirect light (`Bsdf::has_diffuse`).
    pub fn has_diffuse(&self) -> bool {
        self.metallic < 1.0
    }
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

impl Default for Material {
    fn default() -> Self {
        Material {
            base_color: Vec3::splat(0.8),
            base_color_texture: None,
            metallic: 0.0,
            roughness: 1.0,
            ior: 1.5,
            emission: Vec3::ZERO,
        }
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
        // wrap first (the texture repeats): a huge UV would overflow the texel index
        let wrap = |t: f32| if t.is_finite() { t - t.floor() } else { 0.0 };
        let x = wrap(uv.x) * self.width as f32 - 0.5;
        let y = wrap(uv.y) * self.height as f32 - 0.5;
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

/// A point light, or with a cone a spot light (`KHR_lights_punctual` `spot`: a point light whose intensity falls
/// off with the angle from its axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    /// radiant intensity [W/sr] (a spot's, inside its inner cone)
    pub intensity: Vec3,
    pub spot: Option<SpotCone>,
}

impl PointLight {
    /// The share of `intensity` sent along `wi` (the unit direction from a lit point towards the light): 1 for a
    /// point light, a spot's cone falloff ([`SpotCone::falloff`]) for a spot.
    #[inline]
    pub fn falloff(&self, wi: Vec3) -> f32 {
        match &self.spot {
            None => 1.0,
            Some(c) => c.falloff(-c.direction.dot(wi)),
        }
    }
}

/// A spot light's cone. The falloff is the KHR_lights_punctual README's: t = clamp((cos θ − cos outer) /
/// (cos inner − cos outer), 0, 1), intensity × t², the divisor at least 0.001 as in its sample code (so a cone
/// with inner = outer, as Blender writes a spot without blend, has a hard edge and no division by zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotCone {
    /// unit axis the light shines along (the node's −Z)
    pub direction: Vec3,
    pub cos_inner: f32,
    pub cos_outer: f32,
    /// 1 / max(0.001, cos inner − cos outer), computed once so that the GPU uses the same number
    pub scale: f32,
}

impl SpotCone {
    /// The cone of `KHR_lights_punctual`'s `innerConeAngle` and `outerConeAngle` (radians) around `direction`;
    /// the spec's ranges (0 ≤ inner ≤ outer, 0 < outer ≤ π/2) are checked, an error names the bad value.
    pub fn new(direction: Vec3, inner: f32, outer: f32) -> Result<SpotCone, String> {
        let half_pi = std::f32::consts::FRAC_PI_2;
        if !(outer.is_finite() && outer > 0.0 && outer <= half_pi + 1e-6) {
            return Err(format!("spot outerConeAngle {outer} is not an angle in (0, π/2] radians"));
        }
        if !(inner.is_finite() && inner >= 0.0) {
            return Err(format!("spot innerConeAngle {inner} is not an angle >= 0 radians"));
        }
        if inner > outer {
            return Err(format!("spot innerConeAngle {inner} is larger than its outerConeAngle {outer}"));
        }
        let (cos_inner, cos_outer) = (inner.cos(), outer.min(half_pi).cos());
        Ok(SpotCone { direction, cos_inner, cos_outer, scale: 1.0 / (cos_inner - cos_outer).max(1e-3) })
    }

    /// The share of the intensity sent at angle θ from the axis, from cos θ: 1 inside the inner cone, 0 outside
    /// the outer one, t² between.
    #[inline]
    pub fn falloff(&self, cos_theta: f32) -> f32 {
        let t = ((cos_theta - self.cos_outer) * self.scale).clamp(0.0, 1.0);
        t * t
    }

    /// ∫ falloff dω over the sphere (light selection by power): 2π (1 − cos inner + (cos inner − cos outer)/3),
    /// the inner cone plus the t² ramp in cos θ.
    pub fn solid_angle(&self) -> f32 {
        2.0 * std::f32::consts::PI * (1.0 - self.cos_inner + (self.cos_inner - self.cos_outer) / 3.0)
    }
}

/// A camera's pixel-to-direction map for one image size ([`Camera::raster`]).
#[derive(Clone, Copy, Debug)]
pub struct Raster {
    right: Vec3,
    up: Vec3,
    forward: Vec3,
    /// tan(yfov / 2)
    t: f32,
    w: f32,
    h: f32,
}

impl Raster {
    #[inline]
    pub fn direction(&self, px: f32, py: f32) -> Vec3 {
        let sx = (2.0 * px / self.w - 1.0) * self.t * (self.w / self.h);
        let sy = (1.0 - 2.0 * py / self.h) * self.t;
        (self.right * sx + self.up * sy + self.forward).normalize()
    }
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
        self.raster(w, h).direction(px, py)
    }

    /// [`Camera::direction`] for many samples of one w×h image: the tangent and aspect taken once (the same
    /// operations, so the same bits).
    #[inline]
    pub fn raster(&self, w: u32, h: u32) -> Raster {
        Raster {
            right: self.right,
            up: self.up,
            forward: self.forward,
            t: (0.5 * self.yfov).tan(),
            w: w as f32,
            h: h as f32,
        }
    }

    /// Image height for `width` from the glTF's aspect ratio (square when it states none); saturating — use
    /// [`Camera::resolution`] where the size is to be allocated.
    pub fn height_for(&self, width: u32) -> u32 {
        self.aspect.map_or(width, |a| ((width as f32 / a).round() as u32).max(1))
    }

    /// The image size for a width and an optional height (else from the aspect ratio, as [`Camera::height_for`]),
    /// both sides checked against [`crate::image::MAX_SIDE`] before anything is allocated.
    pub fn resolution(&self, width: u32, height: Option<u32>) -> Result<(u32, u32), String> {
        let max = crate::image::MAX_SIDE;
        if width == 0 || width > max {
            return Err(format!("image width {width} is not between 1 and {max} pixels"));
        }
        match (height, self.aspect) {
            (Some(h), _) if h == 0 || h > max => Err(format!("image height {h} is not between 1 and {max} pixels")),
            (Some(h), _) => Ok((width, h)),
            (None, Some(a)) => {
                let h = (width as f32 / a).round().max(1.0);
                if h.is_finite() && h <= max as f32 {
                    Ok((width, h as u32))
                } else {
                    Err(format!("image height {h} from width {width} and camera {:?}'s aspect ratio {a} is over {max} pixels; pass --height or a smaller --width", self.name))
                }
            }
            (None, None) => Ok((width, width)),
        }
    }

    /// A camera framing a bounding box, looking along −Z (used when the glTF has none).
    /// A camera at `eye` looking at `target`, `up` giving the image's up (a command line's `--lookat`), keeping
    /// this camera's field of view and aspect ratio; an error names what is wrong (not finite, eye = target, up
    /// along the view).
    pub fn looking_at(&self, eye: Vec3, target: Vec3, up: Vec3) -> Result<Camera, String> {
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return Err("the eye, target and up must be finite".into());
        }
        let f = target - eye;
        if !(f.length() > 1e-6 * eye.length().max(1.0)) {
            return Err("the eye and the target are the same point".into());
        }
        let forward = f.normalize();
        let right = forward.cross(up);
        if !(right.length() > 1e-4 * up.length()) {
            return Err(format!("up {:?} is along the view direction (or zero)", up.to_array()));
        }
        let right = right.normalize();
        Ok(Camera { name: "lookat".into(), position: eye, right, up: right.cross(forward), forward, ..self.clone() })
    }

    pub fn framing(lo: Vec3, hi: Vec3) -> Camera {
        let c = 0.5 * (lo + hi);
        let r = 0.5 * (hi - lo).length().max(1e-3);
        let yfov = 45f32.to_radians();
        let dist = r / (0.5 * yfov).sin();
        Camera {
            name: "framing".into(),
            position: c + Vec3::Z * dist,
            right: Vec3::X,
            up: Vec3::Y,
            forward: -Vec3::Z,
            yfov,
            aspect: None,
        }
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
    /// per-vertex colours (COLOR_0, linear, 1 where a primitive has none); empty when no vertex has one but 1
    pub colors: Vec<Vec3>,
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
    pub shading: Vec<TriShading>,
    /// per-triangle hit data the CPU reads first (`surface::TriHot`, derived at load)
    pub hot: Vec<TriHot>,
    /// the vertex colours of the triangles that have any other than 1, three entries (rgb, 0) per triangle in
    /// `TriShading::color`'s order (derived at load; the GPU's `tri_colors`): a side array, so the 112-byte line
    /// keeps its size and scenes without colours pay nothing
    pub tri_colors: Vec<[f32; 4]>,
    /// FNV-1a over everything a cache depends on (positions, normals, UVs, triangles, materials, textures, lights,
    /// environment): caches built for a scene are refused for another
    pub hash: u64,
}

/// The Cornell box fixture, built into the binary (`irrcache render` with no scene).
pub const CORNELL_BOX_GLB: &[u8] = include_bytes!("../../fixtures/cornell-box/cornell-box.glb");

impl Scene {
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
        self.positions
            .iter()
            .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
    }

    #[inline]
    pub fn tri_vertices(&self, prim: u32) -> [Vec3; 3] {
        let t = self.triangles[prim as usize];
        [self.positions[t[0] as usize], self.positions[t[1] as usize], self.positions[t[2] as usize]]
    }

    /// What `hit` on `ray` means (`surface`): the same shading inputs whichever caster found it.
    #[inline]
    pub fn surface(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        SurfaceHit::new(&self.hot, &self.shading, &self.tri_colors, ray, hit)
    }

    /// Base colour at a surface point (factor × vertex colour × texture, glTF's product).
    #[inline]
    pub fn albedo(&self, mat: &Material, sh: &SurfaceHit) -> Vec3 {
        let base = mat.base_color * sh.color;
        match mat.base_color_texture {
            Some(t) => base * self.textures[t as usize].sample(sh.uv),
            None => base,
        }
    }

    /// Derive `shading` and `hot` from the arrays above them (the loader's last step, before the hash).
    fn pack_triangles(&mut self) {
        let mut tri_colors = Vec::new();
        (self.shading, self.hot) = (0..self.triangles.len())
            .map(|i| {
                let t = self.triangles[i];
                let v = self.tri_vertices(i as u32);
                let n = t.map(|k| self.normals[k as usize]);
                let mat = self.tri_material[i];
                let textured = self.materials.get(mat as usize).is_some_and(|m| m.base_color_texture.is_some());
                let mut ts = TriShading::new(v, n, t.map(|k| self.uvs[k as usize]), mat);
                // a colour of 1 is no factor: only triangles with another get an entry
                let c = t.map(|k| self.colors.get(k as usize).copied().unwrap_or(Vec3::ONE));
                let colored = c.iter().any(|&c| c != Vec3::ONE);
                if colored {
                    ts.color = (tri_colors.len() / 3) as u32;
                    tri_colors.extend(c.map(|c| [c.x, c.y, c.z, 0.0]));
                } else {
                    ts.color = NO_COLOR;
                }
                (ts, TriHot::new(v, n, mat, textured, colored))
            })
            .unzip();
        self.tri_colors = tri_colors;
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
        eat(bytemuck::cast_slice(&self.normals.iter().map(|p| p.to_array()).collect::<Vec<_>>()));
        eat(bytemuck::cast_slice(&self.uvs.iter().map(|p| p.to_array()).collect::<Vec<_>>()));
        // (empty without vertex colours: such a scene's hash is what it was before they were modelled)
        eat(bytemuck::cast_slice(&self.colors.iter().map(|p| p.to_array()).collect::<Vec<_>>()));
        eat(bytemuck::cast_slice(&self.triangles));
        eat(bytemuck::cast_slice(&self.tri_material));
        for m in &self.materials {
            eat(bytemuck::cast_slice(&[
                m.base_color.x,
                m.base_color.y,
                m.base_color.z,
                m.metallic,
                m.roughness,
                m.ior,
                m.emission.x,
                m.emission.y,
                m.emission.z,
            ]));
            eat(&m.base_color_texture.map_or(u32::MAX, |t| t).to_le_bytes());
        }
        for t in &self.textures {
            eat(bytemuck::cast_slice(&[t.width, t.height]));
            eat(bytemuck::cast_slice(&t.texels.iter().map(|p| p.to_array()).collect::<Vec<_>>()));
        }
        for l in &self.suns {
            eat(bytemuck::cast_slice(&[l.direction.to_array(), l.irradiance.to_array()]));
        }
        for l in &self.points {
            eat(bytemuck::cast_slice(&[l.position.to_array(), l.intensity.to_array()]));
            // only spots add bytes: the hash of a scene without them is what it was before spots were modelled
            if let Some(c) = &l.spot {
                eat(bytemuck::cast_slice(&[c.direction.x, c.direction.y, c.direction.z, c.cos_inner, c.cos_outer]));
            }
        }
        eat(bytemuck::cast_slice(&self.environment.to_array()));
        h
    }
}

/// What one scene may ask for. A hostile file (a node graph that instances 2⁴⁰ meshes, an accessor that claims
/// 2⁶² elements) is refused with [`SceneError::TooLarge`] before the memory is allocated.
#[derive(Clone, Debug)]
pub struct LoadLimits {
    /// triangles after instancing
    pub max_triangles: u64,
    /// planned bytes: buffers, decoded textures and meshes, and [`BYTES_PER_TRIANGLE`] per instanced triangle
    pub max_bytes: u64,
    /// one scene, buffer or image file (and a data URI)
    pub max_file_bytes: u64,
    /// levels of the node hierarchy
    pub max_depth: usize,
    /// node visits after instancing
    pub max_instances: u64,
}

/// Flattened arrays (positions, normals, UVs, vertex colours, indices, material: 164 B), the packed shading
/// triangle (112 B) and the ray casters' copies and BVHs (about 160 B) of one instanced triangle.
pub const BYTES_PER_TRIANGLE: u64 = 436;

impl Default for LoadLimits {
    fn default() -> Self {
        let max_bytes = crate::files::memory_limit();
        LoadLimits {
            max_triangles: 1 << 26,
            max_bytes,
            max_file_bytes: (2u64 << 30).min(max_bytes),
            max_depth: 256,
            max_instances: 1 << 24,
        }
    }
}

/// `3 ("name")` or `3`, for messages (names shortened).
fn item_label(index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{index} ({:?})", short(n, 64)),
        None => index.to_string(),
    }
}

/// At most `n` characters, control characters replaced: file-supplied strings in one-line messages.
fn short(s: &str, n: usize) -> String {
    let mut out: String = s.chars().take(n).map(|c| if c.is_control() { '?' } else { c }).collect();
    if s.chars().count() > n {
        out.push('…');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spot_cone_falls_off_as_the_spec_says_and_refuses_bad_angles() {
        let c = SpotCone::new(Vec3::NEG_Y, 0.2, 0.4).unwrap();
        assert_eq!(c.falloff(1.0), 1.0);
        assert_eq!(c.falloff(0.2f32.cos()), 1.0);
        assert_eq!(c.falloff(0.4f32.cos()), 0.0);
        assert_eq!(c.falloff(0.5f32.cos()), 0.0);
        assert_eq!(c.falloff(-1.0), 0.0);
        let mid = 0.5 * (0.2f32.cos() + 0.4f32.cos());
        assert!((c.falloff(mid) - 0.25).abs() < 1e-4, "halfway in cos θ: t = 1/2, t² = 1/4: {}", c.falloff(mid));
        // the spot's power: its cone's solid angle, between the inner and the outer cone's
        let cone = |a: f32| 2.0 * std::f32::consts::PI * (1.0 - a.cos());
        assert!(c.solid_angle() > cone(0.2) && c.solid_angle() < cone(0.4));
        // a point light is a spot without a cone: exactly 1 in every direction
        let p = PointLight { position: Vec3::ZERO, intensity: Vec3::ONE, spot: None };
        assert_eq!(p.falloff(Vec3::X), 1.0);
        // inner = outer: a hard edge, no division by zero
        let hard = SpotCone::new(Vec3::NEG_Y, 0.3, 0.3).unwrap();
        assert!(hard.scale.is_finite() && hard.falloff(0.29f32.cos()) == 1.0 && hard.falloff(0.31f32.cos()) == 0.0);
        for (i, o) in
            [(f32::NAN, 0.3), (0.1, f32::NAN), (0.5, 0.3), (-0.1, 0.3), (0.1, 0.0), (0.1, 1.6), (0.1, f32::INFINITY)]
        {
            assert!(SpotCone::new(Vec3::NEG_Y, i, o).is_err(), "inner {i} outer {o}");
        }
    }

    #[test]
    fn texture_lookups_wrap_any_uv() {
        let t = Texture { width: 2, height: 2, texels: vec![Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE] };
        // a huge or non-finite UV would overflow the texel index; it wraps (or falls back to 0)
        for uv in [1e30, -1e30, f32::MAX, f32::INFINITY, f32::NAN, 3.25, -0.75] {
            let v = t.sample(Vec2::splat(uv));
            assert!(v.is_finite() && v.max_element() <= 1.0, "{uv}: {v}");
        }
        // wrapping keeps the repeat: u and u + 3 fetch the same
        assert!((t.sample(Vec2::new(0.3, 0.6)) - t.sample(Vec2::new(3.3, -1.4))).abs().max_element() < 1e-4);
    }
}
