//! Scenes with a closed-form answer (fixtures/analytic, written by scripts/make_fixtures.py). Each test states
//! its bound: the image mean must lie within 4 standard errors (from the renderer's own per-pixel variance)
//! plus a small deterministic slack, of the analytic value.
mod common;
use irrcache::reference::{
    accel::{CasterKind, Ray},
    glam::Vec3,
    pt::{Budget, PtParams},
    scene::Scene,
};

fn expected(scene_file: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(common::fixture(scene_file)).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["asset"]["extras"]["expected"].clone()
}

fn rgb(v: &serde_json::Value) -> Vec3 {
    Vec3::new(v[0].as_f64().unwrap() as f32, v[1].as_f64().unwrap() as f32, v[2].as_f64().unwrap() as f32)
}

/// Mean and standard error of the image mean, per channel.
fn mean_and_se(out: &irrcache::reference::pt::RenderOutput) -> (Vec3, Vec3) {
    let n = out.image.data.len() as f32;
    let var_sum = out.variance.data.iter().fold(Vec3::ZERO, |a, v| a + *v);
    (out.image.mean(), (var_sum).powf(0.5) / n)
}

fn assert_close(what: &str, got: Vec3, se: Vec3, want: Vec3, rel_slack: f32) {
    for k in 0..3 {
        let tol = 4.0 * se[k] + rel_slack * want[k].abs() + 1e-6;
        assert!(
            (got[k] - want[k]).abs() <= tol,
            "{what}: channel {k}: got {} want {} (tolerance {tol}, se {})",
            got[k],
            want[k],
            se[k]
        );
    }
}

#[test]
fn diffuse_plane_under_constant_sky_reflects_albedo_times_radiance() {
    let s = common::load("analytic/sky-plane.gltf");
    let want = rgb(&expected("analytic/sky-plane.gltf")["radiance"]);
    for bounces in [0, 2] {
        let out = common::render(
            &s,
            16,
            16,
            Budget::Spp(64),
            PtParams { max_diffuse_bounces: bounces, ..Default::default() },
            CasterKind::default_kind(),
        );
        let (m, se) = mean_and_se(&out);
        assert_close(&format!("sky plane, {bounces} bounces"), m, se, want, 1e-3);
    }
}

#[test]
fn diffuse_plane_under_the_sun_gets_cosine_irradiance() {
    let s = common::load("analytic/sun-plane.gltf");
    assert_eq!(s.suns.len(), 1);
    let want = rgb(&expected("analytic/sun-plane.gltf")["radiance"]);
    let out = common::render(&s, 16, 16, Budget::Spp(8), PtParams::default(), CasterKind::default_kind());
    let (m, se) = mean_and_se(&out);
    // every sample is exact (delta light, nothing above the plane): the slack is float rounding only
    assert_close("sun plane", m, se, want, 1e-4);
}

#[test]
fn diffuse_plane_under_a_point_light_follows_inverse_square_cosine() {
    let s = common::load("analytic/point-plane.gltf");
    let e = expected("analytic/point-plane.gltf");
    let (i, h) = (e["intensity"].as_f64().unwrap() as f32, e["light_height"].as_f64().unwrap() as f32);
    let albedo = s.materials[0].base_color;
    let (w, hgt) = (16u32, 16u32);
    let out = common::render(&s, w, hgt, Budget::Spp(16), PtParams::default(), CasterKind::default_kind());
    let cam = s.camera(None).unwrap();
    for (y, x) in [(0, 0), (8, 8), (15, 3), (2, 14)] {
        // the analytic value averaged over the pixel with a 16×16 grid of sub-pixel positions
        let mut want = Vec3::ZERO;
        for sy in 0..16 {
            for sx in 0..16 {
                let d = cam.direction(x as f32 + (sx as f32 + 0.5) / 16.0, y as f32 + (sy as f32 + 0.5) / 16.0, w, hgt);
                let t = -cam.position.y / d.y;
                let p = cam.position + d * t;
                let l = Vec3::new(0.0, h, 0.0) - p;
                let cos = l.y / l.length();
                want += albedo / std::f32::consts::PI * i * cos / l.length_squared();
            }
        }
        want /= 256.0;
        let got = out.image.get(x, y);
        assert!(((got - want) / want).abs().max_element() < 2e-3, "pixel ({x},{y}): got {got} want {want}");
    }
}

/// The spot fixture's light as its closed form reads it: intensity, position, axis, t(cos angle from the axis).
fn spot_fixture() -> (Scene, Vec3, Vec3, Vec3, impl Fn(f32) -> f32) {
    let s = common::load("analytic/spot-plane.gltf");
    let e = expected("analytic/spot-plane.gltf");
    let (i, pos, axis) = (rgb(&e["intensity"]), rgb(&e["position"]), rgb(&e["axis"]));
    let (inner, outer) = (e["inner"].as_f64().unwrap() as f32, e["outer"].as_f64().unwrap() as f32);
    assert_eq!((s.points.len(), s.suns.len()), (1, 0));
    assert!(s.stats.warnings.is_empty(), "{:?}", s.stats.warnings);
    let cone = s.points[0].spot.expect("the spot is modelled");
    assert!((cone.direction - axis).length() < 1e-5, "the spot shines along its node's -Z: {}", cone.direction);
    // KHR_lights_punctual's falloff, from the fixture's own numbers
    let t_of = move |cos_a: f32| ((cos_a - outer.cos()) / (inner.cos() - outer.cos())).clamp(0.0, 1.0);
    (s, i, pos, axis, t_of)
}

#[test]
fn a_spot_light_gives_the_closed_form_irradiance_inside_its_falloff_and_none_outside() {
    // E = I t² cos θp / d² at points along a line through the cone on the plane y = 0: one light, so a light
    // sample's weight × cos θp is E exactly (up to rounding); outside the outer cone no sample at all
    let (s, i, pos, axis, t_of) = spot_fixture();
    let lights = irrcache::reference::lights::Lights::new(&s);
    let centre = pos + axis * (-pos.y / axis.y);
    let (mut inside, mut ramp, mut dark) = (0, 0, 0);
    for k in 0..=400 {
        let p = centre + Vec3::new(-2.5 + 5.0 * k as f32 / 400.0, 0.0, 0.3);
        let l = pos - p;
        let t = t_of(axis.dot(-l.normalize()));
        let unlit = i * (l.y / l.length()) / l.length_squared();
        let want = unlit * t * t;
        match lights.sample(&s, p, 0.5, [0.5, 0.5]) {
            None => {
                assert_eq!(t, 0.0, "{p}: no light sample inside the cone (t {t})");
                dark += 1;
            }
            Some(ls) => {
                let got = ls.weight * ls.wi.y;
                // relative to the uncut E: near the outer edge cos θ − cos outer cancels, in both
                assert!(((got - want).abs() / unlit).max_element() < 1e-5, "{p}: E {got}, closed form {want} (t {t})");
                if t == 1.0 {
                    inside += 1;
                } else {
                    ramp += 1;
                }
            }
        }
    }
    assert!(inside > 20 && ramp > 20 && dark > 20, "inside {inside}, falloff {ramp}, outside {dark}");
}

#[test]
fn diffuse_plane_under_a_spot_light_follows_its_cone() {
    // the path tracer's image of the same plane: each pixel against the closed form averaged over it (16×16
    // sub-pixel positions). Pixels wholly inside the inner cone match to 2e-3; in the falloff the field varies
    // across a pixel, so 16 samples match to 5 %, and the region's sum to 3e-3; outside the outer cone exactly 0
    let (s, i, pos, axis, t_of) = spot_fixture();
    let albedo = s.materials[0].base_color;
    let (w, hgt) = (32u32, 32u32);
    let out = common::render(&s, w, hgt, Budget::Spp(16), PtParams::default(), CasterKind::default_kind());
    let cam = s.camera(None).unwrap();
    let (mut inside, mut dark) = (0, 0);
    let (mut ramp_got, mut ramp_want, mut ramp_n) = (Vec3::ZERO, Vec3::ZERO, 0);
    let (mut all_got, mut all_want) = (Vec3::ZERO, Vec3::ZERO);
    for y in 0..hgt {
        for x in 0..w {
            let (mut want, mut ts) = (Vec3::ZERO, Vec::new());
            for sy in 0..16 {
                for sx in 0..16 {
                    let d =
                        cam.direction(x as f32 + (sx as f32 + 0.5) / 16.0, y as f32 + (sy as f32 + 0.5) / 16.0, w, hgt);
                    let p = cam.position + d * (-cam.position.y / d.y);
                    let l = pos - p;
                    let t = t_of(axis.dot(-l.normalize()));
                    ts.push(t);
                    want += albedo / std::f32::consts::PI * i * t * t * (l.y / l.length()) / l.length_squared();
                }
            }
            want /= 256.0;
            let got = out.image.get(x, y);
            let rel = ((got - want).abs() / want.max(Vec3::splat(1e-30))).max_element();
            (all_got, all_want) = (all_got + got, all_want + want);
            if ts.iter().all(|&t| t == 0.0) {
                dark += 1;
                assert_eq!(got, Vec3::ZERO, "pixel ({x},{y}) lies outside the outer cone");
            } else if ts.iter().all(|&t| t == 1.0) {
                inside += 1;
                assert!(rel < 2e-3, "pixel ({x},{y}) inside the inner cone: got {got} want {want}");
            } else if ts.iter().all(|&t| t > 0.0 && t < 1.0) {
                (ramp_got, ramp_want, ramp_n) = (ramp_got + got, ramp_want + want, ramp_n + 1);
                assert!(rel < 5e-2, "pixel ({x},{y}) in the falloff: got {got} want {want}");
            }
        }
    }
    eprintln!("{inside} pixels inside the inner cone, {ramp_n} in the falloff, {dark} outside the outer cone");
    assert!(inside >= 20 && ramp_n >= 50 && dark >= 50, "the fixture frames all three regions");
    let rel = |a: Vec3, b: Vec3| ((a - b).abs() / b).max_element();
    assert!(rel(ramp_got, ramp_want) < 3e-3, "the falloff's sum: got {ramp_got} want {ramp_want}");
    assert!(rel(all_got, all_want) < 3e-3, "the image's sum: got {all_got} want {all_want}");
}

#[test]
fn furnace_radiance_is_a_geometric_series_cut_at_the_bounce_limit() {
    let s = common::load("analytic/furnace.gltf");
    let e = expected("analytic/furnace.gltf");
    let (rho, le) = (rgb(&e["albedo"]), rgb(&e["emission"]));
    for bounces in [0u32, 1, 2, 4] {
        // L = Le · Σ_{i=0}^{B+1} ρ^i : emission seen directly, plus B+1 reflections (the last one by NEE)
        let want = (0..=bounces + 1).fold(Vec3::ZERO, |a, i| a + le * rho.powf(i as f32));
        let out = common::render(
            &s,
            16,
            16,
            Budget::Spp(64),
            PtParams { max_diffuse_bounces: bounces, rr_start: 100, ..Default::default() },
            CasterKind::default_kind(),
        );
        let (m, se) = mean_and_se(&out);
        assert_close(&format!("furnace, {bounces} bounces"), m, se, want, 1e-3);
    }
}

#[test]
fn russian_roulette_is_unbiased_in_the_furnace() {
    let s = common::load("analytic/furnace.gltf");
    let e = expected("analytic/furnace.gltf");
    let (rho, le) = (rgb(&e["albedo"]), rgb(&e["emission"]));
    let want = (0..=5).fold(Vec3::ZERO, |a, i| a + le * rho.powf(i as f32));
    let out = common::render(
        &s,
        16,
        16,
        Budget::Spp(128),
        PtParams { max_diffuse_bounces: 4, rr_start: 1, ..Default::default() },
        CasterKind::default_kind(),
    );
    let (m, se) = mean_and_se(&out);
    assert_close("furnace with roulette from bounce 1", m, se, want, 1e-3);
}

#[test]
fn camera_rays_follow_the_gltf_convention() {
    // the sky-plane camera looks straight down from y = 1: the centre ray hits (0, 0, 0)
    let s: Scene = common::load("analytic/sky-plane.gltf");
    let c = s.camera(None).unwrap();
    let d = c.direction(8.0, 8.0, 16, 16);
    assert!((d - Vec3::new(0.0, -1.0, 0.0)).length() < 1e-5, "{d}");
    let caster = irrcache::reference::accel::build(&s, CasterKind::default_kind()).unwrap();
    let h = caster.closest(&Ray::new(c.position, d)).unwrap();
    assert!((h.t - 1.0).abs() < 1e-5);
}

/// Lambert's formula: the form factor from a point on the plane y = 0 (normal +y) to a planar polygon.
fn polygon_form_factor(p: [f64; 3], poly: &[[f64; 3]]) -> f64 {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let mut f = 0.0;
    for i in 0..poly.len() {
        let (a, b) = (sub(poly[i], p), sub(poly[(i + 1) % poly.len()], p));
        let c = cross(a, b);
        let lc = dot(c, c).sqrt();
        f += lc.atan2(dot(a, b)) * c[1] / lc;
    }
    (f / (2.0 * std::f64::consts::PI)).abs()
}

#[test]
fn diffuse_plane_under_an_area_light_matches_lamberts_form_factor() {
    // NEE on an emissive quad, MIS-weighted against the BSDF rays that hit it: the floor's radiance is
    // albedo · Le · F(p → quad) exactly (the emitter's base colour is black, so nothing else reflects), at any bounce
    // limit. The quad as scripts/make_fixtures.py writes it: 0.6 × 0.6 at height 1, facing down
    let s = common::load("analytic/quad-light.gltf");
    let quad = [[0.2, 1.0, -0.3], [0.8, 1.0, -0.3], [0.8, 1.0, 0.3], [0.2, 1.0, 0.3]];
    let le = s.materials.iter().map(|m| m.emission).find(|e| e.max_element() > 0.0).expect("the fixture's emitter");
    let albedo = s.materials[0].base_color;
    let (w, h) = (32u32, 32u32);
    let cam = s.camera(None).unwrap();
    // the analytic image mean, 8 × 8 sub-pixel positions per pixel (rays above the horizon see nothing)
    let mut want = Vec3::ZERO;
    for y in 0..h {
        for x in 0..w {
            for sy in 0..8 {
                for sx in 0..8 {
                    let d = cam.direction(x as f32 + (sx as f32 + 0.5) / 8.0, y as f32 + (sy as f32 + 0.5) / 8.0, w, h);
                    if d.y < 0.0 {
                        let p = cam.position + d * (-cam.position.y / d.y);
                        want += albedo * le * polygon_form_factor([p.x as f64, 0.0, p.z as f64], &quad) as f32;
                    }
                }
            }
        }
    }
    want /= (w * h * 64) as f32;
    assert!(want.min_element() > 0.0);
    for bounces in [0u32, 2] {
        let out = common::render(
            &s,
            w,
            h,
            Budget::Spp(256),
            PtParams { max_diffuse_bounces: bounces, ..Default::default() },
            CasterKind::default_kind(),
        );
        let (m, se) = mean_and_se(&out);
        // slack: the sub-pixel grid's quadrature of a smooth field (well under 1e-3)
        assert_close(&format!("area light over a plane, {bounces} bounces"), m, se, want, 1e-3);
        eprintln!("area light, {bounces} bounces: got {m} want {want} se {se} (rel {})", (m - want) / want);
    }
}
