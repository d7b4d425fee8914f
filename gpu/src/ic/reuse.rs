//! Stage `ic/reuse` on the GPU (`shaders/ic/reuse.wgsl`): path reuse between a batch's records, twin of
//! `reference::ic::reuse`. The GPU evaluation keeps each round's first hits on the device (one row of slots per
//! active record, `ic/evaluate.wgsl` with `keep_paths`) and hands the rounds to `reuse_rounds` after its last
//! round; `ic_reuse` runs the same passes on samples given by the host (the CPU's, for the stage test).
//!
//! Per round, `connect` traces each sample's shadow rays once (one invocation per slot) and keeps the balance
//! heuristic's denominator and the bits of the members that can use it; `gather` then sums, per record, one group
//! member's samples per dispatch, so every record's E is a sum in a fixed order with no atomics. Groups are the
//! CPU's (`reuse::groups`, computed here on the host), so both sides pair the same records.
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::scene::{storage, GpuScene};
use crate::types::{GpuReuseParams, GpuReuseSample};
use crate::GpuError;
use glam::Vec3;
use irrcache_reference::ic::reuse::{groups, set_irradiance, ReuseSample, ReuseStats};
use irrcache_reference::ic::IcRecord;
use irrcache_reference::stage::Stage;
use std::time::Instant;

/// `GpuReuseSample::kind` (the shaders' REUSE_* constants).
pub mod kind {
    /// a path with zero radiance: no record counts it
    pub const NONE: u32 = 0;
    pub const OWN: u32 = 1;
    pub const POINT: u32 = 2;
    pub const SKY: u32 = 3;
}

/// The largest group: `connect` keeps a sample's member bits in two words.
pub const MAX_GROUP: usize = 64;

/// One round's samples on the device: row j holds the `round_rays` slots of record `list[j]`.
pub struct SampleRound {
    pub samples: wgpu::Buffer,
    pub list: Vec<u32>,
    pub round_rays: u32,
}

/// A CPU sample in the device's layout.
pub fn sample_of(s: &ReuseSample) -> GpuReuseSample {
    let z = [0.0; 3];
    match *s {
        ReuseSample::Own { l } => GpuReuseSample { kind: kind::OWN, l: l.to_array(), ..Default::default() },
        ReuseSample::Point { x, ng, ns, l } => GpuReuseSample { x: x.to_array(), kind: kind::POINT, ng: ng.to_array(), ns: ns.to_array(), l: l.to_array(), ..Default::default() },
        ReuseSample::Sky { dir, l } => GpuReuseSample { x: dir.to_array(), kind: kind::SKY, ng: z, ns: z, l: l.to_array(), ..Default::default() },
    }
}

/// `reference::ic::reuse::reuse` on the GPU, on the host's samples (`samples[i]`: record i's paths with non-zero
/// radiance, `n[i]` its ray count): each record's E replaced by its group's estimate, in place.
pub fn ic_reuse(ctx: &GpuContext, gs: &GpuScene, records: &mut [IcRecord], samples: &[Vec<ReuseSample>], n: &[u32], g: usize, tmin: f32) -> Result<ReuseStats, GpuError> {
    let rows = samples.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
    let mut flat = vec![GpuReuseSample::default(); records.len() * rows];
    for (i, s) in samples.iter().enumerate().take(records.len()) {
        for (k, x) in s.iter().enumerate() {
            flat[i * rows + k] = sample_of(x);
        }
    }
    let rec_b = storage(ctx, "records", records, rw())?;
    let rounds = [SampleRound { samples: storage(ctx, "reuse samples", &flat, rw())?, list: (0..records.len() as u32).collect(), round_rays: rows as u32 }];
    let (e, st) = reuse_rounds(ctx, gs, &rec_b, records, n, &rounds, g, tmin)?;
    for (r, e) in records.iter_mut().zip(e) {
        set_irradiance(r, e);
    }
    Ok(st)
}

/// The new E of every record from the rounds' samples (`records`: the batch as on the device in `rec_b`; `n`: each
/// record's ray count). Errors if the device skipped work (its counters against the plan).
#[allow(clippy::too_many_arguments)]
pub(crate) fn reuse_rounds(ctx: &GpuContext, gs: &GpuScene, rec_b: &wgpu::Buffer, records: &[IcRecord], n: &[u32], rounds: &[SampleRound], g: usize, tmin: f32) -> Result<(Vec<Vec3>, ReuseStats), GpuError> {
    const LABEL: &str = Stage::Reuse.id();
    // dispatches per submission (no single submission runs long)
    const PER_SUBMIT: usize = 16;
    let t0 = Instant::now();
    let nr = records.len();
    if g > MAX_GROUP {
        return Err(GpuError::Validation(format!("ic/reuse: groups of {g} records; the GPU stage takes at most {MAX_GROUP}")));
    }
    let grps = groups(records, g);
    let mut st = ReuseStats { groups: grps.len(), ..Default::default() };
    if nr == 0 || grps.is_empty() {
        return Ok((records.iter().map(|r| r.irradiance()).collect(), st));
    }
    let pc = ctx.pipeline("ic/reuse.wgsl", "connect")?;
    let pg = ctx.pipeline("ic/reuse.wgsl", "gather")?;
    // per record: (first member, group size, position in the group, -), and the members in group order
    let mut info = vec![[0u32; 4]; nr];
    let mut members = Vec::with_capacity(nr);
    for grp in &grps {
        let start = members.len() as u32;
        for (k, &i) in grp.iter().enumerate() {
            info[i] = [start, grp.len() as u32, k as u32, 0];
        }
        members.extend(grp.iter().map(|&i| i as u32));
    }
    let largest = grps.iter().map(|x| x.len()).max().unwrap_or(0) as u32;
    let counts_b = storage(ctx, "ray counts", n, rw())?;
    let info_b = storage(ctx, "reuse groups", &info, rw())?;
    let members_b = storage(ctx, "group members", &members, rw())?;
    let e_b = storage(ctx, "reused irradiance", &vec![[0.0f32; 4]; nr], rw())?;
    let counters_b = storage(ctx, "reuse counters", &[0u32; 4], rw())?;
    // Mesa's lavapipe cuts long invocations short: CPU devices take short slices of a row per gather invocation
    let slice = if ctx.info.device_type == wgpu::DeviceType::Cpu { 256 } else { 4096 };
    let (mut planned_slots, mut planned_gathers) = (0u64, 0u64);
    for round in rounds {
        let n_active = round.list.len() as u32;
        let slots = n_active as usize * round.round_rays as usize;
        let mut pos = vec![u32::MAX; nr];
        for (j, &i) in round.list.iter().enumerate() {
            pos[i as usize] = j as u32;
        }
        let list_b = storage(ctx, "round rows", &round.list, rw())?;
        let pos_b = storage(ctx, "record rows", &pos, rw())?;
        let conn_b = storage(ctx, "reuse connections", &vec![[0u32; 4]; slots], rw())?;
        let bufs = |params: &wgpu::Buffer| [params.clone(), rec_b.clone(), counts_b.clone(), round.samples.clone(), list_b.clone(), pos_b.clone(), info_b.clone(), members_b.clone(), conn_b.clone(), e_b.clone(), counters_b.clone()];
        let rp = |member: u32, rid_begin: u32| GpuReuseParams { n_records: nr as u32, round_rays: round.round_rays, n_active, member, rid_begin, rid_count: slice, tmin, _pad: 0 };
        let mut batch = ctx.batch(LABEL);
        let params = storage(ctx, "reuse params", &[rp(0, 0)], rw())?;
        let b = bufs(&params);
        let bg = ctx.bind(&pc, STAGE, &b.iter().collect::<Vec<_>>())?;
        batch.dispatch(&pc, &[&gs.bind_group, &bg], groups_1d(slots), LABEL);
        planned_slots += slots as u64;
        let mut in_batch = 1;
        for member in 0..largest {
            let mut r0 = 0;
            while r0 < round.round_rays {
                let params = storage(ctx, "reuse params", &[rp(member, r0)], rw())?;
                let b = bufs(&params);
                let bg = ctx.bind(&pg, STAGE, &b.iter().collect::<Vec<_>>())?;
                batch.dispatch(&pg, &[&gs.bind_group, &bg], groups_1d(nr), LABEL);
                planned_gathers += nr as u64;
                r0 += slice;
                in_batch += 1;
                if in_batch == PER_SUBMIT {
                    batch.submit()?;
                    batch = ctx.batch(LABEL);
                    in_batch = 0;
                }
            }
        }
        batch.submit()?;
    }
    let c: Vec<u32> = ctx.read(&counters_b, 4)?;
    if c[0] as u64 != planned_slots || c[2] as u64 != planned_gathers {
        return Err(GpuError::Validation(format!("ic/reuse: the device connected {} of {planned_slots} samples and ran {} of {planned_gathers} sums (invocations cut short?)", c[0], c[2])));
    }
    let e: Vec<[f32; 4]> = ctx.read(&e_b, nr)?;
    st.rays = c[1] as u64;
    st.mean_samples_per_record = c[3] as f64 / nr as f64;
    st.seconds = t0.elapsed().as_secs_f64();
    Ok((e.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect(), st))
}
