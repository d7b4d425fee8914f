//! Stage `gbuffer` (gpu/src/gbuffer.rs, shaders/gbuffer.wgsl): ids equal except at distance ties, positions and
//! normals within 1e-4 (relative to the scene).
use super::*;

#[test]
fn gbuffer_matches_the_cpu() {
    let Some(ctx) = gpu() else { return };
    let s = common::load("teapot/cornell-box-teapot.gltf");
    let gs = GpuScene::upload(&ctx, &s).unwrap();
    let cpu = accel::build(&s, CasterKind::default_kind()).unwrap();
    let cam = s.camera(None).unwrap();
    let (w, h) = (48, 48);
    let a = gbuffer(&s, cpu.as_ref(), &cam, w, h);
    let (b, _) = stages::gbuffer(&ctx, &gs, &cam, w, h).unwrap();
    let (lo, hi) = s.bounds();
    let scale = (hi - lo).length();
    let mut bad = 0;
    for (i, (x, y)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        let ok = x.prim == y.prim && (x.p() - y.p()).length() <= 1e-4 * scale && (x.n() - y.n()).length() <= 1e-4 && x.material == y.material && ((x.footprint - y.footprint).abs() <= 1e-4 * x.footprint.abs().max(1e-6) || !x.hit())
            || x.hit() && y.hit() && (x.depth - y.depth).abs() <= 1e-4 * x.depth; // a tie: another triangle at the same distance
        if !ok {
            bad += 1;
            eprintln!("pixel {i}: cpu {x:?} gpu {y:?}");
        }
    }
    assert_eq!(bad, 0);
}
