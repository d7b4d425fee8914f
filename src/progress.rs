//! Progress reporting. On a terminal: an indicatif bar per stage, under one overall bar for jobs of several
//! stages (the audit). Elsewhere (CI logs, batch jobs): plain lines a log can read — a stage's start, a line every
//! few seconds with its percent and ETA, its end — and one line per step of a long job.
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use irrcache_reference::pt::Progress;
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The longest interval `IRRCACHE_PROGRESS_INTERVAL` may set (a day; 1e20 s is not a `Duration`).
const MAX_INTERVAL_S: f64 = 86_400.0;
/// Seconds between progress lines in a log (override: `IRRCACHE_PROGRESS_INTERVAL`, e.g. 0 for every update).
const LOG_INTERVAL_S: f64 = 5.0;

struct Plain {
    what: String,
    total: u64,
    done: u64,
    started: Instant,
    last_line: Instant,
}

pub struct Reporter {
    multi: MultiProgress,
    bar: Mutex<Option<ProgressBar>>,
    overall: Mutex<Option<(ProgressBar, Instant)>>,
    plain: Mutex<Option<Plain>>,
    job: Mutex<Option<Instant>>,
    tty: bool,
    quiet: bool,
    interval: Duration,
}

impl Reporter {
    pub fn new(quiet: bool) -> Reporter {
        let tty = std::io::stderr().is_terminal();
        let interval = std::env::var("IRRCACHE_PROGRESS_INTERVAL")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
            .filter(|v| v.is_finite() && *v >= 0.0)
            .unwrap_or(LOG_INTERVAL_S)
            .min(MAX_INTERVAL_S);
        Reporter {
            multi: MultiProgress::with_draw_target(if tty && !quiet {
                ProgressDrawTarget::stderr()
            } else {
                ProgressDrawTarget::hidden()
            }),
            bar: Mutex::new(None),
            overall: Mutex::new(None),
            plain: Mutex::new(None),
            job: Mutex::new(None),
            tty,
            quiet,
            interval: Duration::from_secs_f64(interval),
        }
    }
}

fn eta(elapsed: f64, done: u64, total: u64) -> String {
    if done == 0 || total <= done {
        return if total <= done { "0 s".into() } else { "?".into() };
    }
    human_seconds(elapsed / done as f64 * (total - done) as f64)
}

fn human_seconds(s: f64) -> String {
    if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

impl Progress for Reporter {
    fn start(&self, total: u64, what: &str) {
        // (a step's name may carry a scene's: control characters shown escaped)
        let what = &irrcache_reference::files::printable(what);
        if self.quiet {
            return;
        }
        if self.tty {
            let b = self.multi.add(ProgressBar::new(total));
            b.set_style(
                ProgressStyle::with_template("{msg:>22} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}")
                    .unwrap()
                    .progress_chars("=> "),
            );
            b.set_message(what.to_string());
            if let Some(old) = self.bar.lock().unwrap().replace(b) {
                old.finish_and_clear();
            }
        } else {
            eprintln!("{what}: started");
            let now = Instant::now();
            *self.plain.lock().unwrap() =
                Some(Plain { what: what.to_string(), total, done: 0, started: now, last_line: now });
        }
    }
    fn advance(&self, n: u64) {
        if let Some(b) = self.bar.lock().unwrap().as_ref() {
            b.inc(n);
        }
        if let Some(p) = self.plain.lock().unwrap().as_mut() {
            p.done += n;
            if p.last_line.elapsed() >= self.interval && p.done < p.total {
                p.last_line = Instant::now();
                let el = p.started.elapsed().as_secs_f64();
                eprintln!(
                    "{}: {:.0}% ({}/{}), {} elapsed, eta {}",
                    p.what,
                    100.0 * p.done as f64 / p.total.max(1) as f64,
                    p.done,
                    p.total,
                    human_seconds(el),
                    eta(el, p.done, p.total)
                );
            }
        }
    }
    fn finish(&self) {
        if let Some(b) = self.bar.lock().unwrap().take() {
            b.finish_and_clear();
        }
        if let Some(p) = self.plain.lock().unwrap().take() {
            eprintln!("{}: done in {:.2} s", p.what, p.started.elapsed().as_secs_f64());
        }
    }
    fn step(&self, done: u64, total: u64, what: &str) {
        if self.quiet {
            return;
        }
        let what = &irrcache_reference::files::printable(what);
        if self.tty {
            let mut o = self.overall.lock().unwrap();
            let (b, _) = o.get_or_insert_with(|| {
                let b = self.multi.insert(0, ProgressBar::new(total));
                b.set_style(
                    ProgressStyle::with_template("audit {pos}/{len} [{bar:30}] {elapsed_precise} eta {eta}  {msg}")
                        .unwrap()
                        .progress_chars("#- "),
                );
                (b, Instant::now())
            });
            b.set_length(total);
            b.set_position(done);
            b.set_message(what.to_string());
            if done >= total {
                b.finish_and_clear();
                *o = None;
            }
        } else {
            let mut j = self.job.lock().unwrap();
            let t0 = *j.get_or_insert_with(Instant::now);
            let el = t0.elapsed().as_secs_f64();
            if done >= total {
                eprintln!("[{total}/{total}] all done in {}", human_seconds(el));
            } else {
                eprintln!(
                    "[{}/{}] {} elapsed, eta {}: {what}",
                    done + 1,
                    total,
                    human_seconds(el),
                    eta(el, done, total)
                );
            }
        }
    }
}
