//! Stage `raycast` (gpu/src/raycast.rs, shaders/raycast.wgsl): same hit/miss; same primitive unless the distances
//! tie; t within 1e-4 relative; occlusion equal — on ≥ 99.9 % of the rays (GPU rounding may flip a grazing ray).
use super::*;

fn random_rays(lo: Vec3, hi: Vec3, n: u32) -> Vec<Ray> {
    let ext = hi - lo;
    (0..n)
        .map(|i| {
            let mut r = Rng::new(11, i, 0);
            let u = Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
            let o = if i % 3 == 0 { lo - ext + u * ext * 3.0 } else { lo + u * ext };
            let mut d = uniform_sphere(r.next_2d());
            if i % 5 == 1 {
                d = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z][(i / 5 % 6) as usize];
            }
            let mut ray = Ray::new(o, d);
            if i % 7 == 0 {
                ray.tmax = ext.length() * r.next_f32();
            }
            ray
        })
        .collect()
}

#[test]
fn raycast_matches_the_cpu_casters() {
    let Some(ctx) = gpu() else { return };
    for f in ["cornell-box/cornell-box.gltf", "teapot/cornell-box-teapot.gltf"] {
        let s = common::load(f);
        let gs = GpuScene::upload(&ctx, &s).unwrap();
        let cpu = accel::build(&s, CasterKind::default_kind()).unwrap();
        let (lo, hi) = s.bounds();
        let rays = random_rays(lo, hi, 20_000);
        let (hits, _) = stages::raycast(&ctx, &gs, &rays).unwrap();
        let mut bad = 0;
        for (i, (r, g)) in rays.iter().zip(&hits).enumerate() {
            let c = cpu.closest(r);
            let ok = match c {
                None => g.prim == u32::MAX,
                Some(h) => {
                    g.prim != u32::MAX
                        && (g.t - h.t).abs() <= 1e-4 * h.t.abs().max(1e-3)
                        && (g.prim == h.prim || {
                            let all = Ray { tmin: f32::NEG_INFINITY, tmax: f32::INFINITY, ..*r };
                            intersect_triangle(&all, &s.tri_vertices(g.prim))
                                .is_some_and(|x| (x.0 - h.t).abs() <= 1e-4 * h.t.abs().max(1e-3))
                        })
                }
            };
            let occ_ok = (g.occluded == 1) == cpu.occluded(r);
            if !(ok && occ_ok) {
                bad += 1;
                if bad < 5 {
                    eprintln!(
                        "{f} ray {i} {r:?}: cpu {c:?} gpu {g:?} occluded cpu {} gpu {}",
                        cpu.occluded(r),
                        g.occluded
                    );
                }
            }
        }
        assert!(bad * 1000 <= rays.len(), "{f}: {bad} of {} rays disagree", rays.len());
    }
}
