//! GPU primitives of the world-space stage (`shaders/sort.wgsl`): a stable LSD radix sort of (key, value) pairs,
//! 4 bits per pass (histogram per block of `SORT_BLOCK` keys → scan → stable scatter), and a single-workgroup
//! exclusive scan used by the sort and by the compactions. Both record into a `Batch`.
use crate::context::GpuContext;
use crate::dispatch::Batch;
use crate::error::GpuError;
use crate::layout::Pipeline;
use crate::shaders::SORT_BLOCK;
use crate::types::GpuStep;
use std::sync::Arc;

pub struct Sorter {
    label: String,
    hist: Arc<Pipeline>,
    scan: Arc<Pipeline>,
    scatter: Arc<Pipeline>,
}

/// The buffers of one `Sorter::sort`: the pairs, sorted in place, and the scratch its passes scatter through.
#[derive(Clone, Copy)]
pub struct SortBuffers<'a> {
    /// the `n` keys (each below 2^bits), sorted in place
    pub keys: &'a wgpu::Buffer,
    /// the `n` values, moved with their keys
    pub vals: &'a wgpu::Buffer,
    /// scratch for `n` keys: the odd passes write here (the passes are even, so the result lands in `keys`)
    pub keys2: &'a wgpu::Buffer,
    /// scratch for `n` values
    pub vals2: &'a wgpu::Buffer,
    /// the per-block digit counts and their scan, `hist_len(n)` u32
    pub hist: &'a wgpu::Buffer,
}

/// Workgroups for `blocks` blocks, split over x and y (x ≤ 65535).
pub fn blocks_2d(blocks: u32) -> (u32, u32, u32) {
    let b = blocks.max(1);
    (b.min(65535), b.div_ceil(65535), 1)
}

/// Radix passes (even, so the result lands back in the input buffers) for keys below 2^bits.
pub fn passes(bits: u32) -> u32 {
    bits.div_ceil(4).max(1).next_multiple_of(2)
}

impl Sorter {
    /// `label`: the stage the GPU seconds count for.
    pub fn new(ctx: &GpuContext, label: &str) -> Result<Sorter, GpuError> {
        Ok(Sorter {
            label: label.to_string(),
            hist: ctx.pipeline("sort.wgsl", "histogram")?,
            scan: ctx.pipeline("sort.wgsl", "scan")?,
            scatter: ctx.pipeline("sort.wgsl", "scatter")?,
        })
    }

    /// Exclusive scan of `buf[0..m]` in place; `buf[m]` gets the total (`buf` holds ≥ m + 1 u32).
    pub fn scan(&self, ctx: &GpuContext, b: &mut Batch, buf: &wgpu::Buffer, m: u32) -> Result<(), GpuError> {
        let step = b.uniform(&GpuStep { m, ..Default::default() });
        let d: Vec<wgpu::Buffer> = (0..4).map(|_| scratch(ctx)).collect();
        let bg = ctx.bind(&self.scan, 1, &[&step, &d[0], &d[1], &d[2], &d[3], buf])?;
        b.dispatch(&self.scan, &[&ctx.empty_group, &bg], (1, 1, 1), &self.label);
        Ok(())
    }

    /// Sort the `n` pairs (keys < 2^bits) of `bufs` in place. Stable: equal keys keep their order.
    pub fn sort(&self, ctx: &GpuContext, b: &mut Batch, bufs: &SortBuffers, n: u32, bits: u32) -> Result<(), GpuError> {
        let SortBuffers { keys, vals, keys2, vals2, hist } = *bufs;
        let nblocks = n.div_ceil(SORT_BLOCK).max(1);
        let wg = blocks_2d(nblocks);
        for pass in 0..passes(bits) {
            let (ki, vi, ko, vo) = if pass % 2 == 0 { (keys, vals, keys2, vals2) } else { (keys2, vals2, keys, vals) };
            let step = b.uniform(&GpuStep { n, shift: 4 * pass, nblocks, m: 16 * nblocks });
            let e = &ctx.empty_group;
            let bg = ctx.bind(&self.hist, 1, &[&step, ki, vi, ko, vo, hist])?;
            b.dispatch(&self.hist, &[e, &bg], wg, &self.label);
            let bg = ctx.bind(&self.scan, 1, &[&step, ki, vi, ko, vo, hist])?;
            b.dispatch(&self.scan, &[e, &bg], (1, 1, 1), &self.label);
            let bg = ctx.bind(&self.scatter, 1, &[&step, ki, vi, ko, vo, hist])?;
            b.dispatch(&self.scatter, &[e, &bg], wg, &self.label);
        }
        Ok(())
    }
}

/// The histogram buffer's length (u32) for `n` keys.
pub fn hist_len(n: u32) -> usize {
    16 * n.div_ceil(SORT_BLOCK).max(1) as usize + 1
}

fn scratch(ctx: &GpuContext) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("unused"),
        size: 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    })
}

/// Sort pairs on the GPU and read them back (tests and benchmarks): `(keys, values)` sorted by key, stable.
pub fn sort_pairs(ctx: &GpuContext, keys: &[u32], vals: &[u32], bits: u32) -> Result<(Vec<u32>, Vec<u32>), GpuError> {
    use crate::scene::storage;
    let n = keys.len();
    let u = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
    let (kb, vb) = (storage(ctx, "keys", keys, u)?, storage(ctx, "values", vals, u)?);
    let (k2, v2) = (storage(ctx, "keys", &vec![0u32; n], u)?, storage(ctx, "values", &vec![0u32; n], u)?);
    let hist = storage(ctx, "histogram", &vec![0u32; hist_len(n as u32)], u)?;
    let s = Sorter::new(ctx, "sort")?;
    let mut b = ctx.batch("sort");
    s.sort(ctx, &mut b, &SortBuffers { keys: &kb, vals: &vb, keys2: &k2, vals2: &v2, hist: &hist }, n as u32, bits)?;
    b.submit()?;
    Ok((ctx.read(&kb, n)?, ctx.read(&vb, n)?))
}

/// Exclusive scan on the GPU (tests): the prefixes and the total.
pub fn exclusive_scan(ctx: &GpuContext, v: &[u32]) -> Result<(Vec<u32>, u32), GpuError> {
    use crate::scene::storage;
    let m = v.len();
    let mut data = v.to_vec();
    data.push(0);
    let buf = storage(ctx, "scan", &data, wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST)?;
    let s = Sorter::new(ctx, "sort")?;
    let mut b = ctx.batch("scan");
    s.scan(ctx, &mut b, &buf, m as u32)?;
    b.submit()?;
    let out: Vec<u32> = ctx.read(&buf, m + 1)?;
    Ok((out[..m].to_vec(), out[m]))
}
