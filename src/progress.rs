//! Progress reporting: an indicatif bar on a terminal, plain start/finish lines otherwise (CI logs).
use indicatif::{ProgressBar, ProgressStyle};
use irrcache_reference::pt::Progress;
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

pub struct Reporter {
    bar: Mutex<Option<ProgressBar>>,
    plain: Mutex<Option<(String, Instant)>>,
    tty: bool,
    quiet: bool,
}

impl Reporter {
    pub fn new(quiet: bool) -> Reporter {
        Reporter { bar: Mutex::new(None), plain: Mutex::new(None), tty: std::io::stderr().is_terminal(), quiet }
    }
}

impl Progress for Reporter {
    fn start(&self, total: u64, what: &str) {
        if self.quiet {
            return;
        }
        if self.tty {
            let b = ProgressBar::new(total);
            b.set_style(ProgressStyle::with_template("{msg:>16} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}").unwrap().progress_chars("=> "));
            b.set_message(what.to_string());
            *self.bar.lock().unwrap() = Some(b);
        } else {
            eprintln!("{what}: started");
            *self.plain.lock().unwrap() = Some((what.to_string(), Instant::now()));
        }
    }
    fn advance(&self, n: u64) {
        if let Some(b) = self.bar.lock().unwrap().as_ref() {
            b.inc(n);
        }
    }
    fn finish(&self) {
        if let Some(b) = self.bar.lock().unwrap().take() {
            b.finish_and_clear();
        }
        if let Some((w, t)) = self.plain.lock().unwrap().take() {
            eprintln!("{w}: done in {:.2} s", t.elapsed().as_secs_f64());
        }
    }
}
