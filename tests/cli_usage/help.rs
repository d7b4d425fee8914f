//! Help text on every flag and argument, and what --version names.
use super::*;

/// Every argument of every subcommand, by path, without help text.
fn missing_help(cmd: &clap::Command, path: &str, out: &mut Vec<String>) {
    for a in cmd.get_arguments() {
        let id = a.get_id().as_str();
        if id == "help" || id == "version" {
            continue;
        }
        if a.get_help().is_none_or(|h| h.to_string().trim().is_empty()) {
            out.push(format!("{path} {id}"));
        }
    }
    for s in cmd.get_subcommands() {
        if s.get_about().is_none() {
            out.push(format!("{path} {} (the subcommand itself)", s.get_name()));
        }
        missing_help(s, &format!("{path} {}", s.get_name()), out);
    }
}

#[test]
fn every_flag_and_argument_has_help() {
    let cmd = irrcache::cli::Cli::command();
    cmd.clone().debug_assert();
    let mut missing = Vec::new();
    missing_help(&cmd, "irrcache", &mut missing);
    assert!(missing.is_empty(), "arguments without help text: {missing:#?}");
    // `render --help` lists what a user needs, at most 30 flags, under headings; the parameters are keys of one
    // config (docs/parameters.md), reached through --preset, --config and --set
    let o = irrcache().args(["render", "--help"]).output().unwrap();
    assert!(o.status.success());
    let h = String::from_utf8_lossy(&o.stdout);
    let flags = h.lines().filter(|l| l.trim_start().starts_with("--") || l.trim_start().starts_with("-h")).count()
        + h.lines().filter(|l| l.trim_start().starts_with("-q") || l.trim_start().starts_with("-o")).count();
    assert!((20..=30).contains(&flags), "render --help lists {flags} flags:\n{h}");
    for heading in ["Irradiance cache (--method ic):", "Parameters (every one: docs/parameters.md"] {
        assert!(h.contains(heading), "no heading {heading:?} in render --help:\n{h}");
    }
    let p = h.find("Parameters (every one").unwrap();
    assert!(h[p..].contains("--set <KEY=VALUE>") && !h[..p].contains("--set"), "--set under its heading:\n{h}");
    assert!(!h.contains("--ic-accuracy") && !h.contains("--max-depth"), "no parameter has a flag of its own:\n{h}");
    assert!(h.contains("[default: 512]"), "defaults are shown:\n{h}");
}

#[test]
fn version_names_the_commit_the_features_and_the_libraries() {
    let o = irrcache().arg("--version").output().unwrap();
    assert!(o.status.success());
    let v = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(v.starts_with(&format!("irrcache {} (commit ", env!("CARGO_PKG_VERSION"))), "{v}");
    // the checkout's commit (CI builds a clone), as git names it
    let head = Command::new("git").args(["rev-parse", "--short=10", "HEAD"]).output().unwrap();
    let head = String::from_utf8_lossy(&head.stdout).trim().to_string();
    assert!(head.is_empty() || v.contains(&format!("commit {head};")), "{v} (HEAD {head})");
    // the default build's features and the versions of what it links, read from the libraries themselves
    assert!(v.contains("features embree, denoise"), "{v}");
    let version_of = |lib: &str| -> Vec<u32> {
        let rest = v.split(&format!("{lib} ")).nth(1).unwrap_or_else(|| panic!("{lib} missing: {v}"));
        rest.split([',', ')']).next().unwrap().split('.').map(|x| x.trim().parse().unwrap()).collect()
    };
    assert_eq!(version_of("Embree")[0], 4, "{v}");
    assert_eq!(version_of("OpenImageDenoise")[0], 2, "{v}");
    assert_eq!(text(&irrcache().arg("-V").output().unwrap()), v, "-V is --version");
}
