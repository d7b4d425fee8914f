//! CPU-only checks of the build's selection stages on hand-made inputs: `ic/dither` (the deterministic F1 test per
//! level and the stochastic F2 test) and the world-space clustering (`ic/world`: Z-curve cuts that keep each box
//! under its size limit, distinct normals within a cluster). The GPU twins are compared against these functions in
//! `tests/diff/` (ic_discontinuity, ic_world); here the functions themselves are checked against what §3.2 says they do.
use irrcache::reference::{
    glam::Vec3,
    ic::{
        discontinuity::{Map, Pyramid},
        dither::{dither, DitherParams},
        world::{cluster, cluster_next, select_indices, Candidate, WorldParams},
    },
    rng::Rng,
    sampling::uniform_sphere,
};

fn map(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Map {
    let mut m = Map::new(w, h);
    for y in 0..h {
        for x in 0..w {
            m.data[(y * w + x) as usize] = f(x, y);
        }
    }
    m
}

#[test]
fn dither_f1_selects_the_centre_of_every_block_at_its_threshold() {
    // 32 × 16 pixels, levels 0..=3 (blocks of 1, 2, 4, 8 pixels); F2 off (density 0)
    let (w, h) = (32u32, 16u32);
    // level 0: one strong pixel; level 2: the left half of the blocks above 0.5; level 3: every block (threshold 0)
    let l0 = map(w, h, |x, y| if (x, y) == (5, 3) { 3.0 } else { 0.0 });
    let l1 = map(w / 2, h / 2, |_, _| 0.0);
    let l2 = map(w / 4, h / 4, |bx, _| if bx < 4 { 0.8 } else { 0.2 });
    let l3 = map(w / 8, h / 8, |_, _| 0.0);
    let pyr = Pyramid { levels: vec![l0, l1, l2, l3] };
    let blended = map(w, h, |_, _| 1.0);
    let p = DitherParams { thresholds: vec![2.0, 2.0, 0.5, 0.0], density: 0.0 };
    let all = vec![true; (w * h) as usize];
    let sel = dither(&pyr, &blended, &p, &all, 7, 0);
    let mut want: Vec<u32> = vec![3 * w + 5];
    // level 2 (4 × 4 blocks, centre at +2): blocks bx < 4
    for by in 0..h / 4 {
        for bx in 0..4 {
            want.push((by * 4 + 2) * w + bx * 4 + 2);
        }
    }
    // level 3 (8 × 8 blocks, centre at +4): all of them
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            want.push((by * 8 + 4) * w + bx * 8 + 4);
        }
    }
    want.sort_unstable();
    want.dedup();
    assert_eq!(sel, want, "F1: exactly the block centres whose level value reaches the level's threshold");
    // ineligible pixels (already covered, not visible) are never selected
    let mut elig = all.clone();
    elig[(3 * w + 5) as usize] = false;
    let sel2 = dither(&pyr, &blended, &p, &elig, 7, 0);
    assert_eq!(sel2.len(), want.len() - 1);
    assert!(!sel2.contains(&(3 * w + 5)));
}

#[test]
fn dither_f2_selects_in_proportion_to_the_blended_map() {
    // F1 off (thresholds above every value): pixel x is chosen with probability density · blended(x)
    let (w, h) = (128u32, 128u32);
    let pyr = Pyramid { levels: vec![map(w, h, |_, _| 0.0)] };
    let blended = map(w, h, |x, _| if x < 64 { 1.0 } else { 0.25 });
    let p = DitherParams { thresholds: vec![10.0], density: 0.2 };
    let all = vec![true; (w * h) as usize];
    let sel = dither(&pyr, &blended, &p, &all, 3, 1);
    let (left, right) = sel.iter().fold((0u32, 0u32), |(l, r), &i| if i % w < 64 { (l + 1, r) } else { (l, r + 1) });
    let n = (64 * h) as f64;
    // binomial: mean n·q, sd sqrt(n·q·(1 − q)); 5 sd bounds
    for (count, q) in [(left, 0.2), (right, 0.05)] {
        let (m, sd) = (n * q, (n * q * (1.0 - q)).sqrt());
        assert!((count as f64 - m).abs() < 5.0 * sd, "{count} selected where {m:.0} ± {sd:.0} expected");
    }
    // the same stream on every run; another pass draws other pixels
    assert_eq!(sel, dither(&pyr, &blended, &p, &all, 3, 1));
    let other = dither(&pyr, &blended, &p, &all, 3, 2);
    assert_ne!(sel, other, "pass is part of the random key");
}

fn candidates(n: u32, seed: u32) -> Vec<Candidate> {
    (0..n)
        .map(|i| {
            let mut r = Rng::new(seed, i, 0);
            // a few dense blobs, so that clusters hold many points
            let blob = (r.next_f32() * 5.0) as u32;
            let c = Vec3::new(blob as f32, (blob * 7 % 5) as f32, (blob * 3 % 5) as f32);
            let p = c + 0.05 * Vec3::new(r.next_f32(), r.next_f32(), r.next_f32());
            let nrm = uniform_sphere(r.next_2d());
            Candidate { pos: p.to_array(), footprint: 0.002 + 0.002 * r.next_f32(), normal: nrm.to_array(), key: i }
        })
        .collect()
}

#[test]
fn world_clusters_stay_within_their_box_and_are_cut_greedily() {
    let c = candidates(3000, 11);
    let wp = WorldParams { max_cluster: 64, ..WorldParams::default() };
    let cl = cluster(&c, &wp);
    // the Z-curve order is a permutation
    let mut seen = cl.order.clone();
    seen.sort_unstable();
    assert_eq!(seen, (0..c.len() as u32).collect::<Vec<_>>());
    assert_eq!((cl.starts[0], *cl.starts.last().unwrap()), (0, c.len() as u32));
    let mut sizes = vec![];
    for s in cl.starts.windows(2) {
        let (a, b) = (s[0] as usize, s[1] as usize);
        assert!(b > a, "empty cluster");
        let first = &c[cl.order[a] as usize];
        let limit = wp.cluster_px * first.footprint;
        let (mut lo, mut hi) = (first.p(), first.p());
        for &o in &cl.order[a..b] {
            lo = lo.min(c[o as usize].p());
            hi = hi.max(c[o as usize].p());
        }
        assert!(
            (hi - lo).max_element() <= limit,
            "cluster at {a}: box {} over the limit {limit}",
            (hi - lo).max_element()
        );
        assert!(b - a <= wp.max_cluster as usize);
        // greedy: the next point would break the box, or the cluster is full, or the order ends
        if b < c.len() && b - a < wp.max_cluster as usize {
            let p = c[cl.order[b] as usize].p();
            assert!((hi.max(p) - lo.min(p)).max_element() > limit, "cluster at {a} was cut before it had to be");
        }
        assert_eq!(cluster_next(&c, &cl.order, a, &wp), b);
        sizes.push(b - a);
    }
    assert!(sizes.iter().any(|&s| s > 4), "the test wants clusters of several points: {sizes:?}");
}

#[test]
fn world_selection_takes_distinct_normals_per_cluster() {
    let c = candidates(3000, 12);
    let wp = WorldParams { max_cluster: 64, per_cluster: 3, ..WorldParams::default() };
    let cl = cluster(&c, &wp);
    let chosen = select_indices(&c, &cl, &wp);
    let cos_max = wp.normal_angle_deg.to_radians().cos();
    let mut k = 0;
    for s in cl.starts.windows(2) {
        let members = &cl.order[s[0] as usize..s[1] as usize];
        let mine: Vec<u32> = chosen[k..].iter().take_while(|i| members.contains(i)).copied().collect();
        k += mine.len();
        assert!(
            !mine.is_empty() && mine.len() <= wp.per_cluster as usize,
            "cluster at {}: {} chosen",
            s[0],
            mine.len()
        );
        assert_eq!(mine[0], members[0], "a cluster's first point is always taken");
        for (i, a) in mine.iter().enumerate() {
            for b in &mine[i + 1..] {
                let d = c[*a as usize].n().dot(c[*b as usize].n());
                assert!(d < cos_max, "two chosen normals within {}°: cos {d}", wp.normal_angle_deg);
            }
        }
        // a cluster with room left took every member whose normal differs from all taken ones
        if mine.len() < wp.per_cluster as usize {
            for m in members.iter().filter(|m| !mine.contains(m)) {
                assert!(
                    mine.iter().any(|t| c[*t as usize].n().dot(c[*m as usize].n()) >= cos_max),
                    "member {m} has a distinct normal but was left out"
                );
            }
        }
    }
    assert_eq!(k, chosen.len(), "chosen indices come cluster by cluster, in cluster order");
}
