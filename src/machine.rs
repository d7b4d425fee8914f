//! What machine produced a figure (goes into every stats JSON and report).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Machine {
    pub cpu: String,
    pub logical_cpus: usize,
    pub threads: usize,
    pub os: String,
}

pub fn describe() -> Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    Machine {
        cpu,
        logical_cpus: std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        threads: rayon::current_num_threads(),
        os: std::env::consts::OS.to_string(),
    }
}

/// Bytes per pixel a render plans: the PT's accumulators, image, variance, sample counts and outputs; the IC
/// adds its G-buffer, discontinuity pyramids, dither masks and interpolation maps.
pub const PT_BYTES_PER_PIXEL: u64 = 64;
pub const IC_BYTES_PER_PIXEL: u64 = 192;

/// Refuse an image whose planned memory is over the limit (`--max-memory`, default from the machine) before
/// anything is allocated.
pub fn check_render_memory(width: u32, height: u32, ic: bool) -> anyhow::Result<()> {
    use irrcache_reference::files::{human_bytes, memory_limit};
    let per = PT_BYTES_PER_PIXEL + if ic { IC_BYTES_PER_PIXEL } else { 0 };
    let need = width as u64 * height as u64 * per;
    let limit = memory_limit();
    if need > limit {
        anyhow::bail!(
            "a {width}x{height} render needs about {}, over the memory limit of {} (--max-memory)",
            human_bytes(need),
            human_bytes(limit)
        );
    }
    Ok(())
}

/// What the operating system says about a stretch of work, beside its wall-clock time: the process's CPU seconds
/// and the share of all CPUs' time the hypervisor took (steal). This machine's speed drifts between hours, and
/// steal is one visible cause, so the audit records both for every run (Linux `/proc`; None elsewhere).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CpuClock {
    /// user + system time of this process, in clock ticks
    process_ticks: u64,
    /// all CPUs: the steal ticks and the sum of every state's ticks (`/proc/stat`'s `cpu` line)
    steal_ticks: u64,
    total_ticks: u64,
}

/// The clock ticks of `/proc` (USER_HZ: 100 on every Linux ABI).
const TICKS_PER_SECOND: f64 = 100.0;

impl CpuClock {
    pub fn now() -> Option<CpuClock> {
        let stat = std::fs::read_to_string("/proc/stat").ok()?;
        let own = std::fs::read_to_string("/proc/self/stat").ok()?;
        Self::parse(&stat, &own)
    }

    /// From the texts of `/proc/stat` and `/proc/self/stat`.
    pub fn parse(stat: &str, own: &str) -> Option<CpuClock> {
        let cpu: Vec<u64> = stat
            .lines()
            .find(|l| l.starts_with("cpu "))?
            .split_whitespace()
            .skip(1)
            .map(|v| v.parse().ok())
            .collect::<Option<_>>()?;
        // user nice system idle iowait irq softirq steal [guest guest_nice]: guest time is already in user and nice
        let total_ticks = cpu.iter().take(8).sum();
        let steal_ticks = *cpu.get(7)?;
        // the command name (field 2) may hold spaces and parentheses: count fields after the last ')'
        let rest: Vec<&str> = own.get(own.rfind(')')? + 1..)?.split_whitespace().collect();
        // fields 14 and 15 (utime, stime) are the 12th and 13th after the name
        let process_ticks = rest.get(11)?.parse::<u64>().ok()? + rest.get(12)?.parse::<u64>().ok()?;
        Some(CpuClock { process_ticks, steal_ticks, total_ticks })
    }

    /// (process CPU seconds, steal share of all CPUs' time) from `self` to `later`
    pub fn since(&self, later: &CpuClock) -> (f64, f64) {
        let cpu = later.process_ticks.saturating_sub(self.process_ticks) as f64 / TICKS_PER_SECOND;
        let total = later.total_ticks.saturating_sub(self.total_ticks);
        let steal = later.steal_ticks.saturating_sub(self.steal_ticks);
        (cpu, if total > 0 { steal as f64 / total as f64 } else { 0.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_clock_reads_proc_and_measures_steal_and_process_time() {
        let stat0 = "cpu  100 0 50 800 10 0 0 40 0 0\ncpu0 50 0 25 400 5 0 0 20 0 0\n";
        let stat1 = "cpu  300 0 150 1000 10 0 0 140 0 0\ncpu0 150 0 75 500 5 0 0 70 0 0\n";
        // a command name with a space and a ')' in it
        let own0 = "1234 (irr cache) x) R 1 1 1 0 -1 4194304 10 0 0 0 70 30 0 0 20 0 3 0 5 100 200";
        let own1 = "1234 (irr cache) x) R 1 1 1 0 -1 4194304 10 0 0 0 170 80 0 0 20 0 3 0 5 100 200";
        let (a, b) = (CpuClock::parse(stat0, own0).unwrap(), CpuClock::parse(stat1, own1).unwrap());
        let (cpu, steal) = a.since(&b);
        assert!((cpu - 1.5).abs() < 1e-12, "{cpu}");
        // Δ: user 200, system 100, idle 200, steal 100 → 100 / 600
        assert!((steal - 100.0 / 600.0).abs() < 1e-12, "{steal}");
        assert_eq!(CpuClock::parse("intr 5\n", own0), None);
        assert_eq!(CpuClock::parse(stat0, "1234 (short"), None);
        if cfg!(target_os = "linux") {
            let t = CpuClock::now().expect("/proc is readable on Linux");
            // burn a little CPU: the process clock must not run backwards, and steal is a share
            let x: f64 = (0..2_000_000).map(|i| (i as f64).sqrt()).sum();
            assert!(x > 0.0);
            let (cpu, steal) = t.since(&CpuClock::now().unwrap());
            assert!(cpu >= 0.0 && (0.0..=1.0).contains(&steal));
        }
    }
}
