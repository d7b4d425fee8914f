//! Device plumbing shared by every stage: compiled pipelines (cached by entry, function and layout), bind
//! groups, timed dispatches and batches of them (timestamp queries where the device has them, else wall time),
//! read-back, and the small helpers (camera uniform, 1-D dispatch sizes).
use crate::context::GpuContext;
use crate::error::GpuError;
use crate::layout::{EntryFile, Pipeline};
pub use crate::layout::{CACHE, SCENE, STAGE, STEP};
use crate::types::*;
use irrcache_reference::scene::Camera;
use std::sync::Arc;
use std::time::Instant;

impl GpuContext {
    /// Entry point `function` of an entry file, its pipeline layout derived from the shader, compiled once per
    /// context: the IC build calls its stages every pass, and compiling is slow on lavapipe.
    pub fn pipeline(&self, entry: &str, function: &str) -> Result<Arc<Pipeline>, GpuError> {
        let key = format!("{entry}|{function}|{}", self.trusted);
        if let Some(p) = self.pipelines.lock().unwrap().get(&key) {
            return Ok(p.clone());
        }
        let file = self.entry_file(entry)?;
        let groups = file
            .functions
            .get(function)
            .cloned()
            .ok_or_else(|| GpuError::Shader(format!("{entry}: no entry point {function}")))?;
        let declared = file.declared.clone();
        let module = &file.module;
        let layouts: Vec<Arc<wgpu::BindGroupLayout>> = groups.iter().map(|g| self.group_layout(g)).collect();
        let refs: Vec<Option<&wgpu::BindGroupLayout>> = layouts.iter().map(|l| Some(l.as_ref())).collect();
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let pl = self.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(entry),
            bind_group_layouts: &refs,
            immediate_size: 0,
        });
        let pipeline = self.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&pl),
            module,
            entry_point: Some(function),
            compilation_options: Default::default(),
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader(format!("{entry}: {e}")));
        }
        let p = Arc::new(Pipeline { pipeline, label: format!("{entry}:{function}"), groups, declared });
        self.pipelines.lock().unwrap().insert(key, p.clone());
        Ok(p)
    }

    /// An entry file parsed (naga) and compiled (wgpu) once per context.
    fn entry_file(&self, entry: &str) -> Result<Arc<EntryFile>, GpuError> {
        // the module's runtime checks follow `trusted`, so that is part of the key
        let key = format!("{entry}|{}", self.trusted);
        if let Some(f) = self.modules.lock().unwrap().get(&key) {
            return Ok(f.clone());
        }
        let (m, info) = crate::shaders::analyse(entry).map_err(GpuError::Shader)?;
        let named = |e: String| GpuError::Shader(format!("{entry}: {e}"));
        let declared = crate::layout::module_groups(&m).map_err(named)?;
        let functions = m
            .entry_points
            .iter()
            .map(|ep| Ok((ep.name.clone(), crate::layout::entry_groups(&m, &info, &ep.name).map_err(named)?)))
            .collect::<Result<_, GpuError>>()?;
        let f = Arc::new(EntryFile { module: self.shader(entry)?, declared, functions });
        self.modules.lock().unwrap().insert(key, f.clone());
        Ok(f)
    }

    /// Bind `bufs` (in binding order) to group `group` of a pipeline.
    pub fn bind(&self, p: &Pipeline, group: u32, bufs: &[&wgpu::Buffer]) -> Result<wgpu::BindGroup, GpuError> {
        let g = p
            .declared
            .get(group as usize)
            .filter(|g| !g.is_empty())
            .ok_or_else(|| GpuError::Validation(format!("{}: the shader declares no group {group}", p.label)))?;
        self.bind_group(&format!("{} group {group}", p.label), g, bufs)
    }

    /// Record several dispatches into one submission (one wait instead of one per dispatch).
    pub fn batch(&self, label: &str) -> Batch<'_> {
        Batch::new(self, label)
    }

    /// One compute pass; returns its duration in seconds (GPU timestamps when available), also summed per label
    /// into `stage_seconds`.
    pub fn dispatch(
        &self,
        p: &Pipeline,
        groups: &[&wgpu::BindGroup],
        wg: (u32, u32, u32),
        label: &str,
    ) -> Result<f64, GpuError> {
        let secs = self.dispatch_once(p, groups, wg, label)?;
        *self.stage_seconds.lock().unwrap().entry(label.to_string()).or_insert(0.0) += secs;
        Ok(secs)
    }

    fn dispatch_once(
        &self,
        p: &Pipeline,
        groups: &[&wgpu::BindGroup],
        wg: (u32, u32, u32),
        label: &str,
    ) -> Result<f64, GpuError> {
        let qs = self.timestamps.then(|| {
            self.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some(label),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            })
        });
        let resolve = qs.as_ref().map(|_| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size: 16,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        });
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let t0 = Instant::now();
        let mut enc = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        {
            let tw = qs.as_ref().map(|q| wgpu::ComputePassTimestampWrites {
                query_set: q,
                beginning_of_pass_write_index: Some(0),
                end_of_pass_write_index: Some(1),
            });
            let mut pass =
                enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(label), timestamp_writes: tw });
            pass.set_pipeline(&p.pipeline);
            for (i, g) in p.bound(&self.empty_group, groups)?.into_iter().enumerate() {
                pass.set_bind_group(i as u32, Some(g), &[]);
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
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: size.max(4),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("readback") });
        enc.copy_buffer_to_buffer(buf, offset, &staging, 0, size);
        self.queue.submit([enc.finish()]);
        let slice = staging.slice(..size);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let _ = self.device.poll(wgpu::PollType::wait_indefinitely());
        // a lost device or an uncaught error says what happened, not just that the readback failed
        self.check_faults()?;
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
    /// the first dispatch that could not be recorded, reported by `submit`
    error: Option<String>,
}

const MAX_TIMED: u32 = 512;

impl<'a> Batch<'a> {
    fn new(ctx: &'a GpuContext, label: &str) -> Batch<'a> {
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        let qs = ctx.timestamps.then(|| {
            ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some(label),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * MAX_TIMED,
            })
        });
        Batch { ctx, enc, qs, labels: vec![], label: label.to_string(), scope: Some(scope), error: None }
    }

    /// One compute pass of `p` with bind groups in order (scene?, stage, extra...).
    pub fn dispatch(&mut self, p: &Pipeline, groups: &[&wgpu::BindGroup], wg: (u32, u32, u32), label: &str) {
        let k = self.labels.len() as u32;
        let tw = self.qs.as_ref().filter(|_| k < MAX_TIMED).map(|q| wgpu::ComputePassTimestampWrites {
            query_set: q,
            beginning_of_pass_write_index: Some(2 * k),
            end_of_pass_write_index: Some(2 * k + 1),
        });
        let mut pass =
            self.enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(label), timestamp_writes: tw });
        pass.set_pipeline(&p.pipeline);
        match p.bound(&self.ctx.empty_group, groups) {
            Ok(bound) => {
                for (i, g) in bound.into_iter().enumerate() {
                    pass.set_bind_group(i as u32, Some(g), &[]);
                }
                pass.dispatch_workgroups(wg.0, wg.1, wg.2);
            }
            Err(e) => {
                self.error.get_or_insert(e.to_string());
            }
        }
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
        self.ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("step"),
            contents: bytemuck::bytes_of(v),
            usage: wgpu::BufferUsages::UNIFORM,
        })
    }

    /// Submit, wait, and account the GPU seconds per label; returns the total.
    pub fn submit(mut self) -> Result<f64, GpuError> {
        let n = (self.labels.len() as u32).min(MAX_TIMED);
        let resolve = self.qs.as_ref().filter(|_| n > 0).map(|q| {
            let r = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: None,
                size: 16 * n as u64,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            self.enc.resolve_query_set(q, 0..2 * n, &r, 0);
            r
        });
        if let Some(e) = self.error.take() {
            let _ = pollster::block_on(self.scope.take().unwrap().pop());
            return Err(GpuError::Validation(e));
        }
        let t0 = Instant::now();
        self.ctx.queue.submit([self.enc.finish()]);
        if let Some(e) = pollster::block_on(self.scope.take().unwrap().pop()) {
            return Err(GpuError::Validation(format!("{}: {e}", self.label)));
        }
        let _ = self.ctx.device.poll(wgpu::PollType::wait_indefinitely());
        self.ctx.check_faults()?;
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

pub(crate) fn rw() -> wgpu::BufferUsages {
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
pub(crate) fn groups_1d(n: usize) -> (u32, u32, u32) {
    let g = (n as u32).div_ceil(64).max(1);
    (g.min(65535), g.div_ceil(65535), 1)
}
