//! Executables and tests of this package link Embree through irrcache-reference: give them an rpath to the
//! directory that package's build script found (exported as DEP_IRRCACHE_EMBREE_LIBDIR).
fn main() {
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
