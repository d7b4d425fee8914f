//! The glTF features modelled beyond the core (fixtures/gltf-features, fixtures/analytic/spot-plane.gltf, written by
//! scripts/make_gltf_feature_fixtures.py): KHR_texture_transform and texCoord on the base-colour texture, vertex
//! colours. Each is checked where it enters (the loader's arrays) and where it is read (a hit's UV and albedo);
//! their GPU twins in tests/diff/pt.rs. Spot lights have their closed form in tests/analytic.rs.
mod common;
use irrcache::reference::{
    accel::{self, CasterKind, Ray},
    glam::{Vec2, Vec3},
    scene::Scene,
};

/// KHR_texture_transform as its README's example reads it (offset, rotation, scale; T · R · S).
fn spec_transform(uv: Vec2, offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Vec2 {
    let (u, v) = (uv.x * scale[0], uv.y * scale[1]);
    let (s, c) = rotation.sin_cos();
    Vec2::new(c * u + s * v + offset[0], -s * u + c * v + offset[1])
}

/// The fixtures' quads carry UV set 1 = ((x − x0)/side, (z − z0)/side) over the square at (x0, z0).
fn square_uv(p: Vec3, x0: f32, z0: f32, side: f32) -> Vec2 {
    Vec2::new((p.x - x0) / side, (p.z - z0) / side)
}

/// Camera rays through every pixel centre of a w × w image: (hit point, the hit's shading inputs).
fn primary_hits(s: &Scene, w: u32) -> Vec<irrcache::reference::surface::SurfaceHit> {
    let caster = accel::build(s, CasterKind::default_kind()).unwrap();
    let cam = s.camera(None).unwrap();
    let mut out = Vec::new();
    for y in 0..w {
        for x in 0..w {
            let ray = Ray::new(cam.position, cam.direction(x as f32 + 0.5, y as f32 + 0.5, w, w));
            if let Some(hit) = caster.closest(&ray) {
                out.push(s.surface(&ray, &hit));
            }
        }
    }
    out
}

#[test]
fn texture_transform_and_its_texcoord_override_are_baked_into_the_uvs() {
    let s = common::load("gltf-features/uv-transform.gltf");
    assert!(s.stats.warnings.is_empty(), "modelled, so not warned: {:?}", s.stats.warnings);
    let (offset, rotation, scale) = ([0.25, -0.5], 0.4, [1.5, 0.75]);
    // every stored UV is the transform of set 1 (the override; set 0 holds a decoy 0.9 everywhere)
    for (p, uv) in s.positions.iter().zip(&s.uvs) {
        let want = spec_transform(square_uv(*p, -1.0, -1.0, 2.0), offset, rotation, scale);
        assert!((*uv - want).length() < 1e-6, "vertex {p}: uv {uv}, want {want}");
    }
    // and a hit interpolates them: the transform is affine, so the baked UVs give the transform of the hit's UV
    let hits = primary_hits(&s, 16);
    assert!(hits.len() > 150, "{} hits", hits.len());
    for h in &hits {
        let want = spec_transform(square_uv(h.p, -1.0, -1.0, 2.0), offset, rotation, scale);
        assert!((h.uv - want).length() < 1e-5, "hit {}: uv {}, want {want}", h.p, h.uv);
    }
    // a rotation in the other direction (the README's GLSL read by columns) would have put them elsewhere
    let wrong = spec_transform(square_uv(s.positions[2], -1.0, -1.0, 2.0), offset, -rotation, scale);
    assert!((s.uvs[2] - wrong).length() > 0.1);
}

#[test]
fn a_base_colour_texture_reads_the_uv_set_it_names() {
    let s = common::load("gltf-features/texcoord1.gltf");
    assert!(s.stats.warnings.is_empty(), "{:?}", s.stats.warnings);
    // set 1 (normalized u16) rather than set 0's decoy
    for (p, uv) in s.positions.iter().zip(&s.uvs) {
        assert_eq!(*uv, square_uv(*p, -1.0, -1.0, 2.0), "vertex {p}");
    }
    // the texture's texels where the hits land: a 4 × 4 texture of distinct colours, read at set 1
    let m = &s.materials[0];
    for h in primary_hits(&s, 16) {
        let want = s.textures[0].sample(square_uv(h.p, -1.0, -1.0, 2.0));
        assert!((s.albedo(m, h.uv) - want).abs().max_element() < 1e-5, "hit {}", h.p);
    }
}
