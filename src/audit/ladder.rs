//! The audit's ladders: an IC rung as `--ic` takes it and report.json writes it, and the interleaved order the PT
//! and IC rungs run in ([`schedule`]).

/// One IC run of the audit's ladder: `--ic ACC:SPP[:RAYS[:SCALE[:KAPPA[:REFINE]]]]`. Written to report.json as
/// [acc, spp] and up to its last field set: [acc, spp, rays or null, scale or null, κ or null, refine].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcRung {
    pub accuracy: f32,
    pub spp: u32,
    /// rays of the first evaluation round (`IcParams::initial_rays`; None: the default)
    pub rays: Option<u32>,
    /// the build's resolution scale (`BuildParams::resolution_scale`; None: the default)
    pub scale: Option<f32>,
    /// the records' κ (`ic.kappa`; None: the config's). A larger κ narrows each record's support, so the passes
    /// place more records: the cache's own error, not its noise, then falls. That pays on a scene whose records are
    /// quiet (the Cornell box), with more rays at the top of the ladder (BENCHMARKS.md, "Ablation")
    pub kappa: Option<f32>,
    /// the share of the time after the build that `ic/refine` takes (`anytime.refine_share`; None: the config's,
    /// so the audit's IC is the default render's; 0: the paper's build, then render)
    pub refine: Option<f32>,
    /// the anytime cache under a time budget (`--ic tT`: `render --method ic --time T`, every other setting the
    /// default): the build, densification and refinement, and the final render within T seconds
    pub time: Option<f32>,
    /// with `time`: the share of the refinement's time densification may take (`anytime.densify_share`; None: the
    /// config's)
    pub densify: Option<f32>,
    /// with `time`: the final gather's path-traced bounces (`ic.gather`; None: the config's)
    pub gather: Option<u32>,
    /// with `time` (`--ic pT`): one progressive `render --time T`, every image it delivers on the way (at about
    /// 1×, 2×, 4×, … the first's time) scored as its own IC run, so the charts show one rising IC curve
    pub progressive: bool,
}

impl IcRung {
    pub fn new(accuracy: f32, spp: u32) -> IcRung {
        IcRung {
            accuracy,
            spp,
            rays: None,
            scale: None,
            kappa: None,
            refine: None,
            time: None,
            densify: None,
            gather: None,
            progressive: false,
        }
    }
    /// `--ic tT`: the default render with `--time T`
    pub fn timed(seconds: f32) -> IcRung {
        IcRung { time: Some(seconds), ..IcRung::new(irrcache_reference::ic::IcParams::default().accuracy, 1 << 16) }
    }
    /// `--ic pT`: the default render with `--time T`, each of its progressive images a run of the report
    pub fn progressive(seconds: f32) -> IcRung {
        IcRung { progressive: true, ..IcRung::timed(seconds) }
    }
    /// how many of ACC, SPP, RAYS, SCALE, KAPPA, REFINE the rung writes: up to its last field that is set (the ones
    /// before it written empty or null)
    fn fields(&self) -> usize {
        if self.refine.is_some() {
            6
        } else if self.kappa.is_some() {
            5
        } else if self.scale.is_some() {
            4
        } else if self.rays.is_some() {
            3
        } else {
            2
        }
    }
    /// `ACC:SPP[:RAYS[:SCALE[:KAPPA[:REFINE]]]]`, `tT` or `pT`, as `--ic` takes it
    pub fn label(&self) -> String {
        if let (Some(t), true) = (self.time, self.progressive) {
            return format!("p{t}");
        }
        if let Some(t) = self.time {
            let f = |x: Option<f32>| x.map(|v| v.to_string()).unwrap_or_default();
            return match (self.refine, self.densify, self.gather) {
                (None, None, None) => format!("t{t}"),
                (r, None, None) => format!("t{t}:{}", f(r)),
                (r, d, None) => format!("t{t}:{}:{}", f(r), f(d)),
                (r, d, g) => format!("t{t}:{}:{}:{}", f(r), f(d), g.map(|v| v.to_string()).unwrap_or_default()),
            };
        }
        let opt = |x: Option<String>| format!(":{}", x.unwrap_or_default());
        let mut s = format!("{}:{}", self.accuracy, self.spp);
        let n = self.fields();
        if n >= 3 {
            s += &opt(self.rays.map(|r| r.to_string()));
        }
        if n >= 4 {
            s += &opt(self.scale.map(|x| x.to_string()));
        }
        if n >= 5 {
            s += &opt(self.kappa.map(|k| k.to_string()));
        }
        if n >= 6 {
            s += &opt(self.refine.map(|k| k.to_string()));
        }
        s
    }
}

impl serde::Serialize for IcRung {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        // [acc, spp], [acc, spp, rays], [acc, spp, rays or null, scale], [acc, spp, rays or null, scale or null, κ]
        if self.time.is_some() {
            return s.serialize_str(&self.label());
        }
        let n = self.fields();
        let mut q = s.serialize_seq(Some(n))?;
        q.serialize_element(&self.accuracy)?;
        q.serialize_element(&self.spp)?;
        if n >= 3 {
            q.serialize_element(&self.rays)?;
        }
        if n >= 4 {
            q.serialize_element(&self.scale)?;
        }
        if n >= 5 {
            q.serialize_element(&self.kappa)?;
        }
        if n >= 6 {
            q.serialize_element(&self.refine)?;
        }
        q.end()
    }
}

/// One rung of an audit's schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rung {
    Pt(u32),
    Ic(IcRung),
}

/// The order the audit runs its rungs in: PT 1, IC 1, PT 2, IC 2, …, then the longer ladder's rest. A progressive
/// rung (`pT`) is one rung: its images come from one run.
pub fn schedule(pt: &[u32], ic: &[IcRung]) -> Vec<Rung> {
    let mut out = Vec::with_capacity(pt.len() + ic.len());
    for i in 0..pt.len().max(ic.len()) {
        out.extend(pt.get(i).map(|&s| Rung::Pt(s)));
        out.extend(ic.get(i).map(|&r| Rung::Ic(r)));
    }
    out
}
