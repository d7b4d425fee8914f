//! The command line as its users meet it: help on every flag, `--backend auto` never choosing a
//! software adapter unasked, progress a log can read, and budgets and flag rules that mean what they say.
//!
//! `help` (help text and --version), `progress` (the device line, progress and summary lines, the audit's steps),
//! `budget` (budget and flag rules), `config` (the default config and docs/parameters.md), `render` (the camera
//! flags, Ctrl-C, AOV layers).
mod budget;
#[path = "../common/mod.rs"]
mod common;
mod config;
mod help;
mod progress;
mod render;

use clap::CommandFactory;
use std::process::{Command, Output};

fn irrcache() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irrcache"))
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}
