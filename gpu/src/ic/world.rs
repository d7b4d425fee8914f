//! Stage `ic/world` on the GPU (`shaders/ic/world.wgsl`), twin of `reference::ic::world`: eye paths append their
//! cache misses with an atomic counter; the candidates are put in canonical (path) order by a radix sort on their
//! path keys, sorted on the Z-curve (radix sort of the Morton codes, stable, so ties stay in canonical order),
//! clustered (the paper's greedy cuts found by pointer jumping, compacted by a scan) and thinned to a few distinct
//! normals per cluster (compacted by a scan). The host reads back three numbers along the way (the candidate count,
//! the bounds that fix the Z-curve frame, the totals) and the chosen candidates.
//!
//! Each phase can also run alone on uploaded inputs (`sort_order`, `cluster_starts`, `select`), so the tests feed
//! it the CPU's output of the previous phase.
use crate::cache::GpuCache;
use crate::context::GpuContext;
use crate::dispatch::{camera, Batch};
use crate::layout::{Pipeline, STAGE, STEP};
use crate::scene::{storage, uniform, GpuScene};
use crate::sort::{hist_len, SortBuffers, Sorter};
use crate::types::{GpuStep, GpuWorldInfo};

use crate::error::GpuError;
use irrcache_reference::ic::world::{self as cpu, Candidate, WorldParams};
use irrcache_reference::ic::{PassKey, View};
use std::sync::Arc;

const ENTRY: &str = "ic/world.wgsl";
const LABEL: &str = irrcache_reference::stage::Stage::World.id();
/// distinct-normal slots per cluster in the shader
pub const MAX_PER_CLUSTER: u32 = 8;

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GpuWorldStats {
    pub paths: u32,
    pub candidates: usize,
    pub clusters: usize,
    pub chosen: usize,
    pub seconds_gpu: f64,
}

/// Pointer-jumping levels for n positions: 2^levels ≥ n + 1 (the chain from 0 has at most n steps).
fn levels(n: u32) -> u32 {
    (32 - n.leading_zeros()).max(1)
}

fn groups(n: u32) -> (u32, u32, u32) {
    let g = n.div_ceil(64).max(1);
    (g.min(65535), g.div_ceil(65535), 1)
}

fn rw() -> wgpu::BufferUsages {
    wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST
}

fn zeros(ctx: &GpuContext, label: &str, n: usize) -> Result<wgpu::Buffer, GpuError> {
    storage(ctx, label, &vec![0u32; n.max(1)], rw())
}

fn zeros_c(ctx: &GpuContext, label: &str, n: usize) -> Result<wgpu::Buffer, GpuError> {
    storage(ctx, label, &vec![Candidate::default(); n.max(1)], rw())
}

/// The stage's buffers for `n` candidates (bindings 0..17 of ic/world.wgsl, plus the sort's scratch).
struct Bufs {
    n: u32,
    info: wgpu::Buffer,
    cam: wgpu::Buffer,
    cands: wgpu::Buffer,
    counter: wgpu::Buffer,
    order: wgpu::Buffer,
    keys: wgpu::Buffer,
    jumps: wgpu::Buffer,
    marks: wgpu::Buffer,
    starts: wgpu::Buffer,
    slots: wgpu::Buffer,
    chosen: wgpu::Buffer,
    sorted: wgpu::Buffer,
    bounds: wgpu::Buffer,
    sel_counts: wgpu::Buffer,
    order2: wgpu::Buffer,
    keys2: wgpu::Buffer,
    hist: wgpu::Buffer,
}

impl Bufs {
    fn new(
        ctx: &GpuContext,
        n: u32,
        info: &GpuWorldInfo,
        cam: &wgpu::Buffer,
        cands: Option<wgpu::Buffer>,
        counter: Option<wgpu::Buffer>,
    ) -> Result<Bufs, GpuError> {
        let nu = n as usize;
        let pc = info.per_cluster.clamp(1, MAX_PER_CLUSTER) as usize;
        let lv = levels(n) as usize;
        ctx.check_size("world-space jump tables", (lv * (nu + 1) * 4) as u64)?;
        ctx.check_size("world-space candidates", (nu * std::mem::size_of::<Candidate>()) as u64)?;
        Ok(Bufs {
            n,
            info: storage(ctx, "world info", &[*info], rw())?,
            cam: cam.clone(),
            cands: match cands {
                Some(b) => b,
                None => zeros_c(ctx, "candidates", nu)?,
            },
            counter: match counter {
                Some(b) => b,
                None => zeros(ctx, "candidate counter", 4)?,
            },
            order: zeros(ctx, "order", nu)?,
            keys: zeros(ctx, "keys", nu)?,
            jumps: zeros(ctx, "jumps", lv * (nu + 1))?,
            marks: zeros(ctx, "marks", nu + 1)?,
            starts: zeros(ctx, "cluster starts", nu + 1)?,
            slots: zeros(ctx, "chosen slots", nu * pc)?,
            chosen: zeros_c(ctx, "chosen", nu)?,
            sorted: zeros_c(ctx, "sorted candidates", nu)?,
            bounds: storage(ctx, "bounds", &[[0f32; 4]; 2], rw())?,
            sel_counts: zeros(ctx, "chosen counts", nu + 1)?,
            order2: zeros(ctx, "order (scratch)", nu)?,
            keys2: zeros(ctx, "keys (scratch)", nu)?,
            hist: zeros(ctx, "histogram", hist_len(n))?,
        })
    }

    /// What the radix sorts order: `keys` with `order` as the values.
    fn sort_buffers(&self) -> SortBuffers<'_> {
        SortBuffers { keys: &self.keys, vals: &self.order, keys2: &self.keys2, vals2: &self.order2, hist: &self.hist }
    }
}

/// The stage's pipelines and the cache it looks up.
pub struct World<'a> {
    ctx: &'a GpuContext,
    gs: Option<&'a GpuScene>,
    cache: Option<&'a GpuCache>,
    /// the empty cache, where none is given
    none: Option<GpuCache>,
    sorter: Sorter,
}

impl<'a> World<'a> {
    /// `gs` and `cache` are needed only to trace candidates; the other phases run on uploaded inputs.
    pub fn new(
        ctx: &'a GpuContext,
        gs: Option<&'a GpuScene>,
        cache: Option<&'a GpuCache>,
    ) -> Result<World<'a>, GpuError> {
        let none = if cache.is_none() { Some(GpuCache::upload(ctx, None)?) } else { None };
        Ok(World { ctx, gs, cache, none, sorter: Sorter::new(ctx, LABEL)? })
    }

    fn pipe(&self, f: &str) -> Result<Arc<Pipeline>, GpuError> {
        if f == "candidates" && self.gs.is_none() {
            return Err(GpuError::Validation("ic/world: tracing candidates needs the scene".into()));
        }
        self.ctx.pipeline(ENTRY, f)
    }

    fn stage_group(&self, p: &Pipeline, b: &Bufs) -> Result<wgpu::BindGroup, GpuError> {
        self.ctx.bind(
            p,
            STAGE,
            &[
                &b.info,
                &b.cam,
                &b.cands,
                &b.counter,
                &b.order,
                &b.keys,
                &b.jumps,
                &b.marks,
                &b.starts,
                &b.slots,
                &b.chosen,
                &b.sorted,
                &b.bounds,
                &b.sel_counts,
            ],
        )
    }

    /// Record one dispatch of entry `f` over `wg` workgroups with `step`.
    fn run(&self, batch: &mut Batch, f: &str, b: &Bufs, step: GpuStep, wg: (u32, u32, u32)) -> Result<(), GpuError> {
        let p = self.pipe(f)?;
        let sg = self.stage_group(&p, b)?;
        let su = batch.uniform(&step);
        let eg = self.ctx.bind(&p, STEP, &[&su])?;
        // the empty group stands in for the scene where a phase traces nothing (`Pipeline::bound`)
        let g0 = self.gs.map_or(&self.ctx.empty_group, |gs| &gs.bind_group);
        let cache =
            self.cache.or(self.none.as_ref()).ok_or_else(|| GpuError::Validation("ic/world: no cache".into()))?;
        batch.dispatch(&p, &[g0, &sg, &cache.bind_group, &eg], wg, LABEL);
        Ok(())
    }

    /// Candidates (appended) → canonical order in `sorted`.
    fn key_sort(&self, batch: &mut Batch, b: &Bufs, key_bits: u32) -> Result<(), GpuError> {
        let n = b.n;
        let st = GpuStep { n, ..Default::default() };
        self.run(batch, "init_key_sort", b, st, groups(n))?;
        self.sorter.sort(self.ctx, batch, &b.sort_buffers(), n, key_bits)?;
        self.run(batch, "gather", b, st, groups(n))
    }

    /// Z-curve order of `sorted` into `order` (the frame already in `info`).
    fn morton_sort(&self, batch: &mut Batch, b: &Bufs) -> Result<(), GpuError> {
        let n = b.n;
        self.run(batch, "morton", b, GpuStep { n, ..Default::default() }, groups(n))?;
        self.sorter.sort(self.ctx, batch, &b.sort_buffers(), n, 30)?;
        Ok(())
    }

    /// Cluster openings along `order` → `starts`, the count at `marks[n]`.
    fn cluster(&self, batch: &mut Batch, b: &Bufs) -> Result<(), GpuError> {
        let n = b.n;
        let st = |shift| GpuStep { n, shift, ..Default::default() };
        self.run(batch, "cluster_next", b, st(0), groups(n + 1))?;
        let lv = levels(n);
        for r in 1..lv {
            self.run(batch, "jump", b, st(r), groups(n + 1))?;
        }
        batch.clear(&b.marks);
        self.run(batch, "mark_first", b, st(0), (1, 1, 1))?;
        for r in (0..lv).rev() {
            self.run(batch, "mark", b, st(r), groups(n))?;
        }
        self.sorter.scan(self.ctx, batch, &b.marks, n)?;
        self.run(batch, "starts_of", b, st(0), groups(n))
    }

    /// Distinct normals per cluster → `chosen`, the count at `sel_counts[n]`.
    fn select(&self, batch: &mut Batch, b: &Bufs) -> Result<(), GpuError> {
        let n = b.n;
        let st = GpuStep { n, ..Default::default() };
        self.run(batch, "select_normals", b, st, groups(n))?;
        self.sorter.scan(self.ctx, batch, &b.sel_counts, n)?;
        self.run(batch, "gather_chosen", b, st, groups(n))
    }

    /// Bounds of `sorted` → the host's Z-curve frame (as the CPU computes it) → `info`.
    fn frame(&self, b: &Bufs, info: &mut GpuWorldInfo) -> Result<f64, GpuError> {
        let mut batch = self.ctx.batch(LABEL);
        self.run(&mut batch, "bounds_of", b, GpuStep { n: b.n, ..Default::default() }, (1, 1, 1))?;
        let secs = batch.submit()?;
        let bb: Vec<[f32; 4]> = self.ctx.read(&b.bounds, 2)?;
        let (lo, hi) = (glam::Vec3::new(bb[0][0], bb[0][1], bb[0][2]), glam::Vec3::new(bb[1][0], bb[1][1], bb[1][2]));
        let (flo, inv) = cpu::morton_frame(&[
            Candidate { pos: lo.to_array(), ..Default::default() },
            Candidate { pos: hi.to_array(), ..Default::default() },
        ]);
        info.lo = flo.to_array();
        info.inv = inv;
        self.ctx.queue.write_buffer(&b.info, 0, bytemuck::bytes_of(info));
        Ok(secs)
    }

    fn upload(&self, v: &[u32], dst: &wgpu::Buffer) {
        if !v.is_empty() {
            self.ctx.queue.write_buffer(dst, 0, bytemuck::cast_slice(v));
        }
    }

    fn info(
        wp: &WorldParams,
        n_paths: u32,
        max_depth: u32,
        gather: u32,
        seed: u32,
        pass: u32,
    ) -> Result<GpuWorldInfo, GpuError> {
        if wp.per_cluster > MAX_PER_CLUSTER {
            return Err(GpuError::Validation(format!(
                "ic/world: per_cluster = {} (the GPU stage keeps at most {MAX_PER_CLUSTER} per cluster)",
                wp.per_cluster
            )));
        }
        Ok(GpuWorldInfo {
            seed,
            pass_index: pass,
            n_paths,
            max_depth,
            cluster_px: wp.cluster_px,
            cos_max: wp.normal_angle_deg.to_radians().cos(),
            per_cluster: wp.per_cluster,
            max_cluster: wp.max_cluster,
            gather,
            ..Default::default()
        })
    }

    /// The whole stage for one pass: the chosen candidates (in the CPU's order) and counts.
    /// `gather`: the cache's `IcParams::gather` (the eye paths take that many diffuse bounces before the lookup).
    pub fn run_pass(
        &self,
        view: View,
        wp: &WorldParams,
        max_depth: u32,
        gather: u32,
        key: PassKey,
    ) -> Result<(Vec<Candidate>, GpuWorldStats), GpuError> {
        let (b, mut info, mut st) = self.trace(view, wp, max_depth, gather, key)?;
        if b.n == 0 {
            return Ok((vec![], st));
        }
        st.seconds_gpu += self.frame(&b, &mut info)?;
        let mut batch = self.ctx.batch(LABEL);
        self.morton_sort(&mut batch, &b)?;
        self.cluster(&mut batch, &b)?;
        self.select(&mut batch, &b)?;
        st.seconds_gpu += batch.submit()?;
        let marks: Vec<u32> = read_at(self.ctx, &b.marks, b.n as usize)?;
        let chosen_n: Vec<u32> = read_at(self.ctx, &b.sel_counts, b.n as usize)?;
        st.clusters = marks[0] as usize;
        st.chosen = chosen_n[0] as usize;
        let chosen: Vec<Candidate> = self.ctx.read(&b.chosen, st.chosen)?;
        Ok((chosen, st))
    }

    /// Trace the eye paths and put the candidates in canonical order (in the returned buffers' `sorted`).
    fn trace(
        &self,
        view: View,
        wp: &WorldParams,
        max_depth: u32,
        gather: u32,
        key: PassKey,
    ) -> Result<(Bufs, GpuWorldInfo, GpuWorldStats), GpuError> {
        let (cam, w, h, seed, pass) = (view.cam, view.width, view.height, key.seed, key.pass);
        let n_paths = cpu::paths(w, h, wp);
        let info = Self::info(wp, n_paths, max_depth, gather, seed, pass)?;
        let camb = uniform(self.ctx, "camera", &camera(cam, w, h));
        let mut st = GpuWorldStats { paths: n_paths, ..Default::default() };
        // candidates: at most one per path
        let first =
            Bufs::new(self.ctx, 0, &info, &camb, Some(zeros_c(self.ctx, "candidates", n_paths as usize)?), None)?;
        let mut batch = self.ctx.batch(LABEL);
        self.run(&mut batch, "candidates", &first, GpuStep::default(), groups(n_paths))?;
        st.seconds_gpu += batch.submit()?;
        let n = self.ctx.read::<u32>(&first.counter, 1)?[0].min(n_paths);
        st.candidates = n as usize;
        let b = Bufs::new(self.ctx, n, &info, &camb, Some(first.cands), Some(first.counter))?;
        if n > 0 {
            let mut batch = self.ctx.batch(LABEL);
            self.key_sort(&mut batch, &b, 32 - n_paths.saturating_sub(1).leading_zeros())?;
            st.seconds_gpu += batch.submit()?;
        }
        Ok((b, info, st))
    }

    /// Phase 1 alone: the candidates of a pass in canonical order (the CPU's `candidates`).
    pub fn candidates(
        &self,
        view: View,
        wp: &WorldParams,
        max_depth: u32,
        gather: u32,
        key: PassKey,
    ) -> Result<Vec<Candidate>, GpuError> {
        let (b, _, st) = self.trace(view, wp, max_depth, gather, key)?;
        self.ctx.read(&b.sorted, st.candidates)
    }

    fn with_inputs(&self, c: &[Candidate], wp: &WorldParams) -> Result<(Bufs, GpuWorldInfo), GpuError> {
        let info = Self::info(wp, 0, 0, 0, 0, 0)?;
        let camb = uniform(self.ctx, "camera", &crate::types::GpuCamera::default());
        let b = Bufs::new(self.ctx, c.len() as u32, &info, &camb, None, None)?;
        if !c.is_empty() {
            self.ctx.queue.write_buffer(&b.sorted, 0, bytemuck::cast_slice(c));
        }
        Ok((b, info))
    }

    /// Phase 2 alone: the Z-curve order of `c` (the CPU's `sort_order`).
    pub fn sort_order(&self, c: &[Candidate]) -> Result<Vec<u32>, GpuError> {
        let (b, mut info) = self.with_inputs(c, &WorldParams::default())?;
        if c.is_empty() {
            return Ok(vec![]);
        }
        self.frame(&b, &mut info)?;
        let mut batch = self.ctx.batch(LABEL);
        self.morton_sort(&mut batch, &b)?;
        batch.submit()?;
        self.ctx.read(&b.order, c.len())
    }

    /// Phase 3 alone: the cluster cuts along `order` (the CPU's `cluster_starts`, with the final end).
    pub fn cluster_starts(&self, c: &[Candidate], order: &[u32], wp: &WorldParams) -> Result<Vec<u32>, GpuError> {
        let (b, _) = self.with_inputs(c, wp)?;
        if c.is_empty() {
            return Ok(vec![0]);
        }
        self.upload(order, &b.order);
        let mut batch = self.ctx.batch(LABEL);
        self.cluster(&mut batch, &b)?;
        batch.submit()?;
        let k = read_at(self.ctx, &b.marks, c.len())?[0] as usize;
        self.ctx.read(&b.starts, k + 1)
    }

    /// Phase 4 alone: the chosen candidates of the clusters `starts` along `order` (the CPU's `select_indices`).
    pub fn select_from(
        &self,
        c: &[Candidate],
        order: &[u32],
        starts: &[u32],
        wp: &WorldParams,
    ) -> Result<Vec<Candidate>, GpuError> {
        let (b, _) = self.with_inputs(c, wp)?;
        if c.is_empty() {
            return Ok(vec![]);
        }
        self.upload(order, &b.order);
        self.upload(starts, &b.starts);
        // select reads the cluster count at marks[n]
        let mut marks = vec![0u32; c.len() + 1];
        marks[c.len()] = starts.len().saturating_sub(1) as u32;
        self.upload(&marks, &b.marks);
        let mut batch = self.ctx.batch(LABEL);
        self.select(&mut batch, &b)?;
        batch.submit()?;
        let k = read_at(self.ctx, &b.sel_counts, c.len())?[0] as usize;
        self.ctx.read(&b.chosen, k)
    }
}

/// The one u32 at index `i` (a total written by a scan).
fn read_at(ctx: &GpuContext, buf: &wgpu::Buffer, i: usize) -> Result<Vec<u32>, GpuError> {
    ctx.read_range(buf, i, 1)
}
