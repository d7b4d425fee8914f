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
use crate::error::GpuError;
use crate::scene::{storage, GpuScene};
use crate::types::{reuse_kind as kind, GpuReuseParams, GpuReuseSample};
use glam::Vec3;
use irrcache_reference::ic::reuse::{groups, set_irradiance, ReuseSample, ReuseStats};
use irrcache_reference::ic::IcRecord;
use irrcache_reference::stage::Stage;
use std::time::Instant;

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
        ReuseSample::Point { x, ng, ns, l } => GpuReuseSample {
            x: x.to_array(),
            kind: kind::POINT,
            ng: ng.to_array(),
            ns: ns.to_array(),
            l: l.to_array(),
            ..Default::default()
        },
        ReuseSample::Sky { dir, l } => {
            GpuReuseSample { x: dir.to_array(), kind: kind::SKY, ng: z, ns: z, l: l.to_array(), ..Default::default() }
        }
    }
}

/// A batch's paths as the host holds them, for `ic_reuse` (the CPU's `reuse` takes the same, with its records and
/// caster).
#[derive(Clone, Copy)]
pub struct ReuseSamples<'a> {
    /// `samples[i]`: record i's paths with non-zero radiance
    pub samples: &'a [Vec<ReuseSample>],
    /// each record's ray count (its own N in the balance heuristic)
    pub rays: &'a [u32],
    /// records per group (`IcParams::reuse_group`)
    pub group: usize,
    /// the shadow rays' minimum distance
    pub tmin: f32,
}

/// `reference::ic::reuse::reuse` on the GPU, on the host's samples: each record's E replaced by its group's
/// estimate, in place.
pub fn ic_reuse(
    ctx: &GpuContext,
    gs: &GpuScene,
    records: &mut [IcRecord],
    input: &ReuseSamples,
) -> Result<ReuseStats, GpuError> {
    ic_reuse_tuned(ctx, gs, records, input, None)
}

/// `ic_reuse` with a given split (None: the device's, with retries).
pub fn ic_reuse_tuned(
    ctx: &GpuContext,
    gs: &GpuScene,
    records: &mut [IcRecord],
    input: &ReuseSamples,
    tuning: Option<ReuseTuning>,
) -> Result<ReuseStats, GpuError> {
    let ReuseSamples { samples, rays, group, tmin } = *input;
    let rows = samples.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
    let mut flat = vec![GpuReuseSample::default(); records.len() * rows];
    for (i, s) in samples.iter().enumerate().take(records.len()) {
        for (k, x) in s.iter().enumerate() {
            flat[i * rows + k] = sample_of(x);
        }
    }
    let rec_b = storage(ctx, "records", records, rw())?;
    let rounds = [SampleRound {
        samples: storage(ctx, "reuse samples", &flat, rw())?,
        list: (0..records.len() as u32).collect(),
        round_rays: rows as u32,
    }];
    let kept = ReuseRounds { records, rec_b: &rec_b, rays, rounds: &rounds, group, tmin };
    let (e, st) = match tuning {
        None => reuse_rounds(ctx, gs, &kept)?,
        Some(t) => {
            reuse_rounds_tuned(ctx, gs, &kept, t)?.map_err(|w| GpuError::Validation(format!("ic/reuse: {w}")))?
        }
    };
    for (r, e) in records.iter_mut().zip(e) {
        set_irradiance(r, e);
    }
    Ok(st)
}

/// How `reuse_rounds` splits its work: group positions per `connect` invocation (each one a shadow ray) and slots
/// per `gather` invocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReuseTuning {
    pub members: u32,
    pub slots: u32,
}

impl ReuseTuning {
    /// Mesa's lavapipe cuts long invocations short: CPU devices take short slices.
    pub fn for_device(ctx: &GpuContext) -> ReuseTuning {
        if ctx.info.device_type == wgpu::DeviceType::Cpu {
            ReuseTuning { members: 16, slots: 256 }
        } else {
            ReuseTuning { members: MAX_GROUP as u32, slots: 4096 }
        }
    }
}

/// The bytes `reuse_rounds` keeps on the device for rounds of these sizes (the samples, and one connection
/// buffer for the largest round).
pub fn reuse_bytes(slots_per_round: impl Iterator<Item = u64>) -> u64 {
    let (mut total, mut largest) = (0u64, 0u64);
    for s in slots_per_round {
        total += s * std::mem::size_of::<GpuReuseSample>() as u64;
        largest = largest.max(s);
    }
    total + largest * 16
}

/// A batch's paths as `reuse_rounds` reuses them: its records and their samples on the device, round by round.
#[derive(Clone, Copy)]
pub(crate) struct ReuseRounds<'a> {
    /// the batch's records
    pub records: &'a [IcRecord],
    /// the same records on the device (the evaluation's buffer, or uploaded for host samples)
    pub rec_b: &'a wgpu::Buffer,
    /// each record's ray count (its own N in the balance heuristic)
    pub rays: &'a [u32],
    /// the samples, one `SampleRound` per evaluation round
    pub rounds: &'a [SampleRound],
    /// records per group (`IcParams::reuse_group`)
    pub group: usize,
    /// the shadow rays' minimum distance
    pub tmin: f32,
}

/// The new E of every record from the rounds' samples, with the device's split, retried with a quarter of it
/// where the device cut invocations short (its counters against the plan).
pub(crate) fn reuse_rounds(
    ctx: &GpuContext,
    gs: &GpuScene,
    input: &ReuseRounds,
) -> Result<(Vec<Vec3>, ReuseStats), GpuError> {
    let mut t = ReuseTuning::for_device(ctx);
    loop {
        match reuse_rounds_tuned(ctx, gs, input, t)? {
            Ok(r) => return Ok(r),
            Err(what) if t.members > 1 || t.slots > 1 => {
                let next = ReuseTuning { members: (t.members / 4).max(1), slots: (t.slots / 4).max(1) };
                log::warn!("ic/reuse: {what} at {t:?}; retrying with {next:?}");
                t = next;
            }
            Err(what) => {
                return Err(GpuError::Validation(format!(
                    "ic/reuse: {what}, even at one member and one slot per invocation"
                )))
            }
        }
    }
}

pub(crate) fn reuse_rounds_tuned(
    ctx: &GpuContext,
    gs: &GpuScene,
    input: &ReuseRounds,
    tuning: ReuseTuning,
) -> Result<Result<(Vec<Vec3>, ReuseStats), String>, GpuError> {
    const LABEL: &str = Stage::Reuse.id();
    // dispatches per submission (no single submission runs long)
    const PER_SUBMIT: usize = 16;
    let ReuseRounds { records, rec_b, rays: n, rounds, group: g, tmin } = *input;
    let t0 = Instant::now();
    let nr = records.len();
    if g > MAX_GROUP {
        return Err(GpuError::Validation(format!(
            "ic/reuse: groups of {g} records; the GPU stage takes at most {MAX_GROUP}"
        )));
    }
    if n.len() != nr {
        return Err(GpuError::Validation(format!("ic/reuse: {} ray counts for {nr} records", n.len())));
    }
    let grps = groups(records, g);
    let mut st = ReuseStats { groups: grps.len(), ..Default::default() };
    if nr == 0 || grps.is_empty() {
        return Ok(Ok((records.iter().map(|r| r.irradiance()).collect(), st)));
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
    let max_slots = rounds.iter().map(|r| r.list.len() * r.round_rays as usize).max().unwrap_or(0);
    let conn_b = storage(ctx, "reuse connections", &vec![[0u32; 4]; max_slots], rw())?;
    let (ms, rs) = (tuning.members.max(1), tuning.slots.max(1));
    let (mut rays, mut counted) = (0u64, 0u64);
    for round in rounds {
        let n_active = round.list.len() as u32;
        let slots = n_active as usize * round.round_rays as usize;
        let mut pos = vec![u32::MAX; nr];
        for (j, &i) in round.list.iter().enumerate() {
            pos[i as usize] = j as u32;
        }
        let list_b = storage(ctx, "round rows", &round.list, rw())?;
        let pos_b = storage(ctx, "record rows", &pos, rw())?;
        let bufs = |params: &wgpu::Buffer| {
            [
                params.clone(),
                rec_b.clone(),
                counts_b.clone(),
                round.samples.clone(),
                list_b.clone(),
                pos_b.clone(),
                info_b.clone(),
                members_b.clone(),
                conn_b.clone(),
                e_b.clone(),
                counters_b.clone(),
            ]
        };
        let rp = |member: u32, m_count: u32, rid_begin: u32| GpuReuseParams {
            n_records: nr as u32,
            round_rays: round.round_rays,
            n_active,
            member,
            m_count,
            rid_begin,
            rid_count: rs,
            tmin,
        };
        let mut batch = ctx.batch(LABEL);
        batch.clear(&conn_b);
        batch.clear(&counters_b);
        let (mut in_batch, mut planned_slots, mut planned_gathers) = (0, 0u64, 0u64);
        // both passes as (pipeline, params, work items) in order: connect over member slices, then gather
        let mut steps = vec![];
        let mut m0 = 0;
        while m0 < largest {
            steps.push((&pc, rp(m0, ms, 0), slots));
            planned_slots += slots as u64;
            m0 += ms;
        }
        for member in 0..largest {
            let mut r0 = 0;
            while r0 < round.round_rays {
                steps.push((&pg, rp(member, 0, r0), nr));
                planned_gathers += nr as u64;
                r0 += rs;
            }
        }
        for (p, params, items) in steps {
            let params = storage(ctx, "reuse params", &[params], rw())?;
            let b = bufs(&params);
            let bg = ctx.bind(p, STAGE, &b.iter().collect::<Vec<_>>())?;
            batch.dispatch(p, &[&gs.bind_group, &bg], groups_1d(items), LABEL);
            in_batch += 1;
            if in_batch == PER_SUBMIT {
                batch.submit()?;
                batch = ctx.batch(LABEL);
                in_batch = 0;
            }
        }
        batch.submit()?;
        // read per round, summed in u64: a batch's shadow rays can pass 2³²
        let c: Vec<u32> = ctx.read(&counters_b, 4)?;
        if c[0] as u64 != planned_slots || c[2] as u64 != planned_gathers {
            return Ok(Err(format!(
                "the device connected {} of {planned_slots} samples and ran {} of {planned_gathers} sums",
                c[0], c[2]
            )));
        }
        rays += c[1] as u64;
        counted += c[3] as u64;
    }
    let e: Vec<[f32; 4]> = ctx.read(&e_b, nr)?;
    st.rays = rays;
    st.mean_samples_per_record = counted as f64 / nr as f64;
    st.seconds = t0.elapsed().as_secs_f64();
    Ok(Ok((e.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect(), st)))
}
