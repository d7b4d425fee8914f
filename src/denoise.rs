//! PT + a denoiser, the baseline users reach for instead of an irradiance cache: Intel Open Image Denoise (the
//! `RT` filter, HDR, with albedo and normal AOVs from the first hit through each pixel centre). Feature `denoise`.
use anyhow::Result;
use irrcache_reference::{
    accel::{Ray, RayCaster},
    image::Image,
    scene::{Camera, Scene},
};

/// First-hit albedo and shading normal (facing the camera) through each pixel centre.
pub fn aovs(scene: &Scene, caster: &dyn RayCaster, cam: &Camera, w: u32, h: u32) -> (Image, Image) {
    let (albedo, normal, _) = first_hit(scene, caster, cam, w, h);
    (albedo, normal)
}

/// The pixel centres' first hits: albedo (clamped to 1), the normal facing the camera, and the distance along
/// the ray in x (0 where the ray escapes) — OIDN's auxiliary images and `render --aov`'s layers.
pub fn first_hit(scene: &Scene, caster: &dyn RayCaster, cam: &Camera, w: u32, h: u32) -> (Image, Image, Image) {
    let mut albedo = Image::new(w, h);
    let mut normal = Image::new(w, h);
    let mut depth = Image::new(w, h);
    for i in 0..w * h {
        let ray = Ray::new(cam.position, cam.direction((i % w) as f32 + 0.5, (i / w) as f32 + 0.5, w, h));
        if let Some(hit) = caster.closest(&ray) {
            let s = scene.surface(&ray, &hit);
            let m = &scene.materials[s.material as usize];
            albedo.data[i as usize] = scene.albedo(m, &s).min(glam::Vec3::ONE);
            normal.data[i as usize] = if s.ns.dot(ray.dir) > 0.0 { -s.ns } else { s.ns };
            depth.data[i as usize] = glam::Vec3::splat(hit.t);
        }
    }
    (albedo, normal, depth)
}

#[cfg(feature = "denoise")]
pub fn available() -> bool {
    true
}

/// The linked OpenImageDenoise's version, e.g. "2.5.1" (`irrcache --version`; None without `denoise`).
#[cfg(feature = "denoise")]
pub fn version() -> Option<String> {
    let d = oidn::Device::new().ok()?;
    // SAFETY: a live device and a NUL-terminated parameter name
    let v = unsafe { oidn::sys::oidnGetDeviceInt(d.raw(), c"version".as_ptr()) };
    Some(format!("{}.{}.{}", v / 10000, (v / 100) % 100, v % 100))
}

#[cfg(not(feature = "denoise"))]
pub fn version() -> Option<String> {
    None
}

#[cfg(not(feature = "denoise"))]
pub fn available() -> bool {
    false
}

#[cfg(feature = "denoise")]
pub fn denoise(color: &Image, albedo: &Image, normal: &Image) -> Result<Image> {
    let flat = |i: &Image| -> Vec<f32> { i.data.iter().flat_map(|v| v.to_array()).collect() };
    let device = oidn::Device::new().map_err(|e| anyhow::anyhow!("OpenImageDenoise: {e:?}"))?;
    let mut out = vec![0.0f32; color.data.len() * 3];
    let (a, n) = (flat(albedo), flat(normal));
    oidn::RayTracing::try_new(&device)
        .map_err(|e| anyhow::anyhow!("OpenImageDenoise: {e:?}"))?
        .hdr(true)
        .srgb(false)
        .image_dimensions(color.width as usize, color.height as usize)
        .albedo_normal(&a, &n)
        .filter(&flat(color), &mut out)
        .map_err(|e| anyhow::anyhow!("OpenImageDenoise: {e:?}"))?;
    if let Err(e) = device.get_error() {
        anyhow::bail!("OpenImageDenoise: {e:?}");
    }
    Ok(Image {
        width: color.width,
        height: color.height,
        data: out.chunks_exact(3).map(|c| glam::Vec3::new(c[0], c[1], c[2])).collect(),
    })
}

#[cfg(not(feature = "denoise"))]
pub fn denoise(_: &Image, _: &Image, _: &Image) -> Result<Image> {
    anyhow::bail!("this build has no denoiser (feature `denoise`)")
}
