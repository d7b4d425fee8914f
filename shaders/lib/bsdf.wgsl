// Twin of reference/src/bsdf.rs: Lambertian, glTF metallic-roughness GGX (VNDF), mirror.

struct Bsdf {
    albedo: vec3<f32>,
    metallic: f32,
    alpha: f32,
    f0d: f32,
    p_spec: f32,
}

struct BsdfSample {
    wi: vec3<f32>,
    weight: vec3<f32>,
    pdf: f32,
    delta: bool,
    ok: bool,
}

fn max3(v: vec3<f32>) -> f32 {
    return max(v.x, max(v.y, v.z));
}

fn bsdf_new(albedo: vec3<f32>, metallic: f32, roughness: f32, ior: f32) -> Bsdf {
    if (metallic == 0.0 && roughness >= 1.0) {
        return Bsdf(albedo, 0.0, 1.0, 0.0, 0.0);
    }
    let q = (ior - 1.0) / (ior + 1.0);
    let f0d = q * q;
    var alpha = 0.0;
    if (roughness != 0.0) {
        alpha = max(roughness * roughness, 1e-3);
    }
    let w_spec = (1.0 - metallic) * f0d + metallic * max(luminance(albedo), 1e-3);
    let w_diff = (1.0 - metallic) * (1.0 - f0d) * luminance(albedo);
    var p_spec = 1.0;
    if (w_spec + w_diff > 0.0) {
        p_spec = max(w_spec / (w_spec + w_diff), select(1.0, 0.0, metallic < 1.0));
    }
    if (metallic >= 1.0) {
        p_spec = 1.0;
    } else {
        p_spec = clamp(p_spec, 0.1, 0.9);
    }
    return Bsdf(albedo, metallic, alpha, f0d, p_spec);
}

// DIFFUSE_FRESNEL_TABLE (bsdf.rs: G(mu) = mean (1 - wo.h)^5 over the cosine-weighted hemisphere, mu = k/32)
// comes from the prelude (gpu/src/shaders.rs)
fn diffuse_fresnel(mu: f32) -> f32 {
    let x = clamp(mu, 0.0, 1.0) * 32.0;
    let i = min(u32(x), 31u);
    let t = x - f32(i);
    // a local copy: a const array is not indexable by a runtime value everywhere
    var tab = DIFFUSE_FRESNEL_TABLE;
    return tab[i] * (1.0 - t) + tab[i + 1u] * t;
}

fn bsdf_has_diffuse(b: Bsdf) -> bool {
    return b.metallic < 1.0;
}

fn schlick1(f0: f32, c: f32) -> f32 {
    let m = clamp(1.0 - c, 0.0, 1.0);
    return f0 + (1.0 - f0) * m * m * m * m * m;
}

fn schlick3(f0: vec3<f32>, c: f32) -> vec3<f32> {
    let m = clamp(1.0 - c, 0.0, 1.0);
    let m5 = m * m * m * m * m;
    return f0 + (vec3<f32>(1.0) - f0) * m5;
}

fn ggx_d(a2: f32, cos_h: f32) -> f32 {
    let d = cos_h * cos_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

fn smith_lambda(a2: f32, w: vec3<f32>) -> f32 {
    let c2 = w.z * w.z;
    let t2 = max((1.0 - c2) / c2, 0.0);
    return 0.5 * (-1.0 + sqrt(1.0 + a2 * t2));
}

// bsdf.rs Bsdf::ggx_lobe: the GGX lobe's f·cosθi at half vector h with Fresnel colour fs (.xyz), and D(h) (.w)
fn ggx_lobe(b: Bsdf, wo: vec3<f32>, wi: vec3<f32>, h: vec3<f32>, fs: vec3<f32>) -> vec4<f32> {
    let a2 = b.alpha * b.alpha;
    let d = ggx_d(a2, h.z);
    let g2 = 1.0 / (1.0 + smith_lambda(a2, wo) + smith_lambda(a2, wi));
    return vec4<f32>(fs * (d * g2 / (4.0 * wo.z)), d);
}

// (spec colour, dielectric Fresnel)
fn spec_color(b: Bsdf, c: f32) -> vec4<f32> {
    let fd = schlick1(b.f0d, c);
    let fm = schlick3(b.albedo, c);
    return vec4<f32>(vec3<f32>((1.0 - b.metallic) * fd) + fm * b.metallic, fd);
}

// f·cosθi in .xyz, mixture pdf in .w
fn bsdf_eval(b: Bsdf, wo: vec3<f32>, wi: vec3<f32>) -> vec4<f32> {
    if (wo.z <= 0.0 || wi.z <= 0.0) {
        return vec4<f32>(0.0);
    }
    if (b.p_spec == 0.0) {
        return vec4<f32>(b.albedo * (INV_PI * wi.z), wi.z * INV_PI);
    }
    let h = normalize(wo + wi);
    let voh = max(dot(wo, h), 0.0);
    let sc = spec_color(b, voh);
    let diffuse = b.albedo * ((1.0 - b.metallic) * (1.0 - sc.w) * INV_PI * wi.z);
    let pdf_diff = (1.0 - b.p_spec) * wi.z * INV_PI;
    if (b.alpha == 0.0) {
        let scn = spec_color(b, wo.z);
        return vec4<f32>(b.albedo * ((1.0 - b.metallic) * (1.0 - scn.w) * INV_PI * wi.z), pdf_diff);
    }
    let lobe = ggx_lobe(b, wo, wi, h, sc.xyz);
    let spec = lobe.xyz;
    let d = lobe.w;
    let g1 = 1.0 / (1.0 + smith_lambda(b.alpha * b.alpha, wo));
    let pdf_spec = g1 * d / (4.0 * wo.z);
    return vec4<f32>(diffuse + spec, b.p_spec * pdf_spec + pdf_diff);
}

fn sample_vndf(wo: vec3<f32>, alpha: f32, u: vec2<f32>) -> vec3<f32> {
    let vh = normalize(vec3<f32>(alpha * wo.x, alpha * wo.y, wo.z));
    let lensq = vh.x * vh.x + vh.y * vh.y;
    var t1 = vec3<f32>(1.0, 0.0, 0.0);
    if (lensq > 0.0) {
        t1 = vec3<f32>(-vh.y, vh.x, 0.0) / sqrt(lensq);
    }
    let t2 = cross(vh, t1);
    let r = sqrt(u.x);
    let phi = 2.0 * PI * u.y;
    let p1 = r * cos(phi);
    var p2 = r * sin(phi);
    let s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * p2;
    let nh = t1 * p1 + t2 * p2 + vh * sqrt(max(1.0 - p1 * p1 - p2 * p2, 0.0));
    return normalize(vec3<f32>(alpha * nh.x, alpha * nh.y, max(nh.z, 1e-6)));
}

fn bsdf_sample(b: Bsdf, wo: vec3<f32>, u_lobe: f32, u: vec2<f32>) -> BsdfSample {
    var none = BsdfSample(vec3<f32>(0.0), vec3<f32>(0.0), 0.0, false, false);
    if (wo.z <= 0.0) {
        return none;
    }
    if (b.p_spec == 0.0) {
        let wi = cosine_hemisphere(u);
        if (wi.z <= 0.0) {
            return none;
        }
        return BsdfSample(wi, b.albedo, wi.z * INV_PI, false, true);
    }
    let spec = u_lobe < b.p_spec;
    if (b.alpha == 0.0 && spec) {
        let wi = vec3<f32>(-wo.x, -wo.y, wo.z);
        let sc = spec_color(b, wo.z);
        return BsdfSample(wi, sc.xyz / b.p_spec, b.p_spec, true, true);
    }
    var wi: vec3<f32>;
    if (spec) {
        let h = sample_vndf(wo, b.alpha, u);
        wi = 2.0 * dot(wo, h) * h - wo;
        if (wi.z <= 0.0) {
            return none;
        }
    } else {
        wi = cosine_hemisphere(u);
    }
    let e = bsdf_eval(b, wo, wi);
    if (!(e.w > 0.0)) {
        return none;
    }
    return BsdfSample(wi, e.xyz / e.w, e.w, false, true);
}

// bsdf.rs Bsdf::diffuse_albedo: the diffuse lobe's directional albedo (what multiplies E/pi at a cached vertex)
fn bsdf_diffuse_albedo(b: Bsdf, cos_o: f32) -> vec3<f32> {
    if (b.p_spec == 0.0) {
        return b.albedo;
    }
    var keep: f32;
    if (b.alpha == 0.0) {
        keep = 1.0 - schlick1(b.f0d, cos_o);
    } else {
        keep = (1.0 - b.f0d) * (1.0 - diffuse_fresnel(cos_o));
    }
    return b.albedo * ((1.0 - b.metallic) * keep);
}

// bsdf.rs Bsdf::eval_specular: the GGX lobe's f·cosθi alone
fn bsdf_eval_specular(b: Bsdf, wo: vec3<f32>, wi: vec3<f32>) -> vec3<f32> {
    if (wo.z <= 0.0 || wi.z <= 0.0 || b.p_spec == 0.0 || b.alpha == 0.0) {
        return vec3<f32>(0.0);
    }
    let h = normalize(wo + wi);
    let sc = spec_color(b, max(dot(wo, h), 0.0));
    return ggx_lobe(b, wo, wi, h, sc.xyz).xyz;
}
