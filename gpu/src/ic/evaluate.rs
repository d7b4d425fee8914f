//! Stage `ic/evaluate` on the GPU (`shaders/ic/evaluate.wgsl`): progressive hemisphere sampling of record
//! batches with the active list compacted on the device, twin of `reference::ic::evaluate`.
use crate::cache::*;
use crate::context::GpuContext;
use crate::dispatch::*;
use crate::error::GpuError;
use crate::scene::{storage, uniform, GpuScene};
use crate::types::*;
use glam::Vec3;
use irrcache_reference::ic::reuse::ReuseStats;
use irrcache_reference::ic::{evaluate::Content, IcParams, IcRecord};
use irrcache_reference::pt::PtParams;
use irrcache_reference::sampling::luminance;
use std::time::Instant;

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GpuEvalStats {
    pub records: usize,
    pub rounds: u32,
    /// records active at the start of each round (the CPU's `RoundStats::active_records`)
    pub active_per_round: Vec<u32>,
    /// rays per invocation and dispatch (after any retries)
    pub rays_per_invocation: u32,
    /// chunks per record, round by round
    pub chunks_per_record: Vec<u32>,
    pub rays_hemisphere: u64,
    pub seconds_gpu: f64,
    pub seconds_wall: f64,
    /// the error floor used (`EvalStats::floor`)
    pub floor: f64,
    /// `ic/reuse` after the last round (with `IcParams::reuse_group` > 1)
    pub reuse: irrcache_reference::ic::reuse::ReuseStats,
}

/// What `ic_evaluate` evaluates a batch of records with (the CPU's `evaluate` reads the scene's part from its
/// `PtContext`).
#[derive(Clone, Copy)]
pub struct EvalInput<'a> {
    /// the global id of the batch's first record: record i's random numbers are keyed by `first_id + i`
    pub first_id: u32,
    /// the rounds, their convergence test and path reuse
    pub params: &'a IcParams,
    /// the hemisphere paths' bounces, roulette and sampler
    pub pt: &'a PtParams,
    /// the scene's bounding radius, which sets the rays' minimum hit distance
    pub scene_radius: f32,
    /// what a record's E counts (indirect light for the cache)
    pub content: Content,
    /// the error floor; None in the build's first batch, whose first round derives it
    pub floor: Option<f64>,
}

/// Stage `ic/evaluate` on the GPU: the same rounds, sets, random numbers and convergence test as
/// `reference::ic::evaluate::evaluate`. Per round: each active record's gradient cells are split into chunks and
/// one invocation traces one (record, chunk) — records × chunks fill the GPU even when few records are active —
/// then `converge` (partials summed in chunk order, odd/even test), a scan and `compact` build the next active
/// list on the GPU; the host reads back its length only (and, in the build's first batch, the first round's sums,
/// from which it derives the error floor as the CPU does). After the last round the host finishes each record with
/// the CPU's own `finish` (gradient formulas in f64, O(records · cells)).
pub fn ic_evaluate(
    ctx: &GpuContext,
    gs: &GpuScene,
    records: &mut [IcRecord],
    input: &EvalInput,
) -> Result<GpuEvalStats, GpuError> {
    ic_evaluate_tuned(ctx, gs, records, input, EvalTuning::for_device(ctx))
}

/// How `ic_evaluate` splits its work.
#[derive(Clone, Copy, Debug)]
pub struct EvalTuning {
    /// rays per invocation and dispatch (a chunk's rays are traced over several dispatches)
    pub slice: u32,
    /// (record, chunk) invocations per round to aim for: enough to fill the device; each holds a 96-byte partial
    pub invocations: usize,
}

impl EvalTuning {
    /// Mesa 22.3's lavapipe cuts long invocations short (after a few hundred paths on the Cornell box, far fewer on
    /// Sponza), so CPU devices take short slices.
    pub fn for_device(ctx: &GpuContext) -> EvalTuning {
        let cpu = ctx.info.device_type == wgpu::DeviceType::Cpu;
        EvalTuning { slice: if cpu { 32 } else { 128 }, invocations: if cpu { 1 << 12 } else { 1 << 18 } }
    }
}

/// `ic_evaluate` with a given split: every evaluation is checked (rays counted on the GPU against rays planned)
/// and one the device cut short is redone with a quarter of the slice.
pub fn ic_evaluate_tuned(
    ctx: &GpuContext,
    gs: &GpuScene,
    records: &mut [IcRecord],
    input: &EvalInput,
    tuning: EvalTuning,
) -> Result<GpuEvalStats, GpuError> {
    let mut t = EvalTuning { slice: tuning.slice.max(1), invocations: tuning.invocations.max(1) };
    let software = crate::context::is_software(&ctx.info);
    loop {
        match ic_evaluate_sliced(ctx, gs, records, input, t)? {
            Ok(st) => return Ok(st),
            Err((traced, planned)) => match on_cut_short(software, t.slice, traced, planned) {
                Ok(slice) => {
                    log::warn!("ic/evaluate: the device traced {traced} of {planned} rays at {} rays per invocation; retrying with {slice}", t.slice);
                    t.slice = slice;
                }
                Err(e) => return Err(e),
            },
        }
    }
}

/// What a cut-short evaluation (`traced` of `planned` rays) leads to: a retry at a quarter of the slice on a
/// software adapter (lavapipe stops long invocations: a known limit), an error on a hardware GPU, where every
/// invocation must run to its end (a shader bug or a watchdog there must not hide behind a warning and a 4×
/// slow-down), and an error at one ray per invocation anywhere.
pub fn on_cut_short(software: bool, slice: u32, traced: u64, planned: u64) -> Result<u32, GpuError> {
    if !software {
        return Err(GpuError::Validation(format!(
            "ic/evaluate: the GPU traced {traced} of {planned} hemisphere rays at {slice} rays per invocation (a hardware adapter must trace them all: a shader bug or the driver's watchdog)"
        )));
    }
    if slice <= 1 {
        return Err(GpuError::Validation(format!(
            "ic/evaluate: the device traced only {traced} of {planned} hemisphere rays even at one ray per invocation"
        )));
    }
    Ok(slice / 4)
}

/// One evaluation with a given split: the stats, or (rays traced, rays planned) where the device cut invocations
/// short (the records are then left as they were).
fn ic_evaluate_sliced(
    ctx: &GpuContext,
    gs: &GpuScene,
    records: &mut [IcRecord],
    input: &EvalInput,
    tuning: EvalTuning,
) -> Result<Result<GpuEvalStats, (u64, u64)>, GpuError> {
    use irrcache_reference::ic::evaluate::{error_floor, finish, min_hit_distance, stream_seed, Acc, NCELL};
    use irrcache_reference::ic::hemisphere::hammersley_set;
    let EvalInput { first_id, params, pt, scene_radius, content, floor } = *input;
    // None: this is the build's first batch, whose first round sets the error floor
    let mut floor = floor;
    const LABEL: &str = irrcache_reference::stage::Stage::Evaluate.id();
    let (slice, target) = (tuning.slice, tuning.invocations);
    // dispatches per submission: bounded so that no single submission runs for long (watchdogs); small enough
    // that the differential test's rounds span several submissions
    const PER_SUBMIT: usize = 8;
    let t0 = Instant::now();
    let n = records.len();
    let mut st = GpuEvalStats { records: n, ..Default::default() };
    if n == 0 {
        return Ok(Ok(st));
    }
    let p = ctx.pipeline("ic/evaluate.wgsl", "main")?;
    let pc = ctx.pipeline("ic/evaluate.wgsl", "converge")?;
    let pk = ctx.pipeline("ic/evaluate.wgsl", "compact")?;
    let sorter = crate::sort::Sorter::new(ctx, LABEL)?;
    // (the records' hemisphere paths start `gather` bounces deeper: ic::evaluate's PathStart)
    let gather = if content == Content::Indirect { params.gather } else { 0 };
    let gp = GpuPtParams {
        seed: 0,
        max_diffuse_bounces: pt.max_diffuse_bounces,
        max_depth: pt.max_depth,
        rr_start: pt.rr_start,
        stratified: pt.stratified as u32,
        gather,
        ..Default::default()
    };
    let pb = uniform(ctx, "pt params", &gp);
    let rec_b = storage(ctx, "records", records, rw())?;
    let none = GpuCache::upload(ctx, None)?;
    let accs_b = storage(ctx, "eval accumulators", &vec![GpuEvalAcc { live: 1, ..Default::default() }; n], rw())?;
    ctx.check_size("gradient cells", (n * NCELL * 16) as u64)?;
    let cells_b = storage(ctx, "gradient cells", &vec![[0.0f32, 0.0, 0.0, f32::INFINITY]; n * NCELL], rw())?;
    let counts_b = storage(ctx, "cell counts", &vec![0u32; n * NCELL], rw())?;
    // the active list, ping-ponged between rounds, and the flags + their scan
    let lists = [
        storage(ctx, "active list", &(0..n as u32).collect::<Vec<u32>>(), rw())?,
        storage(ctx, "active list", &vec![0u32; n], rw())?,
    ];
    let flags = storage(ctx, "active flags", &vec![0u32; n + 1], rw())?;
    let parts_b = storage(ctx, "chunk partials", &vec![GpuEvalAcc::default(); (n * NCELL).min(target.max(n))], rw())?;
    // ic/reuse: each round's first hits stay on the device (a row of slots per active record) until the last round
    let mut keep = params.reuse_group > 1;
    // a batch whose paths do not fit one device buffer's limit goes without reuse (warned, `ReuseStats::skipped`)
    let mut too_big = false;
    if keep && params.reuse_group as usize > crate::ic::reuse::MAX_GROUP {
        return Err(GpuError::Validation(format!(
            "ic/reuse: groups of {} records; the GPU stage takes at most {}",
            params.reuse_group,
            crate::ic::reuse::MAX_GROUP
        )));
    }
    let no_samples = storage(ctx, "no reuse samples", &[crate::types::GpuReuseSample::default()], rw())?;
    let mut sample_rounds: Vec<crate::ic::reuse::SampleRound> = vec![];
    let seed = stream_seed(params.seed);
    let eps_d = min_hit_distance(scene_radius);
    let mut round_rays = params.initial_rays.max(2 * params.group_rays).next_power_of_two();
    let max_round = params.max_round_rays.max(round_rays);
    let (mut ray_base, mut round, mut cur, mut n_active) = (0u32, 0u32, 0usize, n as u32);
    let mut chunks_per_record = vec![];
    loop {
        let half = round_rays / 2;
        let mut dirs: Vec<[f32; 4]> = Vec::with_capacity(round_rays as usize);
        for set in [2 * round, 2 * round + 1] {
            let h = hammersley_set(half, params.group_rays, seed, set);
            dirs.extend(h.dirs.iter().zip(&h.cell).map(|(d, &c)| [d.x, d.y, d.z, f32::from_bits(c as u32)]));
        }
        // rays sorted by (cell, set, index) — a stable sort of the set-major order — and each cell's range
        let cell = |r: &u32| dirs[*r as usize][3].to_bits();
        let mut ray_ids: Vec<u32> = (0..round_rays).collect();
        ray_ids.sort_by_key(cell);
        let mut cell_off = vec![0u32; NCELL + 1];
        for r in &ray_ids {
            cell_off[cell(r) as usize + 1] += 1;
        }
        for c in 0..NCELL {
            cell_off[c + 1] += cell_off[c];
        }
        let sorted: Vec<[f32; 4]> = ray_ids.iter().map(|&r| dirs[r as usize]).collect();
        // chunks of whole cells per record: as many as fill the GPU, a power of two dividing NCELL
        let mut n_chunks = NCELL;
        while n_chunks > 1 && n_active as usize * n_chunks > target {
            n_chunks /= 2;
        }
        chunks_per_record.push(n_chunks as u32);
        let cpc = NCELL / n_chunks;
        let longest = (0..n_chunks).map(|c| cell_off[(c + 1) * cpc] - cell_off[c * cpc]).max().unwrap_or(0);
        let size = n_active as u64 * round_rays as u64 * std::mem::size_of::<crate::types::GpuReuseSample>() as u64;
        // the rounds' paths stay until the last round: all of them, with ic/reuse's connections, within one
        // buffer's limit (a budget wgpu can check; running out of device memory would end the build)
        let kept = crate::ic::reuse::reuse_bytes(
            sample_rounds
                .iter()
                .map(|r| r.list.len() as u64 * r.round_rays as u64)
                .chain([n_active as u64 * round_rays as u64]),
        );
        if keep && ctx.check_size("path reuse samples", kept).is_err() {
            log::warn!("ic/reuse: the batch's paths up to this round ({n_active} records × {round_rays} rays; {kept} bytes in all) exceed one device buffer's limit; this batch of {n} records goes without path reuse");
            (keep, too_big) = (false, true);
            sample_rounds.clear();
        }
        let samples_b = if keep {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("reuse samples"),
                size,
                usage: wgpu::BufferUsages::STORAGE | rw(),
                mapped_at_creation: false,
            })
        } else {
            no_samples.clone()
        };
        let db = storage(ctx, "hemisphere sets", &sorted, rw())?;
        let ib = storage(ctx, "ray ids", &ray_ids, rw())?;
        let ob = storage(ctx, "cell offsets", &cell_off, rw())?;
        let wg = groups_1d(n_active as usize);
        let wg_chunks = groups_1d(n_active as usize * n_chunks);
        let ep = |k_begin: u32, error_floor: f64, add_partials: bool| GpuEvalParams {
            seed,
            first_id,
            ray_base,
            half,
            n_active,
            count_first_emission: (content == Content::Total) as u32,
            tmin0: eps_d * 10.0,
            eps_d,
            k_begin,
            k_count: slice,
            round_rays,
            accuracy: params.accuracy,
            n_chunks: n_chunks as u32,
            error_floor: error_floor as f32,
            add_partials: add_partials as u32,
            count_first_env: (content == Content::Total || params.cache_environment) as u32,
            keep_paths: keep as u32,
        };
        let list = &lists[cur];
        let mut batch = ctx.batch(LABEL);
        batch.clear(&parts_b);
        let mut in_batch = 0;
        let mut k0 = 0;
        while k0 < longest {
            let epb = storage(ctx, "eval params", &[ep(k0, 0.0, true)], rw())?;
            let bg = ctx.bind(
                &p,
                STAGE,
                &[&pb, &epb, &rec_b, list, &db, &accs_b, &cells_b, &counts_b, &ib, &ob, &parts_b, &samples_b],
            )?;
            batch.dispatch(&p, &[&gs.bind_group, &bg, &none.bind_group], wg_chunks, LABEL);
            k0 += slice;
            in_batch += 1;
            if in_batch == PER_SUBMIT {
                // submit before opening the next batch: error scopes pop in reverse order of their push
                st.seconds_gpu += batch.submit()?;
                batch = ctx.batch(LABEL);
                in_batch = 0;
            }
        }
        let bx = ctx.bind(&pc, STEP, &[&flags, &lists[1 - cur]])?;
        let epb = storage(ctx, "eval params", &[ep(0, floor.unwrap_or(0.0), true)], rw())?;
        let bg = ctx.bind(
            &pc,
            STAGE,
            &[&pb, &epb, &rec_b, list, &db, &accs_b, &cells_b, &counts_b, &ib, &ob, &parts_b, &samples_b],
        )?;
        batch.dispatch(&pc, &[&gs.bind_group, &bg, &none.bind_group, &bx], wg, LABEL);
        if floor.is_none() {
            // the first round of the build's first batch: its sums set the floor (as on the CPU), then converge
            // judges again without adding
            st.seconds_gpu += batch.submit()?;
            let sums: Vec<GpuEvalAcc> = ctx.read(&accs_b, n)?;
            let f = error_floor(params.error_floor, sums.iter().map(|g| (Vec3::from(g.s0) + Vec3::from(g.s1), g.n)));
            floor = Some(f);
            batch = ctx.batch(LABEL);
            let epb = storage(ctx, "eval params", &[ep(0, f, false)], rw())?;
            let bg = ctx.bind(
                &pc,
                STAGE,
                &[&pb, &epb, &rec_b, list, &db, &accs_b, &cells_b, &counts_b, &ib, &ob, &parts_b, &samples_b],
            )?;
            batch.dispatch(&pc, &[&gs.bind_group, &bg, &none.bind_group, &bx], wg, LABEL);
        }
        sorter.scan(ctx, &mut batch, &flags, n_active)?;
        batch.dispatch(&pk, &[&gs.bind_group, &bg, &none.bind_group, &bx], wg, LABEL);
        st.seconds_gpu += batch.submit()?;
        let next = ctx.read_range::<u32>(&flags, n_active as usize, 1)?[0];
        if keep {
            sample_rounds.push(crate::ic::reuse::SampleRound {
                samples: samples_b,
                list: ctx.read(list, n_active as usize)?,
                round_rays,
            });
        }
        st.active_per_round.push(n_active);
        st.rays_hemisphere += round_rays as u64 * n_active as u64;
        st.rounds += 1;
        ray_base += round_rays;
        cur = 1 - cur;
        n_active = next;
        if round_rays >= max_round || n_active == 0 {
            break;
        }
        // capped at the largest round (rounded up to a power of two, as every round is)
        round_rays = round_rays.saturating_mul(params.round_growth.max(2)).min(max_round.next_power_of_two());
        round += 1;
    }
    let accs: Vec<GpuEvalAcc> = ctx.read(&accs_b, n)?;
    let cells: Vec<[f32; 4]> = ctx.read(&cells_b, n * NCELL)?;
    let counts: Vec<u32> = ctx.read(&counts_b, n * NCELL)?;
    // every planned ray traced? (each ray counts once in its gradient cell)
    let traced: u64 = counts.iter().map(|&c| c as u64).sum();
    let planned: u64 = accs.iter().map(|g| g.n as u64).sum();
    if traced != planned {
        return Ok(Err((traced, planned)));
    }
    for (i, (rec, g)) in records.iter_mut().zip(&accs).enumerate() {
        let mut a = Acc::new();
        a.s = [Vec3::from(g.s0).as_dvec3(), Vec3::from(g.s1).as_dvec3()];
        a.s2 = g.s2 as f64;
        a.n = g.n;
        a.hmd_n = g.hmd_n;
        a.hmd_inv = g.hmd_inv as f64;
        a.rot = [Vec3::from(g.rot0).as_dvec3(), Vec3::from(g.rot1).as_dvec3(), Vec3::from(g.rot2).as_dvec3()];
        a.error = g.error as f64;
        a.active = g.live != 0;
        for c in 0..NCELL {
            let v = cells[i * NCELL + c];
            a.cell_l[c] = Vec3::new(v[0], v[1], v[2]).as_dvec3();
            a.cell_d[c] = v[3];
            a.cell_n[c] = counts[i * NCELL + c];
        }
        finish(rec, &a, params);
    }
    let err = irrcache_reference::ic::evaluate::mean_rel_error(
        accs.iter().map(|g| (luminance(Vec3::from(g.s0) + Vec3::from(g.s1)) as f64, g.s2 as f64, g.n)),
    );
    st.reuse.mean_rel_error = err;
    if too_big || (keep && !irrcache_reference::ic::evaluate::reuses(params, err)) {
        st.reuse.skipped = true;
    } else if keep {
        let n_rays: Vec<u32> = accs.iter().map(|g| g.n).collect();
        let kept = crate::ic::reuse::ReuseRounds {
            records,
            rec_b: &rec_b,
            rays: &n_rays,
            rounds: &sample_rounds,
            group: params.reuse_group as usize,
            tmin: eps_d * 10.0,
        };
        let (e, rst) = crate::ic::reuse::reuse_rounds(ctx, gs, &kept)?;
        for (r, e) in records.iter_mut().zip(e) {
            irrcache_reference::ic::reuse::set_irradiance(r, e);
        }
        st.reuse = ReuseStats { mean_rel_error: err, ..rst };
    }
    st.seconds_wall = t0.elapsed().as_secs_f64();
    st.rays_per_invocation = slice;
    st.chunks_per_record = chunks_per_record;
    st.floor = floor.unwrap_or(0.0);
    Ok(Ok(st))
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_cut_short_evaluation_is_retried_on_software_only() {
        assert_eq!(super::on_cut_short(true, 128, 10, 100).unwrap(), 32);
        let e = super::on_cut_short(true, 1, 10, 100).unwrap_err().to_string();
        assert!(e.contains("even at one ray per invocation"), "{e}");
        let e = super::on_cut_short(false, 128, 10, 100).unwrap_err().to_string();
        assert!(e.contains("10 of 100") && e.contains("hardware adapter"), "{e}");
    }
}
