//! The 3D Z-curve that orders points: world-space candidates (`ic/world`), the groups of `ic/reuse` and the
//! chunks of `ic/refine`. A leaf, so that each stage orders its points the same way without importing another.
use glam::Vec3;

/// The Z-curve's frame around any points: their lower corner and 1023 / (largest extent) (`world::morton_frame`
/// for the candidates; the records of `ic/reuse` and `ic/refine`).
pub fn morton_frame_of(points: impl Iterator<Item = Vec3>) -> (Vec3, f32) {
    let (lo, hi) = points.fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(a, b), p| (a.min(p), b.max(p)));
    let size = (hi - lo).max_element().max(1e-12);
    (lo, 1023.0 / size)
}

/// 30-bit Morton code of p in the frame (10 bits per axis, x in the lowest bit).
#[inline]
pub fn morton(p: Vec3, lo: Vec3, inv: f32) -> u32 {
    let q = ((p - lo) * inv).clamp(Vec3::ZERO, Vec3::splat(1023.0));
    obvhs::ploc::morton::morton_encode_u32(q.x as u16, q.y as u16, q.z as u16)
}
