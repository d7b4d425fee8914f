//! The command line's definition (clap) and its range checks, in the library so that tests (and the fuzz
//! targets) see the same parser as the binary: `tests/cli.rs` walks it to check every flag has help.
//!
//! `args`: the clap definitions (and the config's flags, `ConfigArgs`); `check`: the range checks and the parsers of
//! flag values, run before any work.
mod args;
mod check;

pub use args::*;
pub use check::*;
