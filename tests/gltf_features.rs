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
        assert!((s.albedo(m, &h) - want).abs().max_element() < 1e-5, "hit {}", h.p);
    }
}

/// Barycentrics of `p` in triangle `t` of `s` (an independent computation: the test's own, by areas).
fn barycentrics(s: &Scene, t: u32, p: Vec3) -> [f32; 3] {
    let [a, b, c] = s.tri_vertices(t);
    let n = (b - a).cross(c - a);
    let area = |x: Vec3, y: Vec3, z: Vec3| (y - x).cross(z - x).dot(n) / n.length_squared();
    [area(p, b, c), area(a, p, c), area(a, b, p)]
}

#[test]
fn vertex_colours_multiply_the_base_colour_and_the_texture() {
    let s = common::load("gltf-features/vertex-colors.gltf");
    assert!(s.stats.warnings.is_empty(), "modelled, so not warned: {:?}", s.stats.warnings);
    assert_eq!(s.colors.len(), s.positions.len());
    // the stored colours, by quad (x0, z0) and corner, as the fixture wrote them: float vec3, normalized u8 vec4
    // (alpha dropped), normalized u16 vec4, none (1)
    let f = |c: [f32; 3]| Vec3::from(c);
    let u8c = |c: [u8; 3]| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0;
    let u16c = |c: [u16; 3]| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 65535.0;
    // per quad (x0, z0): its corners (x0, z0), (x0, z0 + 1), (x0 + 1, z0 + 1), (x0 + 1, z0)'s colours
    let quads = [
        ((-1.0, -1.0), [f([1.0, 0.0, 0.0]), f([0.0, 1.0, 0.0]), f([0.0, 0.0, 1.0]), Vec3::ONE]),
        ((0.0, -1.0), [u8c([255, 128, 0]), u8c([0, 255, 64]), u8c([32, 32, 255]), Vec3::ONE]),
        ((-1.0, 0.0), [u16c([65535, 32768, 16384]), u16c([16384, 65535, 32768]), u16c([0, 0, 65535]), Vec3::ONE]),
        ((0.0, 0.0), [Vec3::ONE; 4]),
    ];
    for (i, t) in s.triangles.iter().enumerate() {
        // the quad a triangle belongs to, by its centroid (corners are shared between quads)
        let c = s.tri_vertices(i as u32).iter().fold(Vec3::ZERO, |a, v| a + *v) / 3.0;
        let (x0, z0) = (c.x.floor(), c.z.floor());
        let (_, cols) = quads.iter().find(|(q, _)| *q == (x0, z0)).unwrap();
        for &k in t {
            let p = s.positions[k as usize];
            let corner = match ((p.x - x0).round() as i32, (p.z - z0).round() as i32) {
                (0, 0) => 0,
                (0, 1) => 1,
                (1, 1) => 2,
                _ => 3,
            };
            let (got, want) = (s.colors[k as usize], cols[corner]);
            assert!((got - want).abs().max_element() < 1e-6, "vertex {p} of quad ({x0}, {z0}): {got}, want {want}");
        }
    }
    // only triangles with a colour other than 1 have an entry in the side array (6 of 8)
    assert_eq!(s.tri_colors.len(), 6 * 3);
    // each hit's colour is its triangle's vertex colours interpolated, and the albedo factor × colour × texture
    let hits = primary_hits(&s, 24);
    assert!(hits.len() > 300, "{} hits", hits.len());
    let (mut coloured, mut textured) = (0, 0);
    for h in &hits {
        let b = barycentrics(&s, h.prim, h.p);
        let t = s.triangles[h.prim as usize];
        let c = t.map(|k| s.colors[k as usize]);
        let want = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
        assert!((h.color - want).abs().max_element() < 1e-4, "hit {}: colour {}, want {want}", h.p, h.color);
        let m = &s.materials[h.material as usize];
        let tex = m.base_color_texture.map_or(Vec3::ONE, |k| s.textures[k as usize].sample(h.uv));
        let albedo = s.albedo(m, h);
        assert!((albedo - m.base_color * want * tex).abs().max_element() < 1e-4, "hit {}: albedo {albedo}", h.p);
        coloured += (want != Vec3::ONE) as usize;
        textured += (m.base_color_texture.is_some() && want != Vec3::ONE) as usize;
    }
    assert!(coloured > 150 && textured > 50, "{coloured} coloured hits, {textured} of them textured");
}
