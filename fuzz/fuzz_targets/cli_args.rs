//! Command lines (one argument per line, bytes as given: not necessarily UTF-8) through the binary's own clap
//! parser and its one-place range check (`check_ranges`), compiled from src/main.rs (see build.rs).
#![no_main]
use libfuzzer_sys::fuzz_target;

#[allow(dead_code, unused_imports)]
mod cli {
    include!(concat!(env!("OUT_DIR"), "/cli_main.rs"));

    /// `Cli::try_parse_from`, with the command built once: building it (and clap's debug assertions on the
    /// definition, which are on in fuzz builds) per input would cost most of each run.
    pub fn parse_and_check(args: Vec<std::ffi::OsString>) {
        use clap::{CommandFactory, FromArgMatches};
        static CMD: std::sync::OnceLock<clap::Command> = std::sync::OnceLock::new();
        let mut cmd = CMD.get_or_init(|| {
            let mut c = Cli::command();
            c.build();
            c
        }).clone();
        let parsed = cmd.try_get_matches_from_mut(std::iter::once("irrcache".into()).chain(args)).and_then(|mut m| Cli::from_arg_matches_mut(&mut m));
        match parsed {
            Ok(cli) => {
                let _ = check_ranges(&cli);
            }
            // rendering the message is what the binary does with it (help and usage text included)
            Err(e) => drop(e.render().to_string()),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    use std::os::unix::ffi::OsStrExt;
    let args = data.split(|&b| b == b'\n').map(|a| std::ffi::OsStr::from_bytes(a).to_os_string()).collect();
    cli::parse_and_check(args);
});
