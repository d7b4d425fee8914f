//! Stage `gbuffer` (gpu/src/gbuffer.rs, shaders/gbuffer.wgsl): ids equal except at distance ties, positions and
//! normals within 1e-4 (relative to the scene).
use super::*;
use irrcache::reference::gbuffer::GBuffer;

/// A fixture's G-buffer on the CPU caster and on the GPU (its own pixels).
fn both(
    f: &str,
    ctx: &irrcache_gpu::GpuContext,
    w: u32,
    h: u32,
) -> (irrcache::reference::scene::Scene, GBuffer, GBuffer) {
    let (s, cpu, _, cam) = fixture_scene(f, None);
    let gs = GpuScene::upload(ctx, &s).unwrap();
    let a = gbuffer(&s, cpu.as_ref(), &cam, w, h);
    let (b, _) = stages::gbuffer(ctx, &gs, &cam, w, h).unwrap();
    (s, a, b)
}

#[test]
fn gbuffer_matches_the_cpu() {
    let Some(ctx) = gpu() else { return };
    let (w, h) = (48, 48);
    let (s, a, b) = both("teapot/cornell-box-teapot.gltf", &ctx, w, h);
    let (lo, hi) = s.bounds();
    let scale = (hi - lo).length();
    let mut bad = 0;
    for (i, (x, y)) in a.pixels.iter().zip(&b.pixels).enumerate() {
        let ok = x.prim == y.prim
            && (x.p() - y.p()).length() <= 1e-4 * scale
            && (x.n() - y.n()).length() <= 1e-4
            && x.material == y.material
            && ((x.footprint - y.footprint).abs() <= 1e-4 * x.footprint.abs().max(1e-6) || !x.hit())
            || x.hit() && y.hit() && (x.depth - y.depth).abs() <= 1e-4 * x.depth; // a tie: another triangle at the same distance
        if !ok {
            bad += 1;
            eprintln!("pixel {i}: cpu {x:?} gpu {y:?}");
        }
    }
    assert_eq!(bad, 0);
}

#[test]
fn the_builds_gbuffer_from_gpu_hits_is_the_cpus_wherever_they_hit_the_same_triangle() {
    // GpuBackend::gbuffer: the GPU traces, gbuffer::from_hits evaluates the pixels by the CPU's rule; so a pixel
    // differs only where the casters picked different triangles, which happens only at ties (the same point on an
    // edge shared by two faces: the diagonal pixels of these symmetric rooms look exactly into their corners)
    let Some(ctx) = gpu() else { return };
    for f in [
        "stability/indirect-only.gltf",
        "stability/skylight.gltf",
        "stability/thin-slats.gltf",
        "cornell-box/cornell-box.gltf",
        "teapot/cornell-box-teapot.gltf",
    ] {
        let (w, h) = (64, 64);
        let (s, a, g) = both(f, &ctx, w, h);
        let cam = s.camera(None).unwrap();
        let hits: Vec<(u32, f32)> = g.pixels.iter().map(|p| (p.prim, p.depth)).collect();
        let b = irrcache::reference::gbuffer::from_hits(&s, &cam, w, h, &hits);
        let (lo, hi) = s.bounds();
        let scale = (hi - lo).length();
        let ties = a.pixels.iter().zip(&b.pixels).filter(|(x, y)| x.prim != y.prim).count();
        common::check_stage(
            Stage::Gbuffer,
            &format!("from_hits/{}", f.replace('/', "_")),
            &a.pixels,
            &b.pixels,
            0,
            |x, y| {
                if x.prim == y.prim {
                    bytemuck::bytes_of(x) == bytemuck::bytes_of(y)
                } else {
                    x.hit() && y.hit() && (x.p() - y.p()).length() <= 1e-5 * scale
                }
            },
        );
        // a tie changes the face, never the point (the rule above), and stays rare: 0-44 of 4096 pixels here
        assert!(ties * 50 <= a.pixels.len(), "{f}: {ties} ties of {} pixels", a.pixels.len());
    }
}
