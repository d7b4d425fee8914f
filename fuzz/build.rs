//! cli_args compiles the binary's own `src/main.rs` (its clap `Cli` and `check_ranges` are private to the binary):
//! a copy without the leading inner doc comments, which `include!` cannot take, goes to OUT_DIR.
fn main() {
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/../src/main.rs");
    println!("cargo:rerun-if-changed={src}");
    let text = std::fs::read_to_string(src).expect("read ../src/main.rs");
    let body: String = text.lines().skip_while(|l| l.starts_with("//!")).map(|l| format!("{l}\n")).collect();
    let out = std::path::Path::new(&std::env::var("OUT_DIR").unwrap()).join("cli_main.rs");
    std::fs::write(out, body).expect("write cli_main.rs");
}
