//! The same seed gives a bit-identical image at any thread count; another seed gives another image; the
//! adaptive and time budgets behave as documented.
mod common;
use irrcache::reference::{
    accel::CasterKind,
    pt::{Budget, PtParams},
};

fn render_with_threads(threads: usize, seed: u32) -> Vec<[u32; 3]> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let s = common::load("cornell-box/cornell-box.gltf");
        let out = common::render(
            &s,
            24,
            24,
            Budget::Spp(4),
            PtParams { seed, ..Default::default() },
            CasterKind::default_kind(),
        );
        out.image.data.iter().map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]).collect()
    })
}

#[test]
fn bit_identical_at_any_thread_count() {
    let a = render_with_threads(1, 7);
    let b = render_with_threads(2, 7);
    let c = render_with_threads(3, 7);
    assert!(a == b && b == c, "images differ between thread counts");
    assert_ne!(a, render_with_threads(2, 8), "a different seed must give a different image");
}

#[test]
fn embree_and_obvhs_give_the_same_image() {
    // same rays, same hits (up to ties) -> the same samples; allow rare tie-driven differences
    let s = common::load("cornell-box/cornell-box.gltf");
    let a = common::render(&s, 24, 24, Budget::Spp(4), PtParams::default(), CasterKind::default_kind());
    let b = common::render(&s, 24, 24, Budget::Spp(4), PtParams::default(), CasterKind::Obvhs);
    let close = a
        .image
        .data
        .iter()
        .zip(&b.image.data)
        .filter(|(x, y)| (**x - **y).abs().max_element() <= 1e-3 * x.max_element().max(1e-3))
        .count();
    assert!(close as f32 >= 0.99 * a.image.data.len() as f32, "{close} of {} pixels agree", a.image.data.len());
}

#[test]
fn adaptive_budget_stops_converged_pixels_early() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let out = common::render(
        &s,
        16,
        16,
        Budget::Accuracy { accuracy: 0.05, min_spp: 16, max_spp: 2048 },
        PtParams::default(),
        CasterKind::default_kind(),
    );
    let st = &out.stats;
    assert!(st.spp_min >= 16 && st.spp_max <= 2048);
    assert!(st.spp_min < st.spp_max, "all pixels took the same spp ({}), nothing adaptive happened", st.spp_min);
    // pixels that stopped before the cap met the target: relative standard error of luminance <= ~5 %
    let mut bad = 0;
    let mut checked = 0;
    for (i, &n) in out.spp.iter().enumerate() {
        let m = out.image.data[i];
        let lum = 0.2126 * m.x + 0.7152 * m.y + 0.0722 * m.z;
        if n < 2048 && lum > 1e-2 {
            checked += 1;
            let v = out.variance.data[i];
            let se = 0.2126 * v.x.sqrt() + 0.7152 * v.y.sqrt() + 0.0722 * v.z.sqrt();
            if se > 0.06 * lum {
                bad += 1;
            }
        }
    }
    assert!(checked > 50 && bad <= checked / 20, "{bad} of {checked} early-stopped pixels are above the target");
}

#[test]
fn time_budget_renders_progressively_and_stops() {
    let s = common::load("cornell-box/cornell-box.gltf");
    let t = std::time::Instant::now();
    let out = common::render(
        &s,
        32,
        32,
        Budget::Time { seconds: 0.3, max_spp: 1 << 20 },
        PtParams::default(),
        CasterKind::default_kind(),
    );
    let el = t.elapsed().as_secs_f64();
    assert!(
        out.stats.spp_min >= 1 && out.stats.spp_min == out.stats.spp_max,
        "every pixel gets the same number of passes"
    );
    assert!(el < 5.0, "a 0.3 s budget took {el} s");
    let capped = common::render(
        &s,
        8,
        8,
        Budget::Time { seconds: 30.0, max_spp: 3 },
        PtParams::default(),
        CasterKind::default_kind(),
    );
    assert_eq!(capped.stats.spp_max, 3, "max_spp caps a time budget");
}

#[test]
fn stratified_first_vertex_converges_faster_and_stays_unbiased() {
    // the same Cornell box at 16 spp with the first vertex stratified (rng::qmc) and independent, against a
    // 1024-spp independent reference: the stratified image has the smaller error, and both have its mean
    let s = common::load("cornell-box/cornell-box.gltf");
    let r = |spp: u32, stratified: bool, seed: u32| {
        common::render(
            &s,
            32,
            32,
            Budget::Spp(spp),
            PtParams { seed, stratified, ..Default::default() },
            CasterKind::default_kind(),
        )
        .image
    };
    let reference = r(1024, false, 11);
    let mse = |a: &irrcache::reference::image::Image| {
        a.data.iter().zip(&reference.data).map(|(x, y)| (*x - *y).length_squared() as f64).sum::<f64>()
            / a.data.len() as f64
    };
    let mean = |a: &irrcache::reference::image::Image| {
        a.data.iter().map(|x| (x.x + x.y + x.z) as f64).sum::<f64>() / a.data.len() as f64
    };
    let (q, i) = (r(16, true, 1), r(16, false, 1));
    let (mq, mi) = (mse(&q), mse(&i));
    eprintln!("16 spp MSE: stratified {mq:.3e}, independent {mi:.3e} ({:.2}x)", mi / mq);
    assert!(mq < 0.7 * mi, "stratification must cut the error: {mq:.3e} vs {mi:.3e}");
    // unbiased: at 256 spp the stratified image's mean is the reference's (16-spp means still carry fireflies)
    let (m, mq256) = (mean(&reference), mean(&r(256, true, 2)));
    assert!((mq256 - m).abs() < 0.01 * m, "stratified image mean {mq256} vs reference {m}");
}
