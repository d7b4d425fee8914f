//! Executables and tests of this package link Embree through irrcache-reference: give them an rpath to the
//! directory that package's build script found (exported as DEP_IRRCACHE_EMBREE_LIBDIR).
fn main() {
    // the commit `irrcache --version` names (a checkout without git: "unknown")
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    println!(
        "cargo:rustc-env=IRRCACHE_GIT_COMMIT={}",
        git(&["rev-parse", "--short=10", "HEAD"]).unwrap_or("unknown".into())
    );
    if let Some(head) = git(&["rev-parse", "--git-path", "HEAD"]) {
        println!("cargo:rerun-if-changed={head}");
    }
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]).and_then(|r| git(&["rev-parse", "--git-path", &r])) {
        println!("cargo:rerun-if-changed={r}");
    }
    println!("cargo:rerun-if-env-changed=DEP_IRRCACHE_EMBREE_LIBDIR");
    if let Ok(d) = std::env::var("DEP_IRRCACHE_EMBREE_LIBDIR") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{d}");
    }
    // OpenImageDenoise (feature denoise): the oidn crate links -lOpenImageDenoise from $OIDN_DIR/lib
    println!("cargo:rerun-if-env-changed=OIDN_DIR");
    if std::env::var_os("CARGO_FEATURE_DENOISE").is_some() {
        if let Ok(d) = std::env::var("OIDN_DIR") {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{d}/lib");
        }
    }
}
