// Twin of reference/src/scene.rs::Camera::direction (tan(yfov/2) computed on the CPU).

fn camera_dir(cam: Camera, px: f32, py: f32) -> vec3<f32> {
    let w = f32(cam.width);
    let h = f32(cam.height);
    let sx = (2.0 * px / w - 1.0) * cam.tan_half_fov * (w / h);
    let sy = (1.0 - 2.0 * py / h) * cam.tan_half_fov;
    return normalize(cam.right * sx + cam.up * sy + cam.forward);
}
