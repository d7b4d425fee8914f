//! Command lines (one argument per line, bytes as given: not necessarily UTF-8) through the binary's own clap
//! parser and its one-place range check (`irrcache::cli::{Cli, check_ranges}`, the definitions `main.rs` uses).
#![no_main]
use clap::{CommandFactory, FromArgMatches};
use irrcache::cli::{check_ranges, Cli};
use libfuzzer_sys::fuzz_target;

/// `Cli::try_parse_from`, with the command built once: building it (and clap's debug assertions on the definition,
/// which are on in fuzz builds) per input would cost most of each run.
fn parse_and_check(args: Vec<std::ffi::OsString>) {
    static CMD: std::sync::OnceLock<clap::Command> = std::sync::OnceLock::new();
    let mut cmd = CMD
        .get_or_init(|| {
            let mut c = Cli::command();
            c.build();
            c
        })
        .clone();
    let parsed = cmd.try_get_matches_from_mut(std::iter::once("irrcache".into()).chain(args)).and_then(|mut m| Cli::from_arg_matches_mut(&mut m));
    match parsed {
        Ok(cli) => {
            let _ = check_ranges(&cli);
            // the flag parsers check_ranges leaves to their commands
            if let irrcache::cli::Cmd::Render(a) = &cli.cmd {
                if let Some(c) = &a.crop {
                    let _ = irrcache::cli::parse_crop(c);
                }
                // --preset, --config and --set, as the render resolves them
                let _ = a.config.resolve();
            }
            if let Some(m) = &cli.max_memory {
                let _ = irrcache::cli::parse_bytes(m);
            }
        }
        // rendering the message is what the binary does with it (help and usage text included)
        Err(e) => drop(e.render().to_string()),
    }
}

fuzz_target!(|data: &[u8]| {
    use std::os::unix::ffi::OsStrExt;
    let args = data.split(|&b| b == b'\n').map(|a| std::ffi::OsStr::from_bytes(a).to_os_string()).collect();
    parse_and_check(args);
});
