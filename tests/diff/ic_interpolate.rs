//! Stage `ic/interpolate` (gpu/src/ic/interpolate.rs + cache.rs, shaders/ic/interpolate.wgsl, lib/cache.wgsl):
//! lookups within 1e-4 relative, coverage equal but for ≤ 1 pixel at the minimum weight; the resident cache after
//! insertion deltas is byte for byte a fresh upload.
use super::*;

#[test]
fn ic_lookups_on_the_gpu_match_the_cpu() {
    let Some(ctx) = gpu() else { return };
    let s = common::load("cornell-box/cornell-box.gltf");
    let cam = s.camera(None).unwrap();
    let b = irrcache::bench::lookups(
        &s,
        &cam,
        &irrcache::bench::LookupSetup {
            width: 48,
            height: 48,
            stride: 2,
            lookups: 5000,
            rays: 128,
            caster: CasterKind::default_kind(),
        },
        Some(&ctx),
    )
    .unwrap();
    for r in &b.runs {
        let d = r.gpu_max_rel_diff.unwrap();
        assert!(d < 1e-4, "clamping {}: GPU lookups differ from the CPU's by {d}", r.validity_clamping);
        assert!(r.gpu_ns_per_lookup.unwrap() > 0.0);
    }
}

#[test]
fn the_resident_cache_takes_insertion_deltas_and_equals_a_fresh_upload() {
    // stage ic/interpolate's input on the GPU (gpu/src/ic/cache.rs): a cache synced after an insertion holds the
    // same bytes as one uploaded whole, writes only the new records (and what the clamps and the octree changed),
    // writes nothing when nothing changed, and grows its buffers when they fill
    use irrcache::reference::ic::{octree::OctNode, IcRecord, IrradianceCache};
    let Some(ctx) = gpu() else { return };
    let (_, _, _, _, built) = small_cornell_cache(6, 24, 24);
    let all = built.records.clone();
    assert!(all.len() >= 40, "{} records", all.len());
    let (k1, k2) = (all.len() / 3, 2 * all.len() / 3);
    let mut cache = IrradianceCache::new(built.params);
    cache.insert_evaluated(all[..k1].to_vec());
    let mut gc = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
    let size = std::mem::size_of::<IcRecord>() as u64;
    let device_equals = |gc: &stages::GpuCache, cache: &IrradianceCache| {
        let [r, n, f, _] = gc.buffers();
        let recs: Vec<IcRecord> = ctx.read(r, cache.records.len()).unwrap();
        let nodes: Vec<OctNode> = ctx.read(n, cache.octree.nodes.len()).unwrap();
        let refs: Vec<u32> = ctx.read(f, cache.octree.refs.len()).unwrap();
        bytemuck::cast_slice::<IcRecord, u8>(&recs) == bytemuck::cast_slice::<IcRecord, u8>(&cache.records)
            && bytemuck::cast_slice::<OctNode, u8>(&nodes) == bytemuck::cast_slice::<OctNode, u8>(&cache.octree.nodes)
            && refs == cache.octree.refs
    };
    assert!(device_equals(&gc, &cache));
    // the first insertion after the upload: at least the new records, less than the whole cache again
    cache.insert_evaluated(all[k1..k2].to_vec());
    let st = gc.sync(&ctx, &cache).unwrap();
    let whole = cache.records.len() as u64 * size
        + std::mem::size_of_val(cache.octree.nodes.as_slice()) as u64
        + 4 * cache.octree.refs.len() as u64;
    eprintln!("sync of {} new records: {st:?}; a whole upload is {whole} bytes", k2 - k1);
    assert!(st.bytes >= (k2 - k1) as u64 * size && st.bytes < whole, "{st:?}");
    assert_eq!(gc.records(), k2);
    assert!(device_equals(&gc, &cache), "the synced cache differs from the host's");
    assert_eq!(gc.sync(&ctx, &cache).unwrap().bytes, 0, "nothing changed, nothing written");
    // the lookups through the synced cache are those through a fresh upload, bit for bit
    cache.insert_evaluated(all[k2..].to_vec());
    gc.sync(&ctx, &cache).unwrap();
    let fresh = stages::GpuCache::upload(&ctx, Some(&cache)).unwrap();
    let q: Vec<(Vec3, Vec3)> = all.iter().step_by(3).map(|r| (r.p() + Vec3::splat(0.01), r.n())).collect();
    let (a, _) = stages::ic_lookups(&ctx, &gc, &q, 1).unwrap();
    let (b, _) = stages::ic_lookups(&ctx, &fresh, &q, 1).unwrap();
    assert!(a.iter().zip(&b).all(|(x, y)| bytemuck::bytes_of(x) == bytemuck::bytes_of(y)));
    // a cache past the buffer's capacity grows it (a new bind group) and still matches
    while cache.records.len() <= gc.record_capacity() {
        cache.insert_evaluated(all.clone());
    }
    let st = gc.sync(&ctx, &cache).unwrap();
    assert!(st.grown > 0, "{st:?}");
    assert!(device_equals(&gc, &cache));
    assert!(a.iter().filter(|v| v[3] > 0.0).count() * 2 > q.len(), "the lookups find records");
}
