// Twin of reference/src/lights.rs.

struct LightSample {
    wi: vec3<f32>,
    dist: f32,          // < 0: infinitely far (sun, environment)
    weight: vec3<f32>,
    pdf: f32,
    ok: bool,
}

fn pick_light(u: f32) -> u32 {
    // partition_point(cdf <= u): first index whose cdf exceeds u
    var lo = 0u;
    var hi = scene_info.n_lights;
    while (lo < hi) {
        let mid = (lo + hi) / 2u;
        if (lights[mid].cdf <= u) {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return min(lo, scene_info.n_lights - 1u);
}

// Lights::no_env_scale: 1 / (1 - env_pmf), 0 when the environment is the only light
fn no_env_scale() -> f32 {
    var pe = 0.0;
    if (scene_info.env_light != NO_LIGHT) {
        pe = lights[scene_info.env_light].pmf;
    }
    if (pe >= 1.0) {
        return 0.0;
    }
    return 1.0 / (1.0 - pe);
}

// Lights::sample_ex: with no_env a light other than the environment (the last light), the CDF read over
// [0, 1 - env_pmf) and the selection pmf renormalised
fn sample_light_ex(p: vec3<f32>, u_sel: f32, u: vec2<f32>, no_env: bool) -> LightSample {
    var none = LightSample(vec3<f32>(0.0), 0.0, vec3<f32>(0.0), 0.0, false);
    if (scene_info.n_lights == 0u) {
        return none;
    }
    var i = 0u;
    var sel = 0.0;
    if (no_env && scene_info.env_light != NO_LIGHT) {
        let pe = lights[scene_info.env_light].pmf;
        if (pe >= 1.0) {
            return none;
        }
        let keep = 1.0 - pe;
        i = min(pick_light(u_sel * keep), scene_info.env_light - 1u);
        sel = lights[i].pmf / keep;
    } else {
        i = pick_light(u_sel);
        sel = lights[i].pmf;
    }
    let lr = lights[i];
    if (lr.kind == 0u) {
        let ts = tris[lr.index];
        let bb = uniform_triangle(u);
        let q = ts.p0 + ts.e1 * bb.x + ts.e2 * bb.y;
        let cr = cross(ts.e1, ts.e2);
        let area = 0.5 * length(cr);
        let ng = normalize(cr);
        let d = q - p;
        let dist2 = dot(d, d);
        let dist = sqrt(dist2);
        let wi = d / dist;
        let cos_l = -dot(ng, wi);
        if (cos_l <= 0.0 || dist2 == 0.0) {
            return none;
        }
        let pdf = sel * dist2 / (cos_l * area);
        let le = materials[ts.material].emission;
        return LightSample(wi, dist, le / pdf, pdf, true);
    } else if (lr.kind == 1u) {
        let s = punctual[lr.index];
        return LightSample(-s.v, -1.0, s.c / sel, 0.0, true);
    } else if (lr.kind == 2u) {
        let pl = punctual[scene_info.n_suns + lr.index];
        let d = pl.v - p;
        let dist2 = dot(d, d);
        if (dist2 == 0.0) {
            return none;
        }
        let dist = sqrt(dist2);
        let wi = d / dist;
        // PointLight::falloff: a spot's cone (SpotCone::falloff); a point light's is exactly 1
        let t = clamp((-dot(pl.axis, wi) - pl.cos_outer) * pl.scale, 0.0, 1.0);
        let falloff = t * t;
        if (falloff <= 0.0) {
            return none;
        }
        return LightSample(wi, dist, pl.c * falloff / (dist2 * sel), 0.0, true);
    }
    let wi = uniform_sphere(u);
    let pdf = sel / (4.0 * PI);
    return LightSample(wi, -1.0, scene_info.environment / pdf, pdf, true);
}

fn pdf_triangle(prim: u32, area: f32, cos_l: f32, dist2: f32) -> f32 {
    let li = tri_light[prim];
    if (li == NO_LIGHT || cos_l <= 0.0) {
        return 0.0;
    }
    return lights[li].pmf * dist2 / (cos_l * area);
}

fn pdf_environment() -> f32 {
    if (scene_info.env_light == NO_LIGHT) {
        return 0.0;
    }
    return lights[scene_info.env_light].pmf / (4.0 * PI);
}

// Lights::nee_alone_ok: a last path vertex at p may take its light samples alone (no area light, or p more than
// NEE_ALONE_RADII bounding radii from the emissive triangles' bounding sphere's centre)
fn nee_alone_ok(p: vec3<f32>) -> bool {
    if (scene_info.area_radius < 0.0) {
        return true;
    }
    let d = p - scene_info.area_center;
    let k = NEE_ALONE_RADII * scene_info.area_radius;
    return dot(d, d) > k * k;
}
