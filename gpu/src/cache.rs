//! The irradiance cache on the device (bind group 2, as `scene.rs` holds group 0; no stage of its own): records, flattened octree nodes and references, as `lib/cache.wgsl` reads
//! them (group 2). It can stay resident through a build: `sync` writes only what insertion changed since the last
//! sync (the new records, the records whose radius or gradient a clamp changed, the octree's changed ranges),
//! growing a buffer by doubling when it fills.
use crate::context::GpuContext;
use crate::error::GpuError;
use crate::types::*;
use irrcache_reference::ic::{octree::OctNode, IcRecord, IrradianceCache};

/// A device buffer that mirrors a host array: a copy of what it holds, to write only what differs.
struct Resident<T: bytemuck::Pod> {
    buffer: wgpu::Buffer,
    capacity: usize,
    mirror: Vec<T>,
}

fn same<T: bytemuck::Pod>(a: &T, b: &T) -> bool {
    bytemuck::bytes_of(a) == bytemuck::bytes_of(b)
}

impl<T: bytemuck::Pod> Resident<T> {
    /// Room for the data and as much again (a build's cache grows pass by pass), within the device's limit.
    fn new(ctx: &GpuContext, label: &str, data: &[T], stats: &mut SyncStats) -> Result<Resident<T>, GpuError> {
        let limit = (ctx.limits.max_storage_buffer_binding_size.min(ctx.limits.max_buffer_size)
            / std::mem::size_of::<T>().max(1) as u64) as usize;
        let capacity = (2 * data.len() + 64).min(limit).max(data.len()).max(1);
        let buffer = alloc::<T>(ctx, label, capacity)?;
        let mut r = Resident { buffer, capacity, mirror: vec![] };
        r.write_all(ctx, data, stats);
        Ok(r)
    }

    fn write_all(&mut self, ctx: &GpuContext, data: &[T], stats: &mut SyncStats) {
        if !data.is_empty() {
            ctx.queue.write_buffer(&self.buffer, 0, bytemuck::cast_slice(data));
            stats.bytes += std::mem::size_of_val(data) as u64;
            stats.writes += 1;
        }
        self.mirror = data.to_vec();
    }

    /// Bring the buffer to `data`; true if it was reallocated (its bind group must be rebuilt).
    fn sync(&mut self, ctx: &GpuContext, label: &str, data: &[T], stats: &mut SyncStats) -> Result<bool, GpuError> {
        if data.len() > self.capacity {
            let limit = (ctx.limits.max_storage_buffer_binding_size.min(ctx.limits.max_buffer_size)
                / std::mem::size_of::<T>().max(1) as u64) as usize;
            self.capacity = (2 * self.capacity).min(limit).max(data.len());
            self.buffer = alloc::<T>(ctx, label, self.capacity)?;
            self.write_all(ctx, data, stats);
            return Ok(true);
        }
        let size = std::mem::size_of::<T>();
        let common = self.mirror.len().min(data.len());
        // runs of changed elements, each one write (an unchanged gap of a few elements is cheaper written than split)
        const GAP: usize = 8;
        let mut i = 0;
        while i < common {
            if same(&self.mirror[i], &data[i]) {
                i += 1;
                continue;
            }
            let start = i;
            let mut end = i + 1;
            let mut j = end;
            while j < common && j - end < GAP {
                if !same(&self.mirror[j], &data[j]) {
                    end = j + 1;
                }
                j += 1;
            }
            ctx.queue.write_buffer(&self.buffer, (start * size) as u64, bytemuck::cast_slice(&data[start..end]));
            stats.bytes += ((end - start) * size) as u64;
            stats.writes += 1;
            i = end;
        }
        if data.len() > common {
            ctx.queue.write_buffer(&self.buffer, (common * size) as u64, bytemuck::cast_slice(&data[common..]));
            stats.bytes += ((data.len() - common) * size) as u64;
            stats.writes += 1;
        }
        // elements past data.len() stay on the device unread: the octree references only records it holds
        self.mirror.clear();
        self.mirror.extend_from_slice(data);
        Ok(false)
    }
}

fn alloc<T>(ctx: &GpuContext, label: &str, n: usize) -> Result<wgpu::Buffer, GpuError> {
    let size = (n.max(1) * std::mem::size_of::<T>()) as u64;
    ctx.check_size(label, size)?;
    Ok(ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    }))
}

/// What one upload or sync wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SyncStats {
    pub bytes: u64,
    pub writes: u32,
    /// buffers reallocated (grown)
    pub grown: u32,
}

/// The irradiance cache on the GPU and its bind group (group 2 of every pipeline that includes `lib/cache.wgsl`).
pub struct GpuCache {
    records: Resident<IcRecord>,
    nodes: Resident<OctNode>,
    refs: Resident<u32>,
    info: Resident<GpuCacheInfo>,
    pub bind_group: wgpu::BindGroup,
    /// bytes written over the cache's life (uploads and syncs)
    pub bytes_written: u64,
}

/// The four arrays of a cache, or of no cache (plain path tracing).
fn arrays(cache: Option<&IrradianceCache>) -> (&[IcRecord], Vec<OctNode>, &[u32], GpuCacheInfo) {
    match cache {
        Some(c) => (
            &c.records,
            c.octree.nodes.clone(),
            &c.octree.refs,
            GpuCacheInfo {
                origin: c.octree.header.origin,
                size: c.octree.header.size,
                kappa: c.params.kappa,
                min_weight: c.params.min_weight,
                gradients: gradient_flags(&c.params),
                enabled: 1,
                environment: c.params.cache_environment as u32,
                translational_scale: c.params.translational_scale,
                ..Default::default()
            },
        ),
        None => (&[], vec![OctNode { child_base: u32::MAX, ..Default::default() }], &[], GpuCacheInfo::default()),
    }
}

impl GpuCache {
    /// Bytes a whole upload of `cache` writes (what each sync would write without the resident copy).
    pub fn upload_bytes(cache: &IrradianceCache) -> u64 {
        let (records, nodes, refs, _) = arrays(Some(cache));
        (std::mem::size_of_val(records)
            + std::mem::size_of_val(&nodes[..])
            + std::mem::size_of_val(refs)
            + std::mem::size_of::<GpuCacheInfo>()) as u64
    }

    pub fn upload(ctx: &GpuContext, cache: Option<&IrradianceCache>) -> Result<GpuCache, GpuError> {
        let (records, nodes, refs, info) = arrays(cache);
        let mut st = SyncStats::default();
        let records = Resident::new(ctx, "ic records", records, &mut st)?;
        let nodes = Resident::new(ctx, "octree nodes", &nodes, &mut st)?;
        let refs = Resident::new(ctx, "octree refs", refs, &mut st)?;
        let info = Resident::new(ctx, "cache info", &[info], &mut st)?;
        let bind_group = bind(ctx, &records, &nodes, &refs, &info)?;
        Ok(GpuCache { records, nodes, refs, info, bind_group, bytes_written: st.bytes })
    }

    /// Bring the device copy to `cache`, writing only what changed since the last upload or sync.
    pub fn sync(&mut self, ctx: &GpuContext, cache: &IrradianceCache) -> Result<SyncStats, GpuError> {
        let (records, nodes, refs, info) = arrays(Some(cache));
        let mut st = SyncStats::default();
        let grown = [
            self.records.sync(ctx, "ic records", records, &mut st)?,
            self.nodes.sync(ctx, "octree nodes", &nodes, &mut st)?,
            self.refs.sync(ctx, "octree refs", refs, &mut st)?,
            self.info.sync(ctx, "cache info", &[info], &mut st)?,
        ];
        st.grown = grown.iter().filter(|g| **g).count() as u32;
        if st.grown > 0 {
            self.bind_group = bind(ctx, &self.records, &self.nodes, &self.refs, &self.info)?;
        }
        self.bytes_written += st.bytes;
        Ok(st)
    }

    /// Records the device holds (what the last upload or sync wrote).
    pub fn records(&self) -> usize {
        self.records.mirror.len()
    }

    /// Records the device's buffer has room for before it must grow.
    pub fn record_capacity(&self) -> usize {
        self.records.capacity
    }

    /// The device's buffers (records, nodes, refs, info), e.g. to read them back in a test.
    pub fn buffers(&self) -> [&wgpu::Buffer; 4] {
        [&self.records.buffer, &self.nodes.buffer, &self.refs.buffer, &self.info.buffer]
    }
}

fn bind(
    ctx: &GpuContext,
    r: &Resident<IcRecord>,
    n: &Resident<OctNode>,
    f: &Resident<u32>,
    i: &Resident<GpuCacheInfo>,
) -> Result<wgpu::BindGroup, GpuError> {
    ctx.bind_group("cache", crate::layout::cache_group(), &[&r.buffer, &n.buffer, &f.buffer, &i.buffer])
}

/// `CacheInfo.gradients`: bit 0 the rotational gradient, bit 1 the translational extrapolation too
/// (`IcParams::translational_extrapolation`; shaders/lib/cache.wgsl reads the same bits).
pub fn gradient_flags(p: &irrcache_reference::ic::IcParams) -> u32 {
    (p.gradients as u32) | ((p.extrapolates_translation() as u32) << 1)
}
