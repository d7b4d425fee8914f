use super::{pt_time_for_psnr, run_clock_table, schedule, time_for_flip, vs_denoised_table, IcRung, Run, Rung};

#[test]
fn ic_runs_are_read_off_the_denoised_ladder() {
    let run = |method: &str, seconds: f64, psnr: f64, flip: f64| Run {
        method: method.into(),
        setting: format!("{method} {seconds}"),
        seconds,
        seconds_build: 0.0,
        seconds_render: seconds,
        spp_mean: 1.0,
        psnr_linear: psnr,
        psnr_linear_corrected: psnr,
        psnr_srgb8: psnr,
        flip,
        rel_mse: 0.1,
        sq_error_hdr: 1.0,
        sq_error_png: 1.0,
        records: None,
        samples_per_record: None,
        rays_per_second: 1.0,
        samples_per_second: 1.0,
        insert_share: None,
        breakdown: None,
        baseline_seconds_same_psnr: None,
        baseline_extrapolated: None,
        acceleration: None,
        baseline_seconds_same_flip: None,
        acceleration_flip: None,
        order: 0,
        cpu_seconds: None,
        steal: None,
        bias: None,
        progressive: None,
    };
    let mut runs = vec![
        run("pt", 1.0, 20.0, 0.2),
        run("pt+oidn", 1.0, 30.0, 0.10),
        run("pt+oidn", 4.0, 40.0, 0.05),
        run("ic", 1.0, 35.0, 0.075),
        run("ic", 2.0, 45.0, 0.2),
        run("ic+oidn", 2.0, 45.0, 0.2),
    ];
    runs[3].bias = Some(0.0025);
    let t = vs_denoised_table(&runs);
    // 35 dB and FLIP 0.075 are half way along the ladder in log time: 2 s, twice the IC's 1 s
    assert!(t.contains("| ic 1 | 1.000 | 35.00 | 0.0750 | +0.25 % | 2.00 | 2.00× | 2.00 | 2.00× |"), "{t}");
    // above the ladder's PSNR: a lower bound; worse than its first FLIP: an upper bound
    assert!(t.contains("| ic 2 | 2.000 | 45.00 | 0.2000 |  | > 4.00 | > 2.00× | < 1.00 | < 0.50× |"), "{t}");
    assert!(!t.contains("ic+oidn"), "only the plain IC runs, and a gather's denoised one: {t}");
    let mut g = run("ic+oidn", 1.0, 35.0, 0.075);
    g.setting = "time 1 s, gather 1".into();
    runs.push(g);
    assert!(
        vs_denoised_table(&runs).contains("| time 1 s, gather 1 + OIDN | 1.000 | 35.00 | 0.0750 |  | 2.00 | 2.00× |"),
        "a gather's denoised image is compared"
    );
    assert_eq!(vs_denoised_table(&runs[..1]), "", "no ladder, no table");
    // the verdict names the best run by each measure, and says who wins
    let v = super::vs_denoised_verdict(&super::vs_denoised_rows(&runs)).unwrap();
    assert!(v.contains("by FLIP the best IC run, ic 1, reaches its FLIP 2.00× sooner"), "{v}");
    assert!(v.contains("by PSNR the best, ic 1, reaches its PSNR 2.00× sooner"), "{v}");
    assert!(vs_denoised_table(&runs).contains(&v), "the table carries the verdict");
    let losing = vec![run("pt+oidn", 1.0, 30.0, 0.10), run("pt+oidn", 4.0, 40.0, 0.05), run("ic", 4.0, 35.0, 0.075)];
    let v = super::vs_denoised_verdict(&super::vs_denoised_rows(&losing)).unwrap();
    assert!(v.contains("0.50× later (PT + OIDN wins)"), "{v}");
    assert!(super::vs_denoised_verdict(&super::vs_denoised_rows(&runs[..1])).is_none());
}

#[test]
fn rungs_run_interleaved_and_the_clock_table_warns_of_steal() {
    let (a, b) = (IcRung::new(0.2, 16), IcRung::new(0.1, 64));
    assert_eq!(schedule(&[4, 16, 64], &[a, b]), [Rung::Pt(4), Rung::Ic(a), Rung::Pt(16), Rung::Ic(b), Rung::Pt(64)]);
    assert_eq!(schedule(&[4], &[a, b]), [Rung::Pt(4), Rung::Ic(a), Rung::Ic(b)]);
    assert_eq!(schedule(&[], &[]), []);
    let run = |method: &str, order: usize, steal: Option<f64>| Run {
        method: method.into(),
        setting: format!("s{order}"),
        seconds: 2.0,
        seconds_build: 0.0,
        seconds_render: 2.0,
        spp_mean: 1.0,
        psnr_linear: 30.0,
        psnr_linear_corrected: 30.0,
        psnr_srgb8: 30.0,
        flip: 0.1,
        rel_mse: 0.1,
        sq_error_hdr: 1.0,
        sq_error_png: 1.0,
        records: None,
        samples_per_record: None,
        rays_per_second: 1.0,
        samples_per_second: 1.0,
        insert_share: None,
        breakdown: None,
        baseline_seconds_same_psnr: None,
        baseline_extrapolated: None,
        acceleration: None,
        baseline_seconds_same_flip: None,
        acceleration_flip: None,
        order,
        cpu_seconds: steal.map(|_| 3.0),
        steal,
        bias: None,
        progressive: None,
    };
    // listed by order, not by the report's PT-first order
    let t = run_clock_table(&[run("pt", 0, Some(0.01)), run("pt", 2, Some(0.02)), run("ic", 1, Some(0.0))]);
    let (p0, i1, p2) =
        (t.find("| 1 | pt | s0 |").unwrap(), t.find("| 2 | ic | s1 |").unwrap(), t.find("| 3 | pt | s2 |").unwrap());
    assert!(p0 < i1 && i1 < p2, "{t}");
    assert!(t.contains("| 1 | pt | s0 | 2.000 | 3.00 | 1.50 | 1.0 % |") && !t.contains("Steal reached"), "{t}");
    let t = run_clock_table(&[run("pt", 0, Some(0.12)), run("ic", 1, Some(0.3)), run("pt", 2, None)]);
    assert!(
        t.contains("**Steal reached 30 %** (during ic s1)") && t.contains("| 3 | pt | s2 | 2.000 |  |  |  |"),
        "{t}"
    );
}

#[test]
fn flip_time_is_read_off_the_ladder_and_never_extrapolated() {
    // (seconds, FLIP): FLIP falls with time
    let ladder = [(4.0, 0.03), (1.0, 0.05), (16.0, 0.02)];
    let t = time_for_flip(&ladder, 0.04).unwrap();
    assert!((t - 2.0).abs() < 1e-9, "halfway in FLIP between 1 s and 4 s: 2 s in log time ({t})");
    assert!((time_for_flip(&ladder, 0.02).unwrap() - 16.0).abs() < 1e-9);
    assert_eq!(time_for_flip(&ladder, 0.01), None, "better than the best rung: outside the ladder");
    assert_eq!(time_for_flip(&ladder, 0.06), None, "worse than the first rung");
    assert_eq!(time_for_flip(&ladder, f64::NAN), None);
}

#[test]
fn pt_time_is_read_off_the_ladder_and_extrapolated_from_its_nearest_end() {
    // (seconds, PSNR, spp): each 4× the time is +6 dB
    let ladder = [(1.0, 40.0, 16.0), (4.0, 46.0, 64.0), (16.0, 52.0, 256.0)];
    let (t, spp, extra) = pt_time_for_psnr(&ladder, 43.0).unwrap();
    assert!((t - 2.0).abs() < 1e-9 && (spp - 32.0).abs() < 1e-9 && !extra, "inside: log-time interpolation");
    let (t, _, extra) = pt_time_for_psnr(&ladder, 55.0).unwrap();
    assert!((t - 32.0).abs() < 0.1 && extra, "above: MSE ∝ 1/t from the top end ({t})");
    let (t, _, extra) = pt_time_for_psnr(&ladder, 37.0).unwrap();
    assert!((t - 0.5).abs() < 0.01 && extra, "below: from the bottom end, not the top ({t})");
}

/// A run with the given method, time and scores, every other field empty.
fn bare_run(method: &str, seconds: f64, psnr: f64, flip: f64) -> Run {
    Run {
        method: method.into(),
        setting: format!("{method} {seconds}"),
        seconds,
        seconds_build: 0.0,
        seconds_render: seconds,
        spp_mean: 1.0,
        psnr_linear: psnr,
        psnr_linear_corrected: psnr,
        psnr_srgb8: psnr,
        flip,
        rel_mse: 0.1,
        sq_error_hdr: 1.0,
        sq_error_png: 1.0,
        records: None,
        samples_per_record: None,
        rays_per_second: 1.0,
        samples_per_second: 1.0,
        insert_share: None,
        breakdown: None,
        baseline_seconds_same_psnr: None,
        baseline_extrapolated: None,
        acceleration: None,
        baseline_seconds_same_flip: None,
        acceleration_flip: None,
        order: 0,
        cpu_seconds: None,
        steal: None,
        bias: None,
        progressive: None,
    }
}

#[test]
fn progressive_rung_parses_labels_and_is_one_rung_of_the_schedule() {
    let parse = |s: &str| crate::cli::parse_ic_ladder(&[s.to_string()]);
    let p = parse("p32").unwrap()[0];
    assert_eq!(p, IcRung::progressive(32.0));
    assert!(p.progressive && p.time == Some(32.0) && p.refine.is_none() && p.gather.is_none());
    assert_eq!(parse("p0.5").unwrap()[0].time, Some(0.5));
    assert_eq!(p.label(), "p32", "the label is the form --ic takes");
    assert_eq!(serde_json::to_value(p).unwrap(), serde_json::json!("p32"), "report.json writes the label");
    assert!(!parse("t32").unwrap()[0].progressive, "a time rung is one image");
    for bad in ["p0", "pNaN", "pinf", "p-1", "p", "px", "p2:0.5", "p2:::1", "p1e7"] {
        let e = parse(bad).expect_err(bad).to_string();
        assert!(e.contains("--ic"), "{bad}: {e}");
    }
    // one progressive render is one rung, interleaved with PT's as any IC rung
    let (a, q) = (IcRung::new(0.2, 16), IcRung::progressive(8.0));
    assert_eq!(schedule(&[4, 16, 64], &[q, a]), [Rung::Pt(4), Rung::Ic(q), Rung::Pt(16), Rung::Ic(a), Rung::Pt(64)]);
    assert_eq!(super::progressive_setting(32.0, 3, 6), "progressive 32 s, image 3 of 6");
}

#[test]
fn a_progressive_rung_is_one_line_of_the_charts() {
    use super::types::Progressive;
    let img = |run: usize, image: usize, seconds: f64, psnr: f64| {
        let mut r = bare_run("ic", seconds, psnr, 0.1 / seconds);
        r.progressive = Some(Progressive { run, image, images: 3 });
        r
    };
    // images listed out of time order, a plain IC rung between them, and a second progressive rung
    let runs = vec![
        bare_run("pt", 1.0, 20.0, 0.2),
        bare_run("pt", 4.0, 26.0, 0.1),
        img(1, 2, 2.0, 31.0),
        bare_run("ic", 3.0, 33.0, 0.05),
        img(1, 1, 1.0, 30.0),
        img(1, 3, 4.0, 32.0),
        img(2, 1, 8.0, 35.0),
        bare_run("ic+oidn", 3.0, f64::NAN, 0.05),
    ];
    let s = super::charts::scene_series("S", &runs, false);
    let names: Vec<&str> = s.iter().map(|x| x.0.as_str()).collect();
    assert_eq!(names, ["S PT", "S IC", "S IC progressive", "S IC progressive 2"], "a line per method, then per rung");
    assert_eq!(s[1].1, [(3.0, 33.0)], "the plain IC rungs keep their line, without the progressive images");
    assert_eq!(s[2].1, [(1.0, 30.0), (2.0, 31.0), (4.0, 32.0)], "one run's images, joined in time order");
    assert_eq!(s[3].1, [(8.0, 35.0)]);
    // (by FLIP the IC + OIDN rung, whose PSNR was not finite, has its line)
    let f = super::charts::scene_series("S", &runs, true);
    assert_eq!(f[3].0, "S IC progressive");
    assert_eq!(f[3].1, [(1.0, 0.1), (2.0, 0.05), (4.0, 0.025)], "FLIP along the same times");
}

#[test]
fn chart_tick_labels_are_short_and_do_not_crowd_a_log_axis() {
    use super::charts::{log_tick, short_number};
    assert_eq!(short_number(0.30000000000000004), "0.3");
    assert_eq!(short_number(40.0), "40");
    assert_eq!(short_number(0.0352), "0.0352");
    assert_eq!(short_number(12.3456), "12.35");
    assert_eq!(short_number(0.0), "0");
    let ticks: Vec<String> = (1..=10).map(|k| log_tick(k as f64)).collect();
    assert_eq!(ticks, ["1", "2", "", "", "5", "", "", "", "", "10"]);
    assert_eq!(
        (log_tick(0.5), log_tick(20.0), log_tick(30.0), log_tick(0.0)),
        ("0.5".into(), "20".into(), "".into(), "".into())
    );
}
