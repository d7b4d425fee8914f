//! Embree 4 (`rtcIntersect1` / `rtcOccluded1`, and the 8-wide packets `bench rays` measures) through embree4-sys. embree4-rs 0.0.16 keeps the scene handle
//! private, so occlusion rays cannot be cast through it, and its `intersect_1` polls the device error after every
//! ray; this thin wrapper owns the three handles itself.
use super::caster::{AccelError, RayCaster};
use crate::ray::{Hit, Ray};
use crate::scene::Scene;
use embree4_sys as sys;
use std::ptr::null_mut;

pub struct EmbreeCaster {
    device: sys::RTCDevice,
    scene: sys::RTCScene,
}

// Committed Embree scenes are safe to query from many threads.
unsafe impl Send for EmbreeCaster {}
unsafe impl Sync for EmbreeCaster {}

fn check(device: sys::RTCDevice, what: &str) -> Result<(), AccelError> {
    let e = unsafe { sys::rtcGetDeviceError(device) };
    if e == sys::RTCError::NONE {
        Ok(())
    } else {
        Err(AccelError::Embree(format!("{what}: {e:?}")))
    }
}

/// Embree's version, e.g. "4.4.0" (`irrcache --version`): a device is created to ask, and released.
pub fn version() -> Option<String> {
    unsafe {
        let d = sys::rtcNewDevice(null_mut());
        if d.is_null() {
            return None;
        }
        let v = sys::rtcGetDeviceProperty(d, sys::RTCDeviceProperty::VERSION);
        sys::rtcReleaseDevice(d);
        Some(format!("{}.{}.{}", v / 10000, (v / 100) % 100, v % 100))
    }
}

impl EmbreeCaster {
    pub fn new(scene: &Scene) -> Result<Self, AccelError> {
        unsafe {
            let device = sys::rtcNewDevice(null_mut());
            if device.is_null() {
                return Err(AccelError::Embree(format!(
                    "rtcNewDevice failed: {:?}",
                    sys::rtcGetDeviceError(null_mut())
                )));
            }
            let geom = sys::rtcNewGeometry(device, sys::RTCGeometryType::TRIANGLE);
            check(device, "rtcNewGeometry")?;
            let nv = scene.positions.len();
            let vb = sys::rtcSetNewGeometryBuffer(geom, sys::RTCBufferType::VERTEX, 0, sys::RTCFormat::FLOAT3, 12, nv)
                as *mut f32;
            check(device, "vertex buffer")?;
            let vb = std::slice::from_raw_parts_mut(vb, 3 * nv);
            for (i, p) in scene.positions.iter().enumerate() {
                vb[3 * i..3 * i + 3].copy_from_slice(&p.to_array());
            }
            let nt = scene.triangles.len();
            let ib = sys::rtcSetNewGeometryBuffer(geom, sys::RTCBufferType::INDEX, 0, sys::RTCFormat::UINT3, 12, nt)
                as *mut u32;
            check(device, "index buffer")?;
            let ib = std::slice::from_raw_parts_mut(ib, 3 * nt);
            for (i, t) in scene.triangles.iter().enumerate() {
                ib[3 * i..3 * i + 3].copy_from_slice(t);
            }
            sys::rtcCommitGeometry(geom);
            let rscene = sys::rtcNewScene(device);
            sys::rtcSetSceneBuildQuality(rscene, sys::RTCBuildQuality::HIGH);
            sys::rtcSetSceneFlags(rscene, sys::RTCSceneFlags::ROBUST);
            sys::rtcAttachGeometry(rscene, geom);
            sys::rtcReleaseGeometry(geom);
            sys::rtcCommitScene(rscene);
            check(device, "rtcCommitScene")?;
            Ok(EmbreeCaster { device, scene: rscene })
        }
    }

    #[inline]
    fn rtc_ray(ray: &Ray) -> sys::RTCRay {
        sys::RTCRay {
            org_x: ray.origin.x,
            org_y: ray.origin.y,
            org_z: ray.origin.z,
            tnear: ray.tmin,
            dir_x: ray.dir.x,
            dir_y: ray.dir.y,
            dir_z: ray.dir.z,
            time: 0.0,
            tfar: ray.tmax,
            mask: u32::MAX,
            id: 0,
            flags: 0,
        }
    }
}

impl Drop for EmbreeCaster {
    fn drop(&mut self) {
        unsafe {
            sys::rtcReleaseScene(self.scene);
            sys::rtcReleaseDevice(self.device);
        }
    }
}

impl RayCaster for EmbreeCaster {
    fn name(&self) -> &'static str {
        "embree"
    }
    #[inline]
    fn closest(&self, ray: &Ray) -> Option<Hit> {
        let mut rh = sys::RTCRayHit {
            ray: Self::rtc_ray(ray),
            hit: sys::RTCHit { geomID: sys::RTC_INVALID_GEOMETRY_ID, ..Default::default() },
        };
        unsafe { sys::rtcIntersect1(self.scene, &mut rh, null_mut()) };
        (rh.hit.geomID != sys::RTC_INVALID_GEOMETRY_ID).then_some(Hit { t: rh.ray.tfar, prim: rh.hit.primID })
    }
    #[inline]
    fn occluded(&self, ray: &Ray) -> bool {
        let mut r = Self::rtc_ray(ray);
        unsafe { sys::rtcOccluded1(self.scene, &mut r, null_mut()) };
        // Embree marks an occluded ray by setting tfar to -inf
        r.tfar == f32::NEG_INFINITY
    }
    fn closest_packet(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        // (more than 8 rays: one packet per 8)
        for (rays, out) in rays.chunks(8).zip(out.chunks_mut(8)) {
            let (valid, rh) = packet8(rays);
            let mut rh = sys::RTCRayHit8 { ray: rh, hit: unsafe { std::mem::zeroed() } };
            rh.hit.geomID = [sys::RTC_INVALID_GEOMETRY_ID; 8];
            unsafe { sys::rtcIntersect8(valid.0.as_ptr(), self.scene, &mut rh, null_mut()) };
            for (i, o) in out.iter_mut().enumerate().take(rays.len()) {
                *o = (rh.hit.geomID[i] != sys::RTC_INVALID_GEOMETRY_ID)
                    .then_some(Hit { t: rh.ray.tfar[i], prim: rh.hit.primID[i] });
            }
        }
    }
    fn occluded_packet(&self, rays: &[Ray], out: &mut [bool]) {
        for (rays, out) in rays.chunks(8).zip(out.chunks_mut(8)) {
            let (valid, mut r) = packet8(rays);
            unsafe { sys::rtcOccluded8(valid.0.as_ptr(), self.scene, &mut r, null_mut()) };
            for (i, o) in out.iter_mut().enumerate().take(rays.len()) {
                *o = r.tfar[i] == f32::NEG_INFINITY;
            }
        }
    }
}

/// Embree's valid mask must be 32-byte aligned like the packet.
#[repr(C, align(32))]
struct Valid8([i32; 8]);

/// Up to 8 rays as Embree's SoA packet; the lanes past `rays.len()` are masked off.
#[inline]
fn packet8(rays: &[Ray]) -> (Valid8, sys::RTCRay8) {
    debug_assert!(rays.len() <= 8);
    let mut v = Valid8([0; 8]);
    let mut p: sys::RTCRay8 = unsafe { std::mem::zeroed() };
    for (i, r) in rays.iter().enumerate().take(8) {
        v.0[i] = -1;
        p.org_x[i] = r.origin.x;
        p.org_y[i] = r.origin.y;
        p.org_z[i] = r.origin.z;
        p.tnear[i] = r.tmin;
        p.dir_x[i] = r.dir.x;
        p.dir_y[i] = r.dir.y;
        p.dir_z[i] = r.dir.z;
        p.tfar[i] = r.tmax;
        p.mask[i] = u32::MAX;
    }
    (v, p)
}
