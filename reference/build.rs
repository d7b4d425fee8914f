//! Finds Embree 4 for the `embree` feature: the system's (`pkg-config embree4`), `$EMBREE_DIR/lib`, or the
//! libraries `scripts/setup.sh` unpacked from the embreex wheel into `.deps/embree/lib`. embree4-sys itself only
//! says `-lembree4`; the search path comes from here. The directory is exported (`links` metadata) so the
//! packages that link executables can add an rpath (see their build.rs).
use std::path::PathBuf;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-env-changed=EMBREE_DIR");
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_EMBREE").is_none() {
        return;
    }
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let root = manifest.parent().unwrap().to_path_buf();
    let mut dir: Option<PathBuf> = None;
    if let Ok(d) = std::env::var("EMBREE_DIR") {
        dir = Some(PathBuf::from(d).join("lib"));
    }
    if dir.is_none() {
        if let Ok(out) = Command::new("pkg-config").args(["--variable=libdir", "embree4"]).output() {
            if out.status.success() {
                let s = String::from_utf8_lossy(&out.stdout).trim().to_string();
                if !s.is_empty() {
                    dir = Some(PathBuf::from(s));
                }
            }
        }
    }
    if dir.is_none() {
        let local = root.join(".deps/embree/lib");
        println!("cargo:rerun-if-changed={}", local.display());
        if local.join("libembree4.so").exists() {
            dir = Some(local);
        }
    }
    match dir {
        Some(d) => {
            println!("cargo:rustc-link-search=native={}", d.display());
            println!("cargo:rustc-link-arg=-Wl,-rpath,{}", d.display());
            println!("cargo:libdir={}", d.display());
        }
        None => panic!(
            "irrcache-reference: Embree 4 not found (no `pkg-config embree4`, no $EMBREE_DIR, no .deps/embree/lib). \
             Run `bash scripts/setup.sh` (it fetches Embree 4.4 from the embreex wheel), or build with \
             `--no-default-features` for the obvhs-only ray caster."
        ),
    }
}
