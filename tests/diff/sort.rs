//! Stage `sort` (gpu/src/sort.rs, shaders/sort.wgsl): the radix sort and scan, exact (keys, values, stability).
use super::*;
use irrcache_gpu::sort;

#[test]
fn radix_sort_is_exact_and_stable() {
    let Some(ctx) = gpu() else { return };
    for (n, bits) in [(1usize, 4u32), (255, 8), (257, 30), (70_001, 30), (5000, 3)] {
        let keys: Vec<u32> =
            (0..n as u32).map(|i| Rng::new(1, i, bits).next_u32() & ((1u64 << bits) - 1) as u32).collect();
        let vals: Vec<u32> = (0..n as u32).collect();
        let (gk, gv) = sort::sort_pairs(&ctx, &keys, &vals, bits).unwrap();
        let mut cpu: Vec<(u32, u32)> = keys.iter().copied().zip(vals.iter().copied()).collect();
        cpu.sort(); // (key, index): what a stable sort gives
        let (ck, cv): (Vec<u32>, Vec<u32>) = cpu.into_iter().unzip();
        common::check_stage(Stage::Sort, &format!("{n}"), &ck, &gk, 0, |a, b| a == b);
        common::check_stage(Stage::Sort, &format!("{n}"), &cv, &gv, 0, |a, b| a == b);
    }
}

#[test]
fn exclusive_scan_is_exact() {
    let Some(ctx) = gpu() else { return };
    for n in [1usize, 100, 256, 257, 100_000] {
        let v: Vec<u32> = (0..n as u32).map(|i| Rng::new(2, i, 0).next_u32() % 7).collect();
        let (g, total) = sort::exclusive_scan(&ctx, &v).unwrap();
        let mut run = 0;
        let cpu: Vec<u32> = v
            .iter()
            .map(|&x| {
                let r = run;
                run += x;
                r
            })
            .collect();
        common::check_stage(Stage::Sort, &format!("scan/{n}"), &cpu, &g, 0, |a, b| a == b);
        assert_eq!(total, run);
    }
}
