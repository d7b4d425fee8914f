//! The GPU stages, each a function from plain data to plain data (upload, dispatch, read back), so a test can feed
//! one stage the CPU's input and compare its output with the CPU stage's: `raycast`, `gbuffer`, `pt`, and the RNG
//! probe. Each dispatch is timed with timestamp queries where the device has them (else wall time).
use crate::context::GpuContext;
use crate::scene::{layout, storage, uniform, GpuScene};
use crate::types::*;
use crate::GpuError;
use irrcache_reference::accel::Ray;
use irrcache_reference::gbuffer::{GBuffer, GPixel};
use irrcache_reference::ic::{evaluate::Content, octree::OctNode, primary::{FinalParams, PrimaryIrradiance}, IcParams, IcRecord, IrradianceCache};
use irrcache_reference::image::Image;
use irrcache_reference::pt::PtParams;
use irrcache_reference::scene::Camera;
use glam::Vec3;
use std::sync::Arc;
use std::time::Instant;

pub struct Pipeline {
    pub pipeline: wgpu::ComputePipeline,
    pub stage_layout: wgpu::BindGroupLayout,
    /// layouts of the groups after the stage's (from `pipeline_at`'s `extra` kinds)
    pub extra_layouts: Vec<wgpu::BindGroupLayout>,
}

impl GpuContext {
    pub fn pipeline(&self, entry: &str, scene: Option<&wgpu::BindGroupLayout>, stage_kinds: &str) -> Result<Arc<Pipeline>, GpuError> {
        self.pipeline_at(entry, "main", scene, stage_kinds, &[])
    }

    /// A pipeline with bind groups [scene?, stage, extra...] (kinds as in `scene::layout`), compiled once per
    /// context: the IC build calls its stages every pass, and compiling is slow on lavapipe.
    pub fn pipeline_at(&self, entry: &str, function: &str, scene: Option<&wgpu::BindGroupLayout>, stage_kinds: &str, extra: &[&str]) -> Result<Arc<Pipeline>, GpuError> {
        // every scene layout has the same entries (wgpu deduplicates equal layouts), so the key need not name it
        let key = format!("{entry}|{function}|{}|{stage_kinds}|{}|{}", scene.is_some(), extra.join(","), self.trusted);
        if let Some(p) = self.pipelines.lock().unwrap().get(&key) {
            return Ok(p.clone());
        }
        let module = self.shader(entry)?;
        let stage_layout = layout(self, entry, stage_kinds);
        let extra_layouts: Vec<wgpu::BindGroupLayout> = extra.iter().map(|k| layout(self, entry, k)).collect();
        let mut layouts: Vec<Option<&wgpu::BindGroupLayout>> = match scene {
            Some(s) => vec![Some(s), Some(&stage_layout)],
            None => vec![Some(&stage_layout)],
        };
        layouts.extend(extra_layouts.iter().map(Some));
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let pl = self.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor { label: Some(entry), bind_group_layouts: &layouts, immediate_size: 0 });
        let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&pl),
            module: &module,
            entry_point: Some(function),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader(format!("{entry}: {e}")));
        }
        let p = Arc::new(Pipeline { pipeline, stage_layout, extra_layouts });
        self.pipelines.lock().unwrap().insert(key, p.clone());
        Ok(p)
    }

    /// Bind buffers to the `i`-th extra group of a pipeline.
    pub fn bind_extra(&self, p: &Pipeline, i: usize, bufs: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = bufs.iter().enumerate().map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() }).collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &p.extra_layouts[i], entries: &entries })
    }

    /// Record several dispatches into one submission (one wait instead of one per dispatch).
    pub fn batch(&self, label: &str) -> Batch<'_> {
        Batch::new(self, label)
    }

    pub fn bind(&self, p: &Pipeline, bufs: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = bufs.iter().enumerate().map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: b.as_entire_binding() }).collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &p.stage_layout, entries: &entries })
    }

    /// One compute pass; returns its duration in seconds (GPU timestamps when available), also summed per label
    /// into `stage_seconds`.
    pub fn dispatch(&self, p: &Pipeline, groups: &[&wgpu::BindGroup], wg: (u32, u32, u32), label: &str) -> Result<f64, GpuError> {
        let secs = self.dispatch_once(p, groups, wg, label)?;
        *self.stage_seconds.lock().unwrap().entry(label.to_string()).or_insert(0.0) += secs;
        Ok(secs)
    }

    fn dispatch_once(&self, p: &Pipeline, groups: &[&wgpu::BindGroup], wg: (u32, u32, u32), label: &str) -> Result<f64, GpuError> {
        let qs = self.timestamps.then(|| self.device.create_query_set(&wgpu::QuerySetDescriptor { label: Some(label), ty: wgpu::QueryType::Timestamp, count: 2 }));
        let resolve = qs.as_ref().map(|_| self.device.create_buffer(&wgpu::BufferDescriptor { label: None, size: 16, usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC, mapped_at_creation: false }));
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let t0 = Instant::now();
        let mut enc = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        {
            let tw = qs.as_ref().map(|q| wgpu::ComputePassTimestampWrites { query_set: q, beginning_of_pass_write_index: Some(0), end_of_pass_write_index: Some(1) });
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(label), timestamp_writes: tw });
            pass.set_pipeline(&p.pipeline);
            for (i, g) in groups.iter().enumerate() {
                pass.set_bind_group(i as u32, Some(*g), &[]);
            }
            pass.dispatch_workgroups(wg.0, wg.1, wg.2);
        }
        if let (Some(q), Some(r)) = (&qs, &resolve) {
            enc.resolve_query_set(q, 0..2, r, 0);
        }
        self.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Validation(format!("{label}: {e}")));
        }
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        let wall = t0.elapsed().as_secs_f64();
        if let Some(r) = &resolve {
            let ts: Vec<u64> = self.read(r, 2)?;
            if ts[1] > ts[0] {
                return Ok((ts[1] - ts[0]) as f64 * self.queue.get_timestamp_period() as f64 * 1e-9);
            }
        }
        Ok(wall)
    }

    /// Copy `n` elements of a buffer back to the host.
    pub fn read<T: bytemuck::Pod>(&self, buf: &wgpu::Buffer, n: usize) -> Result<Vec<T>, GpuError> {
        self.read_range(buf, 0, n)
    }

    /// Copy elements `first..first + n` of a buffer back to the host.
    pub fn read_range<T: bytemuck::Pod>(&self, buf: &wgpu::Buffer, first: usize, n: usize) -> Result<Vec<T>, GpuError> {
        let size = (n * std::mem::size_of::<T>()) as u64;
        let offset = (first * std::mem::size_of::<T>()) as u64;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor { label: Some("readback"), size: size.max(4), usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST, mapped_at_creation: false });
        let mut enc = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
        enc.copy_buffer_to_buffer(buf, offset, &staging, 0, size);
        self.queue.submit([enc.finish()]);
        let slice = staging.slice(..size);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        rx.recv().map_err(|e| GpuError::Map(e.to_string()))?.map_err(|e| GpuError::Map(e.to_string()))?;
        let view = slice.get_mapped_range().map_err(|e| GpuError::Map(e.to_string()))?;
        let out = bytemuck::cast_slice::<u8, T>(&view).to_vec();
        drop(view);
        staging.unmap();
        Ok(out)
    }
}

/// Dispatches recorded into one command encoder and submitted together; each compute pass gets its own timestamp
/// pair (up to `MAX_TIMED` passes), summed per label into `GpuContext::stage_seconds` on `submit`.
pub struct Batch<'a> {
    ctx: &'a GpuContext,
    enc: wgpu::CommandEncoder,
    qs: Option<wgpu::QuerySet>,
    labels: Vec<String>,
    label: String,
    scope: Option<wgpu::ErrorScopeGuard>,
}

const MAX_TIMED: u32 = 512;

impl<'a> Batch<'a> {
    fn new(ctx: &'a GpuContext, label: &str) -> Batch<'a> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        let qs = ctx.timestamps.then(|| ctx.device.create_query_set(&wgpu::QuerySetDescriptor { label: Some(label), ty: wgpu::QueryType::Timestamp, count: 2 * MAX_TIMED }));
        Batch { ctx, enc, qs, labels: vec![], label: label.to_string(), scope: Some(scope) }
    }

    /// One compute pass of `p` with bind groups in order (scene?, stage, extra...).
    pub fn dispatch(&mut self, p: &Pipeline, groups: &[&wgpu::BindGroup], wg: (u32, u32, u32), label: &str) {
        let k = self.labels.len() as u32;
        let tw = self.qs.as_ref().filter(|_| k < MAX_TIMED).map(|q| wgpu::ComputePassTimestampWrites { query_set: q, beginning_of_pass_write_index: Some(2 * k), end_of_pass_write_index: Some(2 * k + 1) });
        let mut pass = self.enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(label), timestamp_writes: tw });
        pass.set_pipeline(&p.pipeline);
        for (i, g) in groups.iter().enumerate() {
            pass.set_bind_group(i as u32, Some(*g), &[]);
        }
        pass.dispatch_workgroups(wg.0, wg.1, wg.2);
        drop(pass);
        self.labels.push(label.to_string());
    }

    /// Zero a buffer (whole) before a later pass of the batch.
    pub fn clear(&mut self, buf: &wgpu::Buffer) {
        self.enc.clear_buffer(buf, 0, None);
    }

    /// A small uniform for one dispatch (its own buffer: queue writes would all land before the submission).
    pub fn uniform<T: bytemuck::Pod>(&self, v: &T) -> wgpu::Buffer {
        use wgpu::util::DeviceExt;
        self.ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some("step"), contents: bytemuck::bytes_of(v), usage: wgpu::BufferUsages::UNIFORM })
    }

    /// Submit, wait, and account the GPU seconds per label; returns the total.
    pub fn submit(mut self) -> Result<f64, GpuError> {
        let n = (self.labels.len() as u32).min(MAX_TIMED);
        let resolve = self.qs.as_ref().filter(|_| n > 0).map(|q| {
            let r = self.ctx.device.create_buffer(&wgpu::BufferDescriptor { label: None, size: 16 * n as u64, usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC, mapped_at_creation: false });
            self.enc.resolve_query_set(q, 0..2 * n, &r, 0);
            r
        });
        let t0 = Instant::now();
        self.ctx.queue.submit([self.enc.finish()]);
        if let Some(e) = pollster::block_on(self.scope.take().unwrap().pop()) {
            return Err(GpuError::Validation(format!("{}: {e}", self.label)));
        }
        let _ = self.ctx.device.poll(wgpu::PollType::wait_indefinitely());
        let wall = t0.elapsed().as_secs_f64();
        let mut per = vec![0.0f64; self.labels.len()];
        let mut timed = false;
        if let Some(r) = &resolve {
            let ts: Vec<u64> = self.ctx.read(r, 2 * n as usize)?;
            let period = self.ctx.queue.get_timestamp_period() as f64 * 1e-9;
            for k in 0..n as usize {
                if ts[2 * k + 1] > ts[2 * k] {
                    per[k] = (ts[2 * k + 1] - ts[2 * k]) as f64 * period;
                    timed = true;
                }
            }
        }
        if !timed && !per.is_empty() {
            // no timestamps: the wall time, spread evenly (an approximation the stats name as such)
            let each = wall / per.len() as f64;
            per.iter_mut().for_each(|x| *x = each);
        }
        let mut m = self.ctx.stage_seconds.lock().unwrap();
        for (l, s) in self.labels.iter().zip(&per) {
            *m.entry(l.clone()).or_insert(0.0) += s;
        }
        Ok(per.iter().sum())
    }
}

fn rw() -> wgpu::BufferUsages {
    wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST
}

pub fn camera(cam: &Camera, w: u32, h: u32) -> GpuCamera {
    GpuCamera {
        position: cam.position.to_array(),
        tan_half_fov: (0.5 * cam.yfov).tan(),
        right: cam.right.to_array(),
        width: w,
        up: cam.up.to_array(),
        height: h,
        forward: cam.forward.to_array(),
        _pad: 0,
    }
}

/// 1D work over `n` items in workgroups of 64, split over x and y (x ≤ 65535 groups).
fn groups_1d(n: usize) -> (u32, u32, u32) {
    let g = (n as u32).div_ceil(64).max(1);
    (g.min(65535), g.div_ceil(65535), 1)
}

fn gpu_rays(rays: &[Ray]) -> Vec<GpuRay> {
    rays.iter().map(|r| GpuRay { origin: r.origin.to_array(), tmin: r.tmin, dir: r.dir.to_array(), tmax: r.tmax.min(f32::MAX) }).collect()
}

/// Closest hit and occlusion of each ray.
pub fn raycast(ctx: &GpuContext, gs: &GpuScene, rays: &[Ray]) -> Result<(Vec<GpuHit>, f64), GpuError> {
    raycast_with(ctx, gs, rays, "main")
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Query {
    Closest,
    Occluded,
}

/// Seconds (timestamps) to answer one kind of query for all rays (best of `repeats` dispatches).
pub fn ray_rate(ctx: &GpuContext, gs: &GpuScene, rays: &[Ray], q: Query, repeats: u32) -> Result<f64, GpuError> {
    let f = match q {
        Query::Closest => "closest_only",
        Query::Occluded => "occluded_only",
    };
    let p = ctx.pipeline_at("raycast.wgsl", f, Some(&gs.layout), "sw", &[])?;
    let gr = gpu_rays(rays);
    let rb = storage(ctx, "rays", &gr, rw())?;
    let hb = storage(ctx, "hits", &vec![GpuHit::default(); rays.len()], rw())?;
    let bg = ctx.bind(&p, &[&rb, &hb]);
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        best = best.min(ctx.dispatch(&p, &[&gs.bind_group, &bg], groups_1d(rays.len()), "raycast")?);
    }
    Ok(best)
}

fn raycast_with(ctx: &GpuContext, gs: &GpuScene, rays: &[Ray], function: &str) -> Result<(Vec<GpuHit>, f64), GpuError> {
    let p = ctx.pipeline_at("raycast.wgsl", function, Some(&gs.layout), "sw", &[])?;
    let gr = gpu_rays(rays);
    let rb = storage(ctx, "rays", &gr, rw())?;
    let hb = storage(ctx, "hits", &vec![GpuHit::default(); rays.len()], rw())?;
    let bg = ctx.bind(&p, &[&rb, &hb]);
    let secs = ctx.dispatch(&p, &[&gs.bind_group, &bg], groups_1d(rays.len()), "raycast")?;
    Ok((ctx.read(&hb, rays.len())?, secs))
}

pub fn gbuffer(ctx: &GpuContext, gs: &GpuScene, cam: &Camera, w: u32, h: u32) -> Result<(GBuffer, f64), GpuError> {
    let p = ctx.pipeline("gbuffer.wgsl", Some(&gs.layout), "uw")?;
    let cb = uniform(ctx, "camera", &camera(cam, w, h));
    let n = (w * h) as usize;
    let gb = storage(ctx, "gbuffer", &vec![GPixel::default(); n], rw())?;
    let bg = ctx.bind(&p, &[&cb, &gb]);
    let secs = ctx.dispatch(&p, &[&gs.bind_group, &bg], (w.div_ceil(8), h.div_ceil(8), 1), "gbuffer")?;
    Ok((GBuffer { width: w, height: h, pixels: ctx.read(&gb, n)? }, secs))
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GpuPtStats {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub dispatches: u32,
    pub seconds_gpu: f64,
    pub seconds_wall: f64,
    pub rays_closest: u64,
    pub rays_shadow: u64,
    pub rays_per_second: f64,
    pub samples_per_second: f64,
    pub ic_lookups: u64,
    pub ic_misses: u64,
    /// cached vertices served by the pixel's ic/primary interpolation
    pub ic_reused: u64,
    /// the IC final render's ic/primary stage (wall seconds, not in `seconds_wall`)
    pub seconds_primary: f64,
}

/// What the GPU IC final render reads: the cache, the per-pixel `ic/primary` interpolation (None: every cached
/// vertex walks the octree) and the light samples at a cached vertex (twin of `pt::FinalCache`).
pub struct GpuFinal<'a> {
    pub cache: &'a GpuCache,
    pub primary: Option<&'a wgpu::Buffer>,
    pub light_samples: u32,
}

/// Stage `ic/primary` on the GPU: the cache at every pixel centre's primary hit (one `PrimaryIrradiance` per
/// pixel, left on the device for the final render; read it back with `ctx.read`).
pub fn ic_primary(ctx: &GpuContext, gs: &GpuScene, cache: &GpuCache, cam: &Camera, w: u32, h: u32) -> Result<wgpu::Buffer, GpuError> {
    let p = ctx.pipeline_at("ic_primary.wgsl", "main", Some(&gs.layout), "uwsssssss", &[])?;
    let n = (w * h) as usize;
    ctx.check_size("ic/primary", (n * std::mem::size_of::<PrimaryIrradiance>()) as u64)?;
    let cb = uniform(ctx, "camera", &camera(cam, w, h));
    let ob = storage(ctx, "ic/primary", &vec![PrimaryIrradiance::default(); n], rw())?;
    let dummy = storage(ctx, "unused", &[0u32], rw())?;
    let [c0, c1, c2, c3] = &cache.buffers;
    let bg = ctx.bind(&p, &[&cb, &ob, &dummy, &dummy, &dummy, c0, c1, c2, c3]);
    ctx.dispatch(&p, &[&gs.bind_group, &bg], (w.div_ceil(8), h.div_ceil(8), 1), "ic/primary")?;
    Ok(ob)
}

/// The IC final render on the GPU (twin of `ic::primary::final_render`): the cache uploaded, `ic/primary` when
/// `fp.primary`, then the path tracer reading both.
#[allow(clippy::too_many_arguments)]
pub fn ic_final_render(ctx: &GpuContext, gs: &GpuScene, cache: &IrradianceCache, fp: &FinalParams, cam: &Camera, w: u32, h: u32, params: &PtParams, spp: u32, seconds: Option<f64>) -> Result<GpuRender, GpuError> {
    let gc = GpuCache::upload(ctx, Some(cache))?;
    let t = Instant::now();
    let primary = if fp.primary { Some(ic_primary(ctx, gs, &gc, cam, w, h)?) } else { None };
    let seconds_primary = t.elapsed().as_secs_f64();
    let fin = GpuFinal { cache: &gc, primary: primary.as_ref(), light_samples: fp.light_samples };
    let mut r = pt_with_cache(ctx, gs, Some(&fin), cam, w, h, params, spp, seconds)?;
    r.stats.seconds_primary = seconds_primary;
    Ok(r)
}

/// The irradiance cache on the GPU: records, flattened octree nodes and references as uploaded Pod arrays.
pub struct GpuCache {
    pub buffers: [wgpu::Buffer; 4],
}

impl GpuCache {
    pub fn upload(ctx: &GpuContext, cache: Option<&IrradianceCache>) -> Result<GpuCache, GpuError> {
        let u = wgpu::BufferUsages::empty();
        let (records, nodes, refs, info) = match cache {
            Some(c) => (
                storage(ctx, "ic records", &c.records, u)?,
                storage(ctx, "octree nodes", &c.octree.nodes, u)?,
                storage(ctx, "octree refs", &c.octree.refs, u)?,
                GpuCacheInfo { origin: c.octree.header.origin, size: c.octree.header.size, kappa: c.params.kappa, min_weight: c.params.min_weight, gradients: c.params.gradients as u32, enabled: 1 },
            ),
            None => (
                storage::<IcRecord>(ctx, "ic records", &[], u)?,
                storage(ctx, "octree nodes", &[OctNode { child_base: u32::MAX, ..Default::default() }], u)?,
                storage::<u32>(ctx, "octree refs", &[], u)?,
                GpuCacheInfo::default(),
            ),
        };
        let ub = storage(ctx, "cache info", &[info], u)?;
        Ok(GpuCache { buffers: [records, nodes, refs, ub] })
    }
}

pub struct GpuRender {
    pub image: Image,
    pub variance: Image,
    pub stats: GpuPtStats,
}

/// Path trace `spp` samples per pixel (samples 0..spp of the shared stream), or until `seconds` pass, in dispatches
/// sized to stay short. Same estimator and random numbers as `reference::pt`.
pub fn pt(ctx: &GpuContext, gs: &GpuScene, cam: &Camera, w: u32, h: u32, params: &PtParams, spp: u32, seconds: Option<f64>) -> Result<GpuRender, GpuError> {
    pt_with_cache(ctx, gs, None, cam, w, h, params, spp, seconds)
}

/// The path tracer, or with `cache` the IC final render (§3.3), on the GPU.
#[allow(clippy::too_many_arguments)]
pub fn pt_with_cache(ctx: &GpuContext, gs: &GpuScene, fin: Option<&GpuFinal>, cam: &Camera, w: u32, h: u32, params: &PtParams, spp: u32, seconds: Option<f64>) -> Result<GpuRender, GpuError> {
    let none;
    let cache = match fin {
        Some(f) => f.cache,
        None => {
            none = GpuCache::upload(ctx, None)?;
            &none
        }
    };
    let p = ctx.pipeline_at("pt.wgsl", "main", Some(&gs.layout), "uuwwwsssss", &[])?;
    let n = (w * h) as usize;
    let cb = uniform(ctx, "camera", &camera(cam, w, h));
    let primary = fin.and_then(|f| f.primary);
    let mut gp = GpuPtParams {
        seed: params.seed,
        max_diffuse_bounces: params.max_diffuse_bounces,
        max_depth: params.max_depth,
        rr_start: params.rr_start,
        sample_begin: 0,
        sample_count: 1,
        light_samples: fin.map_or(1, |f| f.light_samples.max(1)),
        primary: primary.is_some() as u32,
        stratified: params.stratified as u32,
        ..Default::default()
    };
    let pb = uniform(ctx, "pt params", &gp);
    let s1 = storage(ctx, "sums", &vec![[0f32; 4]; n], rw())?;
    let s2 = storage(ctx, "sums2", &vec![[0f32; 4]; n], rw())?;
    let cnt = storage(ctx, "counts", &vec![[0u32; 4]; 2 * n], rw())?;
    let no_primary;
    let primary = match primary {
        Some(b) => b,
        None => {
            no_primary = storage(ctx, "ic/primary (unused)", &[PrimaryIrradiance::default()], rw())?;
            &no_primary
        }
    };
    let [cr, cn, cf, ci] = &cache.buffers;
    let bg = ctx.bind(&p, &[&cb, &pb, &s1, &s2, &cnt, cr, cn, cf, ci, primary]);
    let mut st = GpuPtStats { width: w, height: h, ..Default::default() };
    let t0 = Instant::now();
    let mut done = 0u32;
    let mut batch = 1u32;
    while done < spp {
        gp.sample_begin = done;
        gp.sample_count = batch.min(spp - done);
        ctx.queue.write_buffer(&pb, 0, bytemuck::bytes_of(&gp));
        let secs = ctx.dispatch(&p, &[&gs.bind_group, &bg], (w.div_ceil(8), h.div_ceil(8), 1), "pt")?;
        st.seconds_gpu += secs;
        st.dispatches += 1;
        done += gp.sample_count;
        if let Some(limit) = seconds {
            if t0.elapsed().as_secs_f64() >= limit {
                break;
            }
        }
        // keep dispatches around 50 ms (no watchdog on compute devices, but stay responsive); on a CPU device
        // (lavapipe) at most 32 paths per invocation: longer per-invocation loops stopped early there
        let cap = if ctx.info.device_type == wgpu::DeviceType::Cpu { 32 } else { 256 };
        if secs < 0.025 && batch < cap {
            batch *= 2;
        }
    }
    st.seconds_wall = t0.elapsed().as_secs_f64();
    st.spp = done;
    let a: Vec<[f32; 4]> = ctx.read(&s1, n)?;
    let b: Vec<[f32; 4]> = ctx.read(&s2, n)?;
    let c: Vec<[u32; 4]> = ctx.read(&cnt, 2 * n)?;
    if let Some(i) = a.iter().position(|v| v[3] as u32 != done) {
        return Err(GpuError::Validation(format!("pt: pixel {i} got {} of {done} samples (the device dropped work)", a[i][3])));
    }
    let mut image = Image::new(w, h);
    let mut variance = Image::new(w, h);
    for i in 0..n {
        let k = a[i][3].max(1.0) as f64;
        let m = Vec3::new(a[i][0], a[i][1], a[i][2]).as_dvec3() / k;
        let m2 = Vec3::new(b[i][0], b[i][1], b[i][2]).as_dvec3() / k;
        image.data[i] = m.as_vec3();
        variance.data[i] = if k > 1.0 { ((m2 - m * m).max(glam::DVec3::ZERO) * (k / (k - 1.0)) / k).as_vec3() } else { Vec3::ZERO };
        let (c, c2) = (c[2 * i], c[2 * i + 1]);
        st.rays_closest += c[0] as u64;
        st.rays_shadow += c[1] as u64;
        st.ic_lookups += c[2] as u64;
        st.ic_misses += c[3] as u64;
        st.ic_reused += c2[0] as u64;
    }
    let secs = st.seconds_gpu.max(1e-9);
    st.rays_per_second = (st.rays_closest + st.rays_shadow) as f64 / secs;
    st.samples_per_second = (n as f64 * done as f64) / secs;
    Ok(GpuRender { image, variance, stats: st })
}

/// The shared RNG on the GPU, for the golden vectors.
pub fn rng_probe(ctx: &GpuContext, keys: &[[u32; 4]]) -> Result<Vec<u32>, GpuError> {
    let p = ctx.pipeline("test/rng_probe.wgsl", None, "sw")?;
    let kb = storage(ctx, "keys", keys, rw())?;
    let ob = storage(ctx, "out", &vec![0u32; keys.len()], rw())?;
    let bg = ctx.bind(&p, &[&kb, &ob]);
    ctx.dispatch(&p, &[&bg], groups_1d(keys.len()), "rng")?;
    ctx.read(&ob, keys.len())
}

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
}

/// Stage `ic/evaluate` on the GPU: the same rounds, sets, random numbers and convergence test as
/// `reference::ic::evaluate::evaluate`. Per round: each active record's gradient cells are split into chunks and
/// one invocation traces one (record, chunk) — records × chunks fill the GPU even when few records are active —
/// then `converge` (partials summed in chunk order, odd/even test), a scan and `compact` build the next active
/// list on the GPU; the host reads back its length only. After the last round the host finishes each record with
/// the CPU's own `finish` (gradient formulas in f64, O(records · cells)).
#[allow(clippy::too_many_arguments)]
pub fn ic_evaluate(ctx: &GpuContext, gs: &GpuScene, records: &mut [IcRecord], first_id: u32, params: &IcParams, pt: &PtParams, scene_radius: f32, content: Content) -> Result<GpuEvalStats, GpuError> {
    ic_evaluate_tuned(ctx, gs, records, first_id, params, pt, scene_radius, content, EvalTuning::for_device(ctx))
}

/// How `ic_evaluate` splits its work.
#[derive(Clone, Copy, Debug)]
pub struct EvalTuning {
    /// rays per invocation and dispatch (a chunk's rays are traced over several dispatches)
    pub slice: u32,
    /// (record, chunk) invocations per round to aim for: enough to fill the device; each holds an 80-byte partial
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
#[allow(clippy::too_many_arguments)]
pub fn ic_evaluate_tuned(ctx: &GpuContext, gs: &GpuScene, records: &mut [IcRecord], first_id: u32, params: &IcParams, pt: &PtParams, scene_radius: f32, content: Content, tuning: EvalTuning) -> Result<GpuEvalStats, GpuError> {
    let mut t = EvalTuning { slice: tuning.slice.max(1), invocations: tuning.invocations.max(1) };
    loop {
        match ic_evaluate_sliced(ctx, gs, records, first_id, params, pt, scene_radius, content, t)? {
            Ok(st) => return Ok(st),
            Err((traced, planned)) if t.slice > 1 => {
                log::warn!("ic/evaluate: the device traced {traced} of {planned} rays at {} rays per invocation; retrying with {}", t.slice, t.slice / 4);
                t.slice /= 4;
            }
            Err((traced, planned)) => {
                return Err(GpuError::Validation(format!("ic/evaluate: the device traced only {traced} of {planned} hemisphere rays even at one ray per invocation")));
            }
        }
    }
}

/// One evaluation with a given split: the stats, or (rays traced, rays planned) where the device cut invocations
/// short (the records are then left as they were).
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn ic_evaluate_sliced(ctx: &GpuContext, gs: &GpuScene, records: &mut [IcRecord], first_id: u32, params: &IcParams, pt: &PtParams, scene_radius: f32, content: Content, tuning: EvalTuning) -> Result<Result<GpuEvalStats, (u64, u64)>, GpuError> {
    use irrcache_reference::ic::evaluate::{finish, min_hit_distance, stream_seed, Acc, NCELL};
    use irrcache_reference::ic::hemisphere::hammersley_set;
    const KINDS: &str = "usssssssswwwssw";
    const LABEL: &str = "ic/evaluate";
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
    let p = ctx.pipeline_at("ic_evaluate.wgsl", "main", Some(&gs.layout), KINDS, &[])?;
    let pc = ctx.pipeline_at("ic_evaluate.wgsl", "converge", Some(&gs.layout), KINDS, &["ww"])?;
    let pk = ctx.pipeline_at("ic_evaluate.wgsl", "compact", Some(&gs.layout), KINDS, &["ww"])?;
    let sorter = crate::sort::Sorter::new(ctx, LABEL)?;
    let gp = GpuPtParams { seed: 0, max_diffuse_bounces: pt.max_diffuse_bounces, max_depth: pt.max_depth, rr_start: pt.rr_start, ..Default::default() };
    let pb = uniform(ctx, "pt params", &gp);
    let rec_b = storage(ctx, "records", records, rw())?;
    let none = GpuCache::upload(ctx, None)?;
    let accs_b = storage(ctx, "eval accumulators", &vec![GpuEvalAcc { live: 1, ..Default::default() }; n], rw())?;
    ctx.check_size("gradient cells", (n * NCELL * 16) as u64)?;
    let cells_b = storage(ctx, "gradient cells", &vec![[0.0f32, 0.0, 0.0, f32::INFINITY]; n * NCELL], rw())?;
    let counts_b = storage(ctx, "cell counts", &vec![0u32; n * NCELL], rw())?;
    // the active list, ping-ponged between rounds, and the flags + their scan
    let lists = [storage(ctx, "active list", &(0..n as u32).collect::<Vec<u32>>(), rw())?, storage(ctx, "active list", &vec![0u32; n], rw())?];
    let keep = storage(ctx, "active flags", &vec![0u32; n + 1], rw())?;
    let parts_b = storage(ctx, "chunk partials", &vec![GpuEvalAcc::default(); (n * NCELL).min(target.max(n))], rw())?;
    let seed = stream_seed(params.seed);
    let eps_d = min_hit_distance(scene_radius);
    let mut round_rays = params.initial_rays.max(2 * params.group_rays).next_power_of_two();
    let max_round = params.max_round_rays.max(round_rays);
    let (mut ray_base, mut round, mut cur, mut n_active) = (0u32, 0u32, 0usize, n as u32);
    let mut chunks_per_record = vec![];
    let [c0, c1, c2, c3] = &none.buffers;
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
        let db = storage(ctx, "hemisphere sets", &sorted, rw())?;
        let ib = storage(ctx, "ray ids", &ray_ids, rw())?;
        let ob = storage(ctx, "cell offsets", &cell_off, rw())?;
        let wg = groups_1d(n_active as usize);
        let wg_chunks = groups_1d(n_active as usize * n_chunks);
        let ep = |k_begin: u32| GpuEvalParams {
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
            _pad0: 0,
        };
        let list = &lists[cur];
        let mut batch = ctx.batch(LABEL);
        batch.clear(&parts_b);
        let mut in_batch = 0;
        let mut k0 = 0;
        while k0 < longest {
            let epb = storage(ctx, "eval params", &[ep(k0)], rw())?;
            let bg = ctx.bind(&p, &[&pb, &epb, &rec_b, list, &db, c0, c1, c2, c3, &accs_b, &cells_b, &counts_b, &ib, &ob, &parts_b]);
            batch.dispatch(&p, &[&gs.bind_group, &bg], wg_chunks, LABEL);
            k0 += slice;
            in_batch += 1;
            if in_batch == PER_SUBMIT {
                // submit before opening the next batch: error scopes pop in reverse order of their push
                st.seconds_gpu += batch.submit()?;
                batch = ctx.batch(LABEL);
                in_batch = 0;
            }
        }
        let epb = storage(ctx, "eval params", &[ep(0)], rw())?;
        let bg = ctx.bind(&pc, &[&pb, &epb, &rec_b, list, &db, c0, c1, c2, c3, &accs_b, &cells_b, &counts_b, &ib, &ob, &parts_b]);
        let bx = ctx.bind_extra(&pc, 0, &[&keep, &lists[1 - cur]]);
        batch.dispatch(&pc, &[&gs.bind_group, &bg, &bx], wg, LABEL);
        sorter.scan(ctx, &mut batch, &keep, n_active);
        batch.dispatch(&pk, &[&gs.bind_group, &bg, &bx], wg, LABEL);
        st.seconds_gpu += batch.submit()?;
        let next = ctx.read_range::<u32>(&keep, n_active as usize, 1)?[0];
        st.active_per_round.push(n_active);
        st.rays_hemisphere += round_rays as u64 * n_active as u64;
        st.rounds += 1;
        ray_base += round_rays;
        cur = 1 - cur;
        n_active = next;
        if round_rays >= max_round || n_active == 0 {
            break;
        }
        round_rays *= 4;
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
    st.seconds_wall = t0.elapsed().as_secs_f64();
    st.rays_per_invocation = slice;
    st.chunks_per_record = chunks_per_record;
    Ok(Ok(st))
}

/// Stage `ic/interpolate` on the GPU: one lookup per query (p, n); returns (E, Σw) per query and the seconds of
/// the best of `repeats` dispatches (timestamps).
pub fn ic_lookups(ctx: &GpuContext, cache: &GpuCache, queries: &[(glam::Vec3, glam::Vec3)], repeats: u32) -> Result<(Vec<[f32; 4]>, f64), GpuError> {
    let empty = layout(ctx, "empty", "");
    let p = ctx.pipeline_at("ic_lookup.wgsl", "main", Some(&empty), "swsssssss", &[])?;
    let q: Vec<[f32; 8]> = queries.iter().map(|(p, n)| [p.x, p.y, p.z, 0.0, n.x, n.y, n.z, 0.0]).collect();
    let qb = storage(ctx, "queries", &q, rw())?;
    let rb = storage(ctx, "results", &vec![[0f32; 4]; queries.len()], rw())?;
    let dummy = storage(ctx, "unused", &[0u32], rw())?;
    let [c0, c1, c2, c3] = &cache.buffers;
    let bg = ctx.bind(&p, &[&qb, &rb, &dummy, &dummy, &dummy, c0, c1, c2, c3]);
    let eg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("empty"), layout: &empty, entries: &[] });
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        best = best.min(ctx.dispatch(&p, &[&eg, &bg], groups_1d(queries.len()), "ic/interpolate")?);
    }
    Ok((ctx.read(&rb, queries.len())?, best))
}

/// Stages `ic/discontinuity` (geometry pyramid and blend) and `ic/dither` on the GPU, from a G-buffer: returns the
/// pyramid, the blended map and the selection mask before eligibility (the CPU's `dither` applies `eligible`).
pub fn ic_geometry_dither(
    ctx: &GpuContext,
    g: &GBuffer,
    disc: &irrcache_reference::ic::discontinuity::DiscParams,
    dither: &irrcache_reference::ic::dither::DitherParams,
    seed: u32,
    pass: u32,
) -> Result<(irrcache_reference::ic::discontinuity::Pyramid, irrcache_reference::ic::discontinuity::Map, Vec<bool>), GpuError> {
    let pos: Vec<[f32; 4]> = g.pixels.iter().map(|p| { let v = p.p(); [v.x, v.y, v.z, if p.hit() { 1.0 } else { 0.0 }] }).collect();
    let nrm: Vec<[f32; 4]> = g.pixels.iter().map(|p| { let v = p.n(); [v.x, v.y, v.z, p.footprint] }).collect();
    pyramid_dither(ctx, g.width, g.height, &pos, &nrm, "geometry", disc.k, disc.levels, dither, seed, pass)
}

/// The same for the screen-space passes: the irradiance discontinuity of the cache's interpolated luminance `e`
/// (with `covered`: the lookup hit, `visible`: a Lambertian hit), then dithering.
#[allow(clippy::too_many_arguments)]
pub fn ic_irradiance_dither(
    ctx: &GpuContext,
    w: u32,
    h: u32,
    e: &[f32],
    covered: &[bool],
    visible: &[bool],
    disc: &irrcache_reference::ic::discontinuity::DiscParams,
    dither: &irrcache_reference::ic::dither::DitherParams,
    seed: u32,
    pass: u32,
) -> Result<(irrcache_reference::ic::discontinuity::Pyramid, irrcache_reference::ic::discontinuity::Map, Vec<bool>), GpuError> {
    let pos: Vec<[f32; 4]> = e.iter().zip(visible).map(|(&v, &ok)| [v, 0.0, 0.0, if ok { 1.0 } else { 0.0 }]).collect();
    let nrm: Vec<[f32; 4]> = covered.iter().zip(visible).map(|(&c, &v)| [if v && !c { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0]).collect();
    pyramid_dither(ctx, w, h, &pos, &nrm, "irradiance", disc.irr_gain, disc.levels, dither, seed, pass)
}

#[allow(clippy::too_many_arguments)]
fn pyramid_dither(
    ctx: &GpuContext,
    width: u32,
    height: u32,
    pos: &[[f32; 4]],
    nrm: &[[f32; 4]],
    map_fn: &str,
    k: f32,
    levels: u32,
    dither: &irrcache_reference::ic::dither::DitherParams,
    seed: u32,
    pass: u32,
) -> Result<(irrcache_reference::ic::discontinuity::Pyramid, irrcache_reference::ic::discontinuity::Map, Vec<bool>), GpuError> {
    use irrcache_reference::ic::discontinuity::{Map, Pyramid};
    let entry = "ic_discontinuity.wgsl";
    let kinds = "ssswwwsww";
    let (pd, pg, pb, pdi) = (
        ctx.pipeline_at(entry, "down", None, kinds, &[])?,
        ctx.pipeline_at(entry, map_fn, None, kinds, &[])?,
        ctx.pipeline_at(entry, "blend", None, kinds, &[])?,
        ctx.pipeline_at(entry, "dither", None, kinds, &[])?,
    );
    let levels = levels.max(1);
    // level sizes and offsets into one map buffer
    let mut info: Vec<[u32; 4]> = Vec::new();
    let (mut w, mut h, mut off) = (width, height, 0u32);
    for l in 0..levels {
        let t = dither.thresholds.get(l as usize).copied().unwrap_or(f32::INFINITY);
        info.push([off, w, h, t.to_bits()]);
        off += w * h;
        w = w.div_ceil(2);
        h = h.div_ceil(2);
    }
    let total = off as usize;
    let n0 = (width * height) as usize;
    let mut cur_p = storage(ctx, "positions", pos, rw())?;
    let mut cur_n = storage(ctx, "normals", nrm, rw())?;
    let maps = storage(ctx, "maps", &vec![0f32; total], rw())?;
    let info_b = storage(ctx, "levels", &info, rw())?;
    let out_u = storage(ctx, "mask", &vec![0u32; n0], rw())?;
    let out_f = storage(ctx, "blended", &vec![0f32; n0], rw())?;
    let params = |w: u32, h: u32, w2: u32, h2: u32, pi: u32| GpuDiscParams { w, h, w2, h2, levels, k, density: dither.density, seed, pass_index: pi, ..Default::default() };
    for l in 0..levels {
        let [_, w, h, _] = info[l as usize];
        let pb_ = storage(ctx, "disc params", &[params(w, h, 0, 0, l)], rw())?;
        let (np, nn) = (storage(ctx, "positions", &vec![[0f32; 4]; 1], rw())?, storage(ctx, "normals", &vec![[0f32; 4]; 1], rw())?);
        let bg = ctx.bind(&pg, &[&pb_, &cur_p, &cur_n, &np, &nn, &maps, &info_b, &out_u, &out_f]);
        ctx.dispatch(&pg, &[&bg], (w.div_ceil(8), h.div_ceil(8), 1), "ic/discontinuity")?;
        if l + 1 < levels {
            let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
            let np = storage(ctx, "positions", &vec![[0f32; 4]; (w2 * h2) as usize], rw())?;
            let nn = storage(ctx, "normals", &vec![[0f32; 4]; (w2 * h2) as usize], rw())?;
            let pb2 = storage(ctx, "disc params", &[params(w, h, w2, h2, l)], rw())?;
            let bg = ctx.bind(&pd, &[&pb2, &cur_p, &cur_n, &np, &nn, &maps, &info_b, &out_u, &out_f]);
            ctx.dispatch(&pd, &[&bg], (w2.div_ceil(8), h2.div_ceil(8), 1), "ic/discontinuity down")?;
            cur_p = np;
            cur_n = nn;
        }
    }
    let pfull = storage(ctx, "disc params", &[params(width, height, 0, 0, pass)], rw())?;
    let (d3, d4) = (storage(ctx, "unused", &[[0f32; 4]], rw())?, storage(ctx, "unused", &[[0f32; 4]], rw())?);
    let bg = ctx.bind(&pb, &[&pfull, &cur_p, &cur_n, &d3, &d4, &maps, &info_b, &out_u, &out_f]);
    let wg = (width.div_ceil(8), height.div_ceil(8), 1);
    ctx.dispatch(&pb, &[&bg], wg, "ic/blend")?;
    let bg = ctx.bind(&pdi, &[&pfull, &cur_p, &cur_n, &d3, &d4, &maps, &info_b, &out_u, &out_f]);
    ctx.dispatch(&pdi, &[&bg], wg, "ic/dither")?;
    let all: Vec<f32> = ctx.read(&maps, total)?;
    let pyr = Pyramid { levels: info.iter().map(|i| Map { width: i[1], height: i[2], data: all[i[0] as usize..(i[0] + i[1] * i[2]) as usize].to_vec() }).collect() };
    let blended = Map { width, height, data: ctx.read(&out_f, n0)? };
    let mask: Vec<u32> = ctx.read(&out_u, n0)?;
    Ok((pyr, blended, mask.into_iter().map(|m| m != 0).collect()))
}
