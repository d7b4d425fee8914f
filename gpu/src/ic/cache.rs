//! The irradiance cache uploaded to the GPU: records, flattened octree nodes and references, as `lib/cache.wgsl`
//! reads them.
use crate::context::GpuContext;
use crate::scene::storage;
use crate::types::*;
use crate::GpuError;
use irrcache_reference::ic::{octree::OctNode, IcRecord, IrradianceCache};

/// The irradiance cache on the GPU: records, flattened octree nodes and references as uploaded Pod arrays, and
/// their bind group (group 2 of every pipeline that includes `lib/cache.wgsl`).
pub struct GpuCache {
    pub buffers: [wgpu::Buffer; 4],
    pub bind_group: wgpu::BindGroup,
}

impl GpuCache {
    pub fn upload(ctx: &GpuContext, cache: Option<&IrradianceCache>) -> Result<GpuCache, GpuError> {
        let u = wgpu::BufferUsages::empty();
        let (records, nodes, refs, info) = match cache {
            Some(c) => (
                storage(ctx, "ic records", &c.records, u)?,
                storage(ctx, "octree nodes", &c.octree.nodes, u)?,
                storage(ctx, "octree refs", &c.octree.refs, u)?,
                GpuCacheInfo { origin: c.octree.header.origin, size: c.octree.header.size, kappa: c.params.kappa, min_weight: c.params.min_weight, gradients: gradient_flags(&c.params), enabled: 1, environment: c.params.cache_environment as u32, ..Default::default() },
            ),
            None => (
                storage::<IcRecord>(ctx, "ic records", &[], u)?,
                storage(ctx, "octree nodes", &[OctNode { child_base: u32::MAX, ..Default::default() }], u)?,
                storage::<u32>(ctx, "octree refs", &[], u)?,
                GpuCacheInfo::default(),
            ),
        };
        let ub = storage(ctx, "cache info", &[info], u)?;
        let bind_group = ctx.bind_group("cache", crate::layout::cache_group(), &[&records, &nodes, &refs, &ub])?;
        Ok(GpuCache { buffers: [records, nodes, refs, ub], bind_group })
    }
}

/// `CacheInfo.gradients`: bit 0 the rotational gradient, bit 1 the translational extrapolation too
/// (`IcParams::translational_extrapolation`; shaders/lib/cache.wgsl reads the same bits).
pub fn gradient_flags(p: &irrcache_reference::ic::IcParams) -> u32 {
    (p.gradients as u32) | ((p.extrapolates_translation() as u32) << 1)
}
