//! The default config against the library's defaults, and docs/parameters.md generated from the definitions.

#[test]
fn the_default_config_is_the_library_defaults_with_two_exceptions() {
    // `render --method ic` with no parameter builds with BuildParams::default() and renders with
    // FinalParams::default(), but for path reuse and the brightness weighting of the record density: the library's
    // are 0, the paper's plain evaluation and relative criteria (what the closed-form and stage tests are written
    // for), and the config's are record::REUSE_GROUP and record::BRIGHTNESS on both backends
    use clap::Parser;
    use irrcache::cli::{Cli, Cmd};
    use irrcache::reference::ic::{build::BuildParams, primary::FinalParams, record, refine};
    let options = |args: &[&str]| {
        let cli = Cli::try_parse_from(["irrcache", "render", "--method", "ic"].iter().chain(args)).unwrap();
        let Cmd::Render(r) = cli.cmd else { panic!("not a render") };
        r.ic.options(&r.config.resolve().unwrap(), 0)
    };
    // the cache is the default method
    let cli = Cli::try_parse_from(["irrcache", "render"]).unwrap();
    let Cmd::Render(r) = cli.cmd else { panic!("not a render") };
    assert_eq!(r.method, irrcache::render::Method::Ic);
    let o = options(&[]);
    let mut want = BuildParams::default();
    want.ic.reuse_group = record::REUSE_GROUP;
    want.ic.brightness = record::BRIGHTNESS;
    assert_eq!(o.build, want);
    assert!(want.ic.reuse_group > 1 && BuildParams::default().ic.reuse_group == 0);
    assert!(want.ic.brightness > 0.0 && BuildParams::default().ic.brightness == 0.0);
    assert_eq!(format!("{:?}", o.final_params), format!("{:?}", FinalParams::default()));
    assert_eq!(
        (o.build_share, o.refine_share, o.densify_share, o.translational_scale),
        (irrcache::reference::ic::build::TIME_BUILD_SHARE, refine::REFINE_SHARE, refine::DENSIFY_SHARE, None)
    );
    // the gather preset: 128-ray records, no refinement, the build stopped sooner under --time
    let g = options(&["--preset", "gather"]);
    assert_eq!((g.build.ic.gather, g.build.ic.initial_rays, g.refine_share), (1, record::GATHER_FIRST_ROUND_RAYS, 0.0));
    assert_eq!(g.build_share, irrcache::reference::ic::build::GATHER_BUILD_SHARE);
    assert_eq!(BuildParams { ic: want.ic, ..g.build.clone() }, want, "the gather preset changes only the records");
}

#[test]
fn the_parameter_reference_is_generated_from_the_definitions() {
    // docs/parameters.md is `irrcache config --markdown`; every key is in it, with its default
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/parameters.md")).unwrap();
    let generated = irrcache::reference::config::Config::reference_table();
    assert_eq!(
        committed.trim_end(),
        generated.trim_end(),
        "docs/parameters.md is stale: irrcache config --markdown > docs/parameters.md"
    );
    let d = irrcache::reference::config::Config::default();
    for p in irrcache::reference::config::PARAMS {
        let row = committed
            .lines()
            .find(|l| l.starts_with(&format!("| `{}` |", p.key)))
            .unwrap_or_else(|| panic!("{} missing", p.key));
        assert!(row.contains(&format!("| {} |", d.value_text(p.key).unwrap())), "{row}");
    }
}
