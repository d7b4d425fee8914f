//! What a hit means: position, geometric and shading normals, uv, material — computed from (ray, t, prim)
//! alone, so every ray caster (and the GPU) yields the same shading inputs. The scene holds the packed triangles
//! (`Scene::shading`, `Scene::hot`, packed at load) and asks here what a hit means (`Scene::surface`).
use crate::ray::{Hit, Ray};
use glam::{Vec2, Vec3};

/// Everything shading needs about one triangle, packed in 112 bytes (two cache lines), so a hit costs one
/// scattered fetch instead of six (index, three positions, normals, uvs); also the layout the GPU will upload.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TriShading {
    pub p0: [f32; 3],
    pub material: u32,
    pub e1: [f32; 3],
    pub _pad0: u32,
    pub e2: [f32; 3],
    pub _pad1: u32,
    pub n: [[f32; 3]; 3],
    pub uv: [[f32; 2]; 3],
    /// the triangle's vertex colours: entries 3k..3k+3 of `Scene::tri_colors` for k = this, or [`NO_COLOR`]
    pub color: u32,
}
const _: () = assert!(std::mem::size_of::<TriShading>() == 112);

/// `TriShading::color` of a triangle without vertex colours (its colour is 1).
pub const NO_COLOR: u32 = u32::MAX;

impl TriShading {
    /// One triangle's line from its vertices, vertex normals and uvs (no vertex colours).
    pub fn new(v: [Vec3; 3], n: [Vec3; 3], uv: [Vec2; 3], material: u32) -> TriShading {
        let [v0, v1, v2] = v;
        TriShading {
            p0: v0.to_array(),
            material,
            e1: (v1 - v0).to_array(),
            e2: (v2 - v0).to_array(),
            n: n.map(|k| k.to_array()),
            uv: uv.map(|k| k.to_array()),
            color: NO_COLOR,
            ..Default::default()
        }
    }
}

/// The part of a triangle every CPU hit reads, precomputed at load into one 64-byte line: the barycentric
/// projections, the unit geometric normal and the area (the GPU derives them from `TriShading` on the fly). The
/// vertex normals and uvs (`TriShading`) are read only where they matter: a triangle whose vertex normals are
/// not all its facet normal, a material with a texture. Callgrind and perf put `Scene::surface` at 13–14 % of the
/// path tracer before (cross product, square root, three divisions, two cache lines per hit).
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug, Default)]
pub struct TriHot {
    pub p0: [f32; 3],
    pub material: u32,
    /// b1 = (p − p0)·a1, b2 = (p − p0)·a2 (the dual basis of e1, e2 in the triangle's plane)
    pub a1: [f32; 3],
    pub area: f32,
    pub a2: [f32; 3],
    /// HOT_SMOOTH | HOT_TEXTURED
    pub flags: u32,
    pub ng: [f32; 3],
    pub _pad: u32,
}
const _: () = assert!(std::mem::size_of::<TriHot>() == 64);

/// The vertex normals are not all the facet normal: interpolate them.
pub const HOT_SMOOTH: u32 = 1;
/// The material has a base-colour texture: interpolate the uvs.
pub const HOT_TEXTURED: u32 = 2;
/// The triangle has vertex colours (`TriShading::color`): interpolate them.
pub const HOT_COLORED: u32 = 4;

impl TriHot {
    /// One triangle's line from its vertices and vertex normals; `textured`: its material has a base-colour texture;
    /// `colored`: it has vertex colours.
    pub fn new(v: [Vec3; 3], n: [Vec3; 3], material: u32, textured: bool, colored: bool) -> TriHot {
        let [v0, v1, v2] = v;
        // the unit normal and area exactly as the GPU's `surface` computes them from TriShading (f32): the
        // cache's weights take sqrt(1 − n·nᵢ), which turns a one-ulp difference into 3e-4
        let (e1f, e2f) = (v1 - v0, v2 - v0);
        let cf = e1f.cross(e2f);
        let area2f = cf.length();
        let ng = cf / area2f;
        // the projections in f64 from the same f32 edges, so they are as exact as f32 allows
        let (e1, e2) = (e1f.as_dvec3(), e2f.as_dvec3());
        let c = e1.cross(e2);
        // |e1 × e2|² (Lagrange's identity) rather than d00·d11 − d01², which cancels to 0 on slivers
        let den = c.length_squared();
        let (d00, d01, d11) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let fin = |v: glam::DVec3| if v.is_finite() { v.as_vec3().to_array() } else { [0.0; 3] };
        let smooth = n.iter().any(|&k| (k - ng).abs().max_element() > 1e-6);
        TriHot {
            p0: v0.to_array(),
            material,
            a1: fin((e1 * d11 - e2 * d01) / den),
            area: 0.5 * area2f,
            a2: fin((e2 * d00 - e1 * d01) / den),
            flags: if smooth { HOT_SMOOTH } else { 0 }
                | if textured { HOT_TEXTURED } else { 0 }
                | if colored { HOT_COLORED } else { 0 },
            ng: if ng.is_finite() { ng.to_array() } else { [0.0, 0.0, 1.0] },
            _pad: 0,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub p: Vec3,
    /// geometric normal of the CCW triangle (unflipped)
    pub ng: Vec3,
    /// interpolated shading normal (unflipped)
    pub ns: Vec3,
    pub uv: Vec2,
    /// the interpolated vertex colour (COLOR_0, linear; 1 without), a factor of the base colour
    pub color: Vec3,
    pub material: u32,
    pub prim: u32,
    /// the ray arrived on the front side (the side `ng` points to)
    pub front: bool,
    pub area: f32,
}

impl SurfaceHit {
    /// What `hit` on `ray` means, from the hit triangle's lines in a scene's `hot` and `shading` arrays and its
    /// `tri_colors`.
    #[inline]
    pub fn new(hot: &[TriHot], shading: &[TriShading], colors: &[[f32; 4]], ray: &Ray, hit: &Hit) -> SurfaceHit {
        let h = &hot[hit.prim as usize];
        let p = ray.origin + ray.dir * hit.t;
        let ng = Vec3::from(h.ng);
        // barycentrics of p by projection onto the triangle's plane (always defined, unlike re-intersecting)
        let d = p - Vec3::from(h.p0);
        // (max/min, not clamp: a NaN from a non-finite hit becomes 0 instead of a panic)
        #[expect(clippy::manual_clamp)]
        let b1 = d.dot(Vec3::from(h.a1)).max(0.0).min(1.0);
        let b2 = d.dot(Vec3::from(h.a2)).max(0.0).min(1.0 - b1);
        let b0 = 1.0 - b1 - b2;
        let (ns, uv, color) = if h.flags & (HOT_SMOOTH | HOT_TEXTURED | HOT_COLORED) == 0 {
            (ng, Vec2::ZERO, Vec3::ONE)
        } else {
            let ts = &shading[hit.prim as usize];
            let ns = if h.flags & HOT_SMOOTH != 0 {
                let n = |i: usize| Vec3::from(ts.n[i]);
                (n(0) * b0 + n(1) * b1 + n(2) * b2).normalize_or(ng)
            } else {
                ng
            };
            let uv = |i: usize| Vec2::from(ts.uv[i]);
            let color = if h.flags & HOT_COLORED != 0 {
                let c = |i: usize| Vec3::from_slice(&colors[3 * ts.color as usize + i]);
                c(0) * b0 + c(1) * b1 + c(2) * b2
            } else {
                Vec3::ONE
            };
            (ns, uv(0) * b0 + uv(1) * b1 + uv(2) * b2, color)
        };
        SurfaceHit {
            p,
            ng,
            ns,
            uv,
            color,
            material: h.material,
            prim: hit.prim,
            front: ng.dot(ray.dir) < 0.0,
            area: h.area,
        }
    }
}
