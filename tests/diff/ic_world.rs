//! Stage `ic/world` (gpu/src/ic/world.rs, shaders/ic/world.wgsl) against `reference::ic::world`, phase by phase on the CPU's inputs, then chained.
//! Rules:
//! - radix sort, scan: exact (keys, values, stability);
//! - candidates (appended in any order, compared after the canonical sort by path key): the same paths give
//!   candidates on ≥ 99 % of keys (a lookup weight at the threshold or a grazing ray may flip one), positions
//!   and normals within 1e-4 of the scene size, footprints within 1e-4 relative;
//! - Morton order: exact (same frame, exact quantization, stable sort = the CPU's (code, index) order);
//! - cluster starts: exact (min/max/subtract only);
//! - distinct-normal selection: exact, except a candidate whose normal's dot with a taken one is within 1e-6 of
//!   the threshold (a fused multiply-add on the GPU may round it to the other side) — counted, and none occur here;
//! - the chained stage: exactly the CPU's clustering and selection of the GPU's own candidates.
use super::*;
use irrcache::reference::ic::{
    build::{create_ic, BuildParams},
    world::{self, Candidate, WorldParams},
    PassKey, View,
};
use irrcache::reference::{lights::Lights, pt::PtContext};
use irrcache_gpu::{ic::world::World, stages::GpuCache};

struct Setup {
    scene: irrcache::reference::scene::Scene,
    cam: irrcache::reference::scene::Camera,
}

/// A scene and a cache from the first (geometry) pass, so a world-space pass has both hits and misses.
fn with_cache(
    f: &str,
    w: u32,
    h: u32,
    test: impl FnOnce(&Setup, &PtContext, &irrcache::reference::ic::IrradianceCache),
) {
    let s = common::load(f);
    let c = accel::build(&s, CasterKind::default_kind()).unwrap();
    let l = Lights::new(&s);
    let cam = s.camera(None).unwrap();
    let pctx = PtContext { scene: &s, lights: &l, caster: c.as_ref(), params: PtParams::default(), cache: None };
    let mut bp = BuildParams { max_passes: 0, ..Default::default() };
    bp.ic.initial_rays = 128;
    bp.ic.max_round_rays = 128;
    let (cache, _, _) = create_ic(&pctx, View::new(&cam, w, h), &bp, None, &());
    let st = Setup { scene: s.clone(), cam };
    test(&st, &pctx, &cache);
}

#[test]
fn candidates_match_the_cpu() {
    let Some(ctx) = gpu() else { return };
    // and for a final gather (the eye paths take one diffuse bounce first): the Cornell box and the glossy floor
    for (f, gather) in [
        ("cornell-box/cornell-box.gltf", 0),
        ("teapot/cornell-box-teapot.gltf", 0),
        ("stability/glossy-floor.gltf", 0),
        ("cornell-box/cornell-box.gltf", 1),
        ("stability/glossy-floor.gltf", 1),
    ] {
        with_cache(f, 48, 40, |st, pctx, cache| {
            let mut cache = cache.clone();
            cache.params.gather = gather;
            let cache = &cache;
            let f = format!("{f} (gather {gather})");
            let wp = WorldParams { paths_per_pixel: 1.0, ..Default::default() };
            let cpu = world::candidates(
                pctx,
                cache,
                View { cam: &st.cam, width: 48, height: 40 },
                &wp,
                PassKey { seed: 7, pass: 1 },
            );
            let gs = GpuScene::upload(&ctx, &st.scene).unwrap();
            let gc = GpuCache::upload(&ctx, Some(cache)).unwrap();
            let wgpu_ = World::new(&ctx, Some(&gs), Some(&gc)).unwrap();
            let g = wgpu_
                .candidates(
                    View { cam: &st.cam, width: 48, height: 40 },
                    &wp,
                    pctx.params.max_depth,
                    gather,
                    PassKey { seed: 7, pass: 1 },
                )
                .unwrap();
            assert!(g.windows(2).all(|p| p[0].key < p[1].key), "{f}: GPU candidates are not in canonical order");
            assert!(
                cpu.len() > 20 && cpu.len() < 48 * 40,
                "{f}: the test wants hits and misses ({} candidates)",
                cpu.len()
            );
            let size = (st.scene.bounds().1 - st.scene.bounds().0).max_element();
            let (mut both, mut close) = (0, 0);
            let (mut i, mut j) = (0, 0);
            while i < cpu.len() && j < g.len() {
                if cpu[i].key == g[j].key {
                    both += 1;
                    let (a, b) = (&cpu[i], &g[j]);
                    if (a.p() - b.p()).length() <= 1e-4 * size
                        && (a.n() - b.n()).length() <= 1e-4
                        && (a.footprint - b.footprint).abs() <= 1e-4 * a.footprint
                    {
                        close += 1;
                    }
                    i += 1;
                    j += 1;
                } else if cpu[i].key < g[j].key {
                    i += 1;
                } else {
                    j += 1;
                }
            }
            let union = cpu.len() + g.len() - both;
            eprintln!(
                "{f}: {} CPU / {} GPU candidates, {both} on the same paths, {close} of them close",
                cpu.len(),
                g.len()
            );
            if both * 100 < 99 * union || close != both {
                common::compare(&common::at(Stage::World, "candidates"), &cpu, &g, |a, b| {
                    a.key == b.key && (a.p() - b.p()).length() <= 1e-4 * size
                });
            }
            assert!(both * 100 >= 99 * union, "{f}: only {both} of {union} candidate paths agree");
            assert_eq!(close, both, "{f}: matched candidates differ in position, normal or footprint");
        });
    }
}

/// Candidates of a Cornell-corner-like cloud: three walls meeting, dense near the corner, plus far scattered ones.
fn synthetic(n: u32) -> Vec<Candidate> {
    (0..n)
        .map(|i| {
            let mut r = Rng::new(5, i, 0);
            let (u, v) = (r.next_f32(), r.next_f32());
            let wall = i % 3;
            let (p, nn) = match wall {
                0 => (Vec3::new(u, v, 0.0), Vec3::Z),
                1 => (Vec3::new(0.0, u, v), Vec3::X),
                _ => (Vec3::new(u, 0.0, v), Vec3::Y),
            };
            let p = if i % 10 == 0 { p * 8.0 } else { p * (0.05 + 0.2 * r.next_f32()) };
            Candidate { pos: p.to_array(), footprint: 0.002 + 0.01 * r.next_f32(), normal: nn.to_array(), key: i }
        })
        .collect()
}

#[test]
fn morton_order_clusters_and_selection_match_the_cpu_exactly() {
    let Some(ctx) = gpu() else { return };
    let w = World::new(&ctx, None, None).unwrap();
    let mut cases: Vec<(String, Vec<Candidate>, WorldParams)> = vec![
        ("synthetic-3000".into(), synthetic(3000), WorldParams::default()),
        // a low member cap: long chains of short clusters exercise every pointer-jumping level
        (
            "synthetic-cap4".into(),
            synthetic(20_000),
            WorldParams { max_cluster: 4, cluster_px: 40.0, ..Default::default() },
        ),
        ("synthetic-1".into(), synthetic(1), WorldParams::default()),
    ];
    with_cache("teapot/cornell-box-teapot.gltf", 48, 40, |st, pctx, cache| {
        let wp = WorldParams { paths_per_pixel: 1.0, ..Default::default() };
        cases.push((
            "teapot".into(),
            world::candidates(
                pctx,
                cache,
                View { cam: &st.cam, width: 48, height: 40 },
                &wp,
                PassKey { seed: 7, pass: 1 },
            ),
            wp,
        ));
    });
    for (name, c, wp) in &cases {
        let order = world::sort_order(c);
        let g_order = w.sort_order(c).unwrap();
        common::check_stage(Stage::World, &format!("morton/{name}"), &order, &g_order, 0, |a, b| a == b);
        let starts = world::cluster_starts(c, &order, wp);
        let g_starts = w.cluster_starts(c, &order, wp).unwrap();
        common::check_stage(Stage::World, &format!("cluster/{name}"), &starts, &g_starts, 0, |a, b| a == b);
        let cl = world::Clusters { order: order.clone(), starts: starts.clone() };
        let chosen: Vec<Candidate> = world::select_indices(c, &cl, wp).into_iter().map(|i| c[i as usize]).collect();
        let g_chosen = w.select_from(c, &order, &starts, wp).unwrap();
        common::check_stage(Stage::World, &format!("select/{name}"), &chosen, &g_chosen, 0, |a, b| a == b);
        eprintln!("{name}: {} candidates, {} clusters, {} chosen", c.len(), starts.len() - 1, chosen.len());
        if name == "synthetic-cap4" {
            assert!(starts.len() > 4000, "the cap must cut the chain into many clusters");
        }
        if name.starts_with("synthetic-3") {
            // the corner cluster keeps one candidate per wall
            assert!(chosen.len() > starts.len() - 1, "distinct normals: some clusters keep several candidates");
        }
    }
}

#[test]
fn the_chained_world_stage_equals_the_cpu_stages_on_its_candidates() {
    let Some(ctx) = gpu() else { return };
    with_cache("cornell-box/cornell-box.gltf", 48, 40, |st, pctx, cache| {
        let wp = WorldParams { paths_per_pixel: 3.0, cluster_px: 1.0, ..Default::default() };
        let gs = GpuScene::upload(&ctx, &st.scene).unwrap();
        let gc = GpuCache::upload(&ctx, Some(cache)).unwrap();
        let w = World::new(&ctx, Some(&gs), Some(&gc)).unwrap();
        let (view, key) = (View { cam: &st.cam, width: 48, height: 40 }, PassKey { seed: 3, pass: 2 });
        let cands = w.candidates(view, &wp, pctx.params.max_depth, cache.params.gather, key).unwrap();
        let (chosen, stats) = w.run_pass(view, &wp, pctx.params.max_depth, cache.params.gather, key).unwrap();
        let cl = world::cluster(&cands, &wp);
        let cpu: Vec<Candidate> =
            world::select_indices(&cands, &cl, &wp).into_iter().map(|i| cands[i as usize]).collect();
        eprintln!("chained: {} candidates, {} clusters, {} chosen", stats.candidates, stats.clusters, chosen.len());
        assert_eq!(stats.candidates, cands.len());
        assert_eq!(stats.clusters, cl.starts.len() - 1);
        common::check_stage(Stage::World, "chained", &cpu, &chosen, 0, |a, b| a == b);
        assert!(chosen.len() >= 10);
        // the CPU's own stage on the same cache agrees statistically (its candidates differ by rounding only)
        let full = world::world_stage(pctx, cache, view, &wp, key);
        let d = (full.candidates as f64 - cands.len() as f64).abs() / full.candidates as f64;
        assert!(d < 0.02, "CPU {} vs GPU {} candidates", full.candidates, cands.len());
    });
}
