//! The ray-casting oracle ladder: Embree 4 and obvhs against each other and against brute force, on many rays
//! (inside and outside the scenes, grazing, axis-aligned). Rule: the same hit/miss; the same primitive unless
//! the two distances tie (the other backend's primitive is hit at the same t); t within 1e-4 relative;
//! occlusion answers equal.
mod common;
use irrcache::reference::{
    accel::{self, intersect_triangle, CasterKind, Ray, RayCaster},
    glam::Vec3,
    rng::Rng,
    sampling::uniform_sphere,
    scene::Scene,
};

fn rays(scene: &Scene, n: u32) -> Vec<Ray> {
    let (lo, hi) = scene.bounds();
    let ext = hi - lo;
    let mut out = Vec::new();
    for i in 0..n {
        let mut r = Rng::new(42, i, 0);
        let u = [r.next_f32(), r.next_f32(), r.next_f32()];
        let kind = i % 4;
        // origins inside the box, or well outside it
        let o = if kind == 3 { lo - ext + Vec3::from(u) * ext * 3.0 } else { lo + Vec3::from(u) * ext };
        let mut d = uniform_sphere(r.next_2d());
        if kind == 1 {
            // axis-aligned
            let a = (r.next_f32() * 6.0) as usize;
            d = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z][a.min(5)];
        }
        if kind == 2 {
            // grazing: almost parallel to an axis plane (the walls of the boxes)
            let a = (r.next_f32() * 3.0) as usize;
            let mut v = d;
            v[a.min(2)] = 1e-3 * (r.next_f32() - 0.5);
            d = v.normalize();
        }
        let mut ray = Ray::new(o, d);
        if i % 7 == 0 {
            ray.tmax = ext.length() * r.next_f32();
        }
        out.push(ray);
    }
    out
}

fn tie(scene: &Scene, ray: &Ray, prim: u32, t: f32) -> bool {
    let r = Ray { tmin: f32::NEG_INFINITY, tmax: f32::INFINITY, ..*ray };
    intersect_triangle(&r, &scene.tri_vertices(prim))
        .is_some_and(|(t2, _, _)| (t2 - t).abs() <= 1e-4 * t.abs().max(1e-3))
}

fn cross_check(scene: &Scene, a: &dyn RayCaster, b: &dyn RayCaster, n: u32) {
    let mut hits = 0;
    for (i, ray) in rays(scene, n).iter().enumerate() {
        let (ha, hb) = (a.closest(ray), b.closest(ray));
        match (ha, hb) {
            (None, None) => {}
            (Some(x), Some(y)) => {
                hits += 1;
                assert!(
                    (x.t - y.t).abs() <= 1e-4 * x.t.abs().max(1e-3),
                    "ray {i} {ray:?}: t {} ({}) vs {} ({})",
                    x.t,
                    a.name(),
                    y.t,
                    b.name()
                );
                if x.prim != y.prim {
                    assert!(
                        tie(scene, ray, x.prim, y.t) && tie(scene, ray, y.prim, x.t),
                        "ray {i}: prim {} vs {} without a tie",
                        x.prim,
                        y.prim
                    );
                }
            }
            (x, y) => panic!("ray {i} {ray:?}: {} says {x:?}, {} says {y:?}", a.name(), b.name()),
        }
        assert_eq!(
            a.occluded(ray),
            b.occluded(ray),
            "ray {i} {ray:?}: occlusion differs ({} vs {})",
            a.name(),
            b.name()
        );
        assert_eq!(a.occluded(ray), ha.is_some(), "ray {i}: {} occluded() disagrees with its closest()", a.name());
    }
    assert!(hits as u32 > n / 4, "too few hits ({hits}) to mean anything");
}

#[test]
fn obvhs_matches_brute_force_on_cornell() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let (o, b) = (accel::build(&s, CasterKind::Obvhs).unwrap(), accel::build(&s, CasterKind::Brute).unwrap());
    cross_check(&s, o.as_ref(), b.as_ref(), 20_000);
}

#[test]
fn obvhs_matches_brute_force_on_teapot() {
    let s = common::load("teapot/cornell-box-teapot.gltf");
    let (o, b) = (accel::build(&s, CasterKind::Obvhs).unwrap(), accel::build(&s, CasterKind::Brute).unwrap());
    cross_check(&s, o.as_ref(), b.as_ref(), 3_000);
}

#[cfg(feature = "embree")]
#[test]
fn embree_matches_obvhs() {
    for f in ["cornell-box/cornell-box.gltf", "teapot/cornell-box-teapot.gltf", "teapot/utah-teapot.gltf"] {
        let s = common::load(f);
        let (e, o) = (accel::build(&s, CasterKind::Embree).unwrap(), accel::build(&s, CasterKind::Obvhs).unwrap());
        cross_check(&s, e.as_ref(), o.as_ref(), 50_000);
    }
}

/// Packet queries (Embree's `rtcIntersect8` / `rtcOccluded8`, the trait's loop elsewhere) give each lane the answer
/// of its single-ray query, bit for bit, in full packets, in short ones (the masked-off tail lanes) and in batches
/// longer than a packet.
#[test]
fn packet_queries_match_single_rays() {
    let s = common::load("teapot/cornell-box-teapot.gltf");
    let mut kinds = vec![CasterKind::Obvhs];
    if cfg!(feature = "embree") {
        kinds.push(CasterKind::Embree);
    }
    let rays = rays(&s, 4_000);
    for k in kinds {
        let c = accel::build(&s, k).unwrap();
        let mut i = 0;
        let mut hits = 0;
        // batch sizes 8, 8, 3, 8, 1, 5, 13, …: the masked lanes must not disturb the valid ones
        for (n, len) in (0..).map(|n| (n, [8usize, 8, 3, 8, 1, 5, 13][n % 7])) {
            if i >= rays.len() {
                break;
            }
            let chunk = &rays[i..(i + len).min(rays.len())];
            let mut closest = vec![None; chunk.len()];
            let mut occluded = vec![false; chunk.len()];
            c.closest_packet(chunk, &mut closest);
            c.occluded_packet(chunk, &mut occluded);
            for (j, r) in chunk.iter().enumerate() {
                assert_eq!(closest[j], c.closest(r), "{}: packet {n} lane {j}: closest differs", c.name());
                assert_eq!(occluded[j], c.occluded(r), "{}: packet {n} lane {j}: occluded differs", c.name());
                hits += closest[j].is_some() as usize;
            }
            i += len;
        }
        assert!(hits > rays.len() / 4, "{}: too few hits ({hits})", c.name());
    }
}

/// `Scene::surface` reads the precomputed `TriHot` line (dual-basis barycentrics, unit normal, area) and the
/// vertex normals and uvs only where they vary or a texture needs them. Rule: at every brute-force hit, the
/// position, normals, uv and area equal a direct interpolation of the scene's own vertex arrays (f64, from
/// Möller–Trumbore's barycentrics) to 1e-4; flat triangles get the facet normal exactly; the flags mark the
/// teapot's smooth triangles and the checker floor's textured ones, and not the box walls.
#[test]
fn surface_hits_equal_a_direct_interpolation_of_the_vertex_arrays() {
    use irrcache::reference::surface::{HOT_SMOOTH, HOT_TEXTURED};
    // (the Cornell box's vertex normals are not all its facets' normals: it is checked, not its flags)
    for (file, smooth_expected, textured_expected) in [
        ("teapot/cornell-box-teapot.gltf", Some(true), false),
        ("stability/checker-floor.gltf", Some(false), true),
        ("cornell-box/cornell-box.gltf", None, false),
    ] {
        let scene = common::load(file);
        let brute = accel::build(&scene, CasterKind::Brute).unwrap();
        let (mut hits, mut smooth_hits) = (0, 0);
        let any_smooth = scene.hot.iter().any(|h| h.flags & HOT_SMOOTH != 0);
        assert!(smooth_expected.is_none_or(|e| e == any_smooth), "{file}: smooth flags");
        assert_eq!(scene.hot.iter().any(|h| h.flags & HOT_TEXTURED != 0), textured_expected, "{file}: textured flags");
        for ray in rays(&scene, 4000) {
            let Some(h) = brute.closest(&ray) else { continue };
            let s = scene.surface(&ray, &h);
            let tri = scene.triangles[h.prim as usize];
            let v = scene.tri_vertices(h.prim);
            let (_, u, w) =
                intersect_triangle(&Ray { tmin: f32::NEG_INFINITY, tmax: f32::INFINITY, ..ray }, &v).unwrap();
            let b = [1.0 - u as f64 - w as f64, u as f64, w as f64];
            let lerp3 = |a: [Vec3; 3]| {
                (0..3).fold(irrcache::reference::glam::DVec3::ZERO, |acc, k| acc + a[k].as_dvec3() * b[k])
            };
            let p = lerp3(v);
            let scale = 1.0 + p.length();
            assert!((s.p.as_dvec3() - p).length() < 1e-4 * scale, "{file}: p {} vs {p}", s.p);
            let ng = (v[1] - v[0]).as_dvec3().cross((v[2] - v[0]).as_dvec3());
            assert!((s.ng.as_dvec3() - ng.normalize()).length() < 1e-5, "{file}: ng");
            // bit for bit the GPU's f32 normal (shaders/lib/scene.wgsl: cross(e1, e2) / length)
            let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
            assert_eq!(s.ng, e1.cross(e2) / e1.cross(e2).length(), "{file}: ng as the GPU computes it");
            assert!((s.area as f64 - 0.5 * ng.length()).abs() < 1e-5 * (0.5 * ng.length()).max(1e-6), "{file}: area");
            let flat = scene.hot[h.prim as usize].flags & HOT_SMOOTH == 0;
            if flat {
                assert_eq!(s.ns, s.ng, "{file}: a flat triangle shades with its facet normal");
            } else {
                smooth_hits += 1;
                let ns = lerp3(tri.map(|k| scene.normals[k as usize])).normalize();
                assert!((s.ns.as_dvec3() - ns).length() < 1e-4, "{file}: ns {} vs {ns}", s.ns);
            }
            if scene.hot[h.prim as usize].flags & HOT_TEXTURED != 0 {
                let uv = (0..3).fold(irrcache::reference::glam::DVec2::ZERO, |acc, k| {
                    acc + scene.uvs[tri[k] as usize].as_dvec2() * b[k]
                });
                assert!((s.uv.as_dvec2() - uv).length() < 1e-4, "{file}: uv {} vs {uv}", s.uv);
            }
            hits += 1;
        }
        assert!(hits > 1000, "{file}: {hits} hits");
        assert!(smooth_expected.is_none_or(|e| e == (smooth_hits > 0)), "{file}: {smooth_hits} smooth hits");
    }
}
