//! The config's unit tests: every key defined once, every range enforced, presets, `--set` and TOML.
use super::*;

fn leaves(c: &Config) -> Vec<String> {
    let mut out = Vec::new();
    flatten("", &serde_json::to_value(c).unwrap(), &mut out);
    out.into_iter().map(|(k, _)| k).collect()
}

#[test]
fn every_key_is_defined_once() {
    // (serde_json's maps are sorted, so the two lists are compared sorted; PARAMS keeps the docs' order)
    let keys = leaves(&Config::default());
    let mut defs: Vec<String> = PARAMS.iter().map(|d| d.key.to_string()).collect();
    defs.sort();
    let n = defs.len();
    defs.dedup();
    assert_eq!(defs.len(), n, "a key defined twice");
    assert_eq!(keys, defs, "PARAMS lists every key of Config, and only those");
}

#[test]
fn presets_are_valid_and_distinct() {
    for (name, _) in PRESETS {
        Config::preset(name).unwrap().validate().unwrap_or_else(|e| panic!("preset {name}: {e}"));
    }
    let paper = Config::preset("paper").unwrap();
    assert_eq!((paper.ic.accuracy, paper.ic.initial_rays, paper.ic.reuse_group), (0.1, 1024, 0));
    assert_ne!(Config::preset("gather").unwrap(), Config::default());
    assert!(Config::preset("fast").unwrap_err().to_string().contains("default, paper, gather"));
}

#[test]
fn every_range_is_enforced() {
    // for each numeric key: a value just outside its range is refused naming the key, the default passes
    for d in PARAMS {
        let outside = match d.range {
            Range::Int(_, hi) => Some(format!("{}", hi + 1)),
            Range::OneOf(_) => Some("3".into()),
            Range::Real { hi, .. } | Range::RealOrAuto { hi, .. } => Some(format!("{}", hi * 2.0 + 1.0)),
            Range::RealList { hi, .. } => Some(format!("{}", hi * 2.0)),
            Range::Word(_) => Some("nonsense".into()),
            Range::Bool => None,
        };
        let Some(outside) = outside else { continue };
        let mut c = Config::default();
        c.set(&format!("{}={outside}", d.key)).unwrap();
        let e = c.validate().expect_err(d.key).to_string();
        assert!(e.contains(d.key), "{e}");
    }
    Config::default().validate().unwrap();
}

#[test]
fn set_parses_each_type_and_names_mistakes() {
    let mut c = Config::default();
    c.set("ic.kappa=2").unwrap();
    c.set("ic.gradients=false").unwrap();
    c.set("ic.translational_scale=0.5").unwrap();
    c.set("build.geometry_dither.thresholds=0.1,0.2").unwrap();
    c.set("pt.caster=obvhs").unwrap();
    assert_eq!(c.ic.kappa, 2.0);
    assert!(!c.ic.gradients);
    assert_eq!(c.ic.translational_scale, Auto::Value(0.5));
    assert_eq!(c.build.geometry_dither.thresholds, vec![0.1, 0.2]);
    assert!(!c.build_params(0).ic.translational_fit);
    c.set("ic.translational_scale=auto").unwrap();
    assert!(c.build_params(0).ic.translational_fit);
    let e = c.set("ic.kapa=2").unwrap_err().to_string();
    assert!(e.contains("did you mean ic.kappa"), "{e}");
    assert!(c.set("ic.kappa=big").unwrap_err().to_string().contains("ic.kappa=big: expected a finite number"));
    assert!(c.set("ic.kappa=nan").unwrap_err().to_string().contains("ic.kappa=nan: expected a finite number"));
    assert!(c.set("build.geometry_dither.thresholds=0.5,inf").is_err());
    assert!(c.set("ic.clamp_k=2.5").is_err());
    assert!(c.set("kappa").unwrap_err().to_string().contains("KEY=VALUE"));
    assert_eq!(
        c.changed_from(&Config::default()),
        ["pt.caster", "ic.kappa", "ic.gradients", "build.geometry_dither.thresholds"]
    );
}

#[test]
fn toml_round_trips_and_refuses_unknown_keys() {
    let mut c = Config::preset("paper").unwrap();
    c.set("build.r_min_px=3").unwrap();
    let mut back = Config::default();
    back.overlay_toml(&c.to_toml(), "x.toml").unwrap();
    assert_eq!(back, c);
    let mut d = Config::default();
    d.overlay_toml("[ic]\nkappa = 3\n[final_render]\nlight_samples = 8\n", "f.toml").unwrap();
    assert_eq!((d.ic.kappa, d.final_render.light_samples), (3.0, 8));
    let e = d.overlay_toml("[ic]\nkapa = 3\n", "f.toml").unwrap_err().to_string();
    assert!(e.starts_with("f.toml: unknown parameter \"ic.kapa\""), "{e}");
    let e = d.overlay_toml("[ic]\nkappa = \"3\"\n", "f.toml").unwrap_err().to_string();
    assert!(e.contains("ic.kappa: expected a number"), "{e}");
    assert!(d.overlay_toml("[ic\n", "f.toml").unwrap_err().to_string().contains("not valid TOML"));
}

#[test]
fn the_rules_between_keys_hold() {
    let mut c = Config::preset("gather").unwrap();
    c.set("pt.max_diffuse_bounces=1").unwrap();
    assert!(c.validate().unwrap_err().to_string().contains("ic.gather=1 must be below"));
    let mut c = Config::default();
    c.set("build.r_max_px=0.5").unwrap();
    assert!(c.validate().unwrap_err().to_string().contains("build.r_max_px"));
}
