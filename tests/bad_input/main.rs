//! Bad input gets a clear error naming the problem, or a documented warning — never a panic, never a
//! half-written output (the CLI cases run the binary).
//!
//! The scene loader: `fixtures` (the files under fixtures/bad), `gltf` (hand-built documents: unmodelled features,
//! the node graph, accessors, camera, light and emission values), `uris` (what a scene may read: its own folder).
//! The command line: `cli` (one-line errors, numeric flags, image sizes, memory), `outputs` (what it writes and
//! what it never replaces, standard output), `inputs` (images for compare, cache files).
mod cli;
#[path = "../common/mod.rs"]
mod common;
mod fixtures;
mod gltf;
mod inputs;
mod outputs;
mod uris;

use common::hand::{self, json, with};
use irrcache::reference::scene::{Scene, SceneError};
use std::process::Command;

fn err(rel: &str) -> SceneError {
    match Scene::load(&common::fixture(rel)) {
        Ok(_) => panic!("{rel} loaded, but it must fail"),
        Err(e) => e,
    }
}

fn irrcache() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irrcache"))
}

/// Run the binary; expect exit 1 and one line on standard error containing every needle.
fn cli_refuses(args: &[&str], needles: &[&str]) -> String {
    let o = irrcache().args(args).output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
    assert_eq!(e.trim().lines().count(), 1, "{args:?}: not one line: {e}");
    assert!(!e.contains("panicked"), "{args:?}: {e}");
    for n in needles {
        assert!(e.contains(n), "{args:?}: {e} lacks {n:?}");
    }
    e
}
