//! Command lines (one argument per line, bytes as given: not necessarily UTF-8) through the binary's own clap
//! parser and its one-place range check (`check_ranges`), compiled from src/main.rs (see build.rs).
#![no_main]
use libfuzzer_sys::fuzz_target;

#[allow(dead_code, unused_imports)]
mod cli {
    include!(concat!(env!("OUT_DIR"), "/cli_main.rs"));

    pub fn parse_and_check(args: Vec<std::ffi::OsString>) {
        match Cli::try_parse_from(std::iter::once("irrcache".into()).chain(args)) {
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
