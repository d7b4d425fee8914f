// Twin of reference/src/pt.rs::PtContext::trace (camera paths): NEE + MIS, bounce limits, roulette.
// Needs `pt_params: PtParams` bound by the entry file, and lib/cache.wgsl (the IC final render, §3.3: indirect
// diffuse at the first vertex with a diffuse lobe of a camera path comes from the cache when cache_info.enabled), and
// `fn primary_reuse(pixel, prim, p, ng) -> vec4<f32>` from the entry file (ic/primary: the pixel's interpolation
// reused on its surface, w = 1, or w = 2 where a channel was clamped at 0; w = 0: look the cache up) and
// `fn primary_pos(pixel) -> vec3<f32>` (the pixel's primary hit, from which a linear reuse's offset is taken).

struct PathResult {
    l: vec3<f32>,
    first_t: f32,
    closest: u32,
    shadow: u32,
    lookups: u32,
    misses: u32,
    reused: u32,
    // the first hit as ic/reuse needs it (pt.rs FirstHit): REUSE_SKY on a miss, REUSE_POINT where the radiance
    // leaving it is the same in every direction (a Lambertian BSDF, shading normal kept), else REUSE_OWN
    first_kind: u32,
    first_p: vec3<f32>,
    first_ng: vec3<f32>,
    first_ns: vec3<f32>,
    // pt.rs Deferred: a camera sample's cached light at its primary hit, linear in the pixel's ic/primary
    // (E, ∇E) (an unclamped reuse): k = β · diffuse albedo / π and the offset from the pixel's hit; k = 0: none
    def_k: vec3<f32>,
    def_d: vec3<f32>,
}

// tmin0: the first segment's tmin (record hemisphere rays start past t ≈ 0, see ic/evaluate.rs)
// pixel: a camera path's pixel (ic/primary), NO_HIT for other paths
// count_first_env: count the environment where the first segment misses (PathStart::count_first_environment)
// nee_only_last: the last vertex is lit by NEE alone, no BSDF ray after it (PathStart::nee_only_last)
// stratified_first: every vertex draws from rng::qmc (its own streams) when pt_params.stratified (PathStart::stratified)
fn trace_path(o_in: vec3<f32>, d_in: vec3<f32>, tmin0: f32, rng: Rng, start_bounces: u32, count_first_emission: bool, count_first_env: bool, pixel: u32, nee_only_last: bool, stratified_first: bool) -> PathResult {
    var res = PathResult(vec3<f32>(0.0), f32_inf(), 0u, 0u, 0u, 0u, 0u, REUSE_SKY, vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    var o = o_in;
    var d = d_in;
    var l = vec3<f32>(0.0);
    var beta = vec3<f32>(1.0);
    var prev_pdf = 0.0;
    var prev_delta = true;
    var prev_nl = 1.0;
    // a camera path's or a record's vertices draw from the stratified streams (rng::qmc)
    let stratified = pt_params.stratified != 0u && stratified_first;
    var bounces = start_bounces;
    var emission_only = false;
    // the previous vertex was cached by a cache holding the environment (pt.rs prev_no_env)
    var prev_no_env = false;
    // pt.rs specular_beta: after a cached vertex with a specular lobe, the path goes on with that lobe's weight
    var specular_beta = vec3<f32>(0.0);
    var has_specular_beta = false;
    for (var depth = 0u; depth < pt_params.max_depth; depth++) {
        let base = dim_bounce(depth);
        res.closest += 1u;
        let hit = closest(o, d, select(0.0, tmin0, depth == 0u), f32_inf());
        let count_emission = depth > 0u || count_first_emission;
        if (hit.prim == NO_HIT) {
            var count_env = !prev_no_env;
            if (depth == 0u) {
                count_env = count_first_emission || count_first_env;
            }
            if (count_env && max3(scene_info.environment) > 0.0) {
                var w = 1.0;
                if (!prev_delta) {
                    w = power_heuristic(prev_pdf, prev_nl * pdf_environment());
                }
                l += beta * scene_info.environment * w;
            } else if (prev_no_env && has_specular_beta) {
                // pt.rs: the specular lobe's share of a cached sky is this ray's alone
                l += specular_beta * scene_info.environment;
            }
            break;
        }
        if (depth == 0u) {
            res.first_t = hit.t;
        }
        let sh = surface(o, d, hit.t, hit.prim);
        let mat = materials[sh.material];
        if (count_emission && sh.front && max3(mat.emission) > 0.0) {
            var w = 1.0;
            if (!prev_delta) {
                var pdf_l = pdf_triangle(sh.prim, sh.area, -dot(sh.ng, d), hit.t * hit.t);
                if (prev_no_env) {
                    pdf_l *= no_env_scale();
                }
                w = power_heuristic(prev_pdf, prev_nl * pdf_l);
            }
            l += beta * mat.emission * w;
        }
        if (emission_only) {
            if (has_specular_beta && max3(specular_beta) > 0.0) {
                beta = specular_beta;
                emission_only = false;
            } else {
                break;
            }
        }
        // (a weight left by a delta sample is the path's own beta, and not the next vertex's to use)
        has_specular_beta = false;
        let wo_w = -d;
        let fs = facing(sh, wo_w);
        let ng = fs.ng;
        let ns = fs.ns;
        let frame = frame_new(ns);
        let wo = to_local(frame, wo_w);
        let bsdf = bsdf_new(albedo(mat, sh), mat.metallic, mat.roughness, mat.ior);
        if (depth == 0u) {
            // facing() replaced the shading normal where it faced away from wo (pt.rs ns_flipped)
            let ns_side = select(sh.ns, -sh.ns, dot(sh.ng, wo_w) < 0.0);
            let kept = dot(ns_side, wo_w) > 0.0;
            res.first_kind = select(REUSE_OWN, REUSE_POINT, bsdf.p_spec == 0.0 && kept);
            res.first_p = sh.p;
            res.first_ng = ng;
            res.first_ns = ns;
        }
        let origin = offset_ray_origin(sh.p, ng);

        // the IC final render: the pixel's interpolation (ic/primary) or an octree lookup, before NEE (a cached
        // vertex takes pt_params.light_samples light samples), at the first diffuse vertex or, gathering, after
        // pt_params.gather path-traced diffuse bounces
        var cached = false;
        var cached_linear = false;
        var cached_e = vec3<f32>(0.0);
        var n_light = 1u;
        if (cache_info.enabled != 0u && bounces == pt_params.gather && bsdf_has_diffuse(bsdf)) {
            var reuse = vec4<f32>(0.0);
            if (depth == 0u && pixel != NO_HIT) {
                reuse = primary_reuse(pixel, hit.prim, sh.p, ng);
            }
            if (reuse.w > 0.0) {
                res.reused += 1u;
                cached_e = reuse.xyz;
                cached = true;
                cached_linear = reuse.w == 1.0;
            } else {
                res.lookups += 1u;
                let lk = ic_lookup(sh.p, ng);
                if (lk.w >= cache_info.min_weight) {
                    cached_e = lk.xyz;
                    cached = true;
                } else {
                    res.misses += 1u;
                }
            }
            if (cached) {
                n_light = max(pt_params.light_samples, 1u);
            }
        }

        // this vertex's numbers (rng::dims): two PCG4D calls, lanes [light select, light point x2, BSDF lobe] and
        // [BSDF direction x2, roulette, -]
        // a stratified camera path draws every vertex from its own stratified streams (rng::qmc::vertex), a
        // record's hemisphere path its first vertex only (pt.rs)
        let qmc_vertex = stratified && (depth == 0u || pixel != NO_HIT);
        let qo = depth * QMC_VERTEX_STRIDE;
        // a cache holding the environment's light: NEE here samples the other lights only
        let no_env = cached && cache_info.environment != 0u;
        var ua = vec4<f32>(0.0);
        var ub = vec4<f32>(0.0);
        if (!qmc_vertex) {
            ua = rng_unit4(rng, base);
            ub = rng_unit4(rng, base + 4u);
        }
        // the path's last vertex, lit by NEE alone (pt.rs: no sharp glossy lobe, far from the area lights)
        // (a cached vertex with a specular lobe keeps its BSDF ray: the path goes on along that lobe)
        let cached_mixture = cached && bsdf.p_spec != 0.0;
        let last = nee_only_last && bsdf.alpha >= NEE_ALONE_MIN_ALPHA && ((cached && !cached_mixture) || bounces >= pt_params.max_diffuse_bounces) && nee_alone_ok(sh.p);
        let nl = f32(n_light);
        for (var k = 0u; k < n_light; k++) {
            var u_sel: f32;
            var u_pt: vec2<f32>;
            if (qmc_vertex) {
                // qmc::light_select(k) = 3 + 2k, light_point(k) = 4 + 2k
                u_sel = qmc_1d(rng.seed, rng.index, rng.sample, qo + QMC_LIGHT_SELECT0 + 2u * k);
                u_pt = qmc_2d(rng.seed, rng.index, rng.sample, qo + QMC_LIGHT_POINT0 + 2u * k);
            } else if (k == 0u) {
                u_sel = ua.x;
                u_pt = ua.yz;
            } else {
                // rng::dims::extra_light(k): one 4-aligned block per extra light sample
                let u = rng_unit4(rng, DIM_EXTRA_LIGHT + 4u * (k - 1u));
                u_sel = u.x;
                u_pt = u.yz;
            }
            let ls = sample_light_ex(origin, u_sel, u_pt, no_env);
            if (ls.ok && dot(ls.wi, ng) > 0.0) {
                let e = bsdf_eval(bsdf, wo, to_local(frame, ls.wi));
                if (max3(e.xyz) > 0.0) {
                    var tmax = f32_inf();
                    if (ls.dist >= 0.0) {
                        tmax = ls.dist * (1.0 - 1e-4);
                    }
                    res.shadow += 1u;
                    if (!occluded(origin, ls.wi, 0.0, tmax)) {
                        var w = 1.0;
                        if (ls.pdf != 0.0 && !last) {
                            w = power_heuristic(nl * ls.pdf, e.w);
                        }
                        l += beta * e.xyz * ls.weight * (w / nl);
                    }
                }
            }
        }
        if (cached) {
            let k = beta * bsdf_diffuse_albedo(bsdf, wo.z) * INV_PI;
            l += k * cached_e;
            if (cached_linear && depth == 0u) {
                res.def_k = k;
                res.def_d = sh.p - primary_pos(pixel);
            }
        }
        if (last) {
            break;
        }

        var u_lobe: f32;
        var u_dir: vec2<f32>;
        if (qmc_vertex) {
            u_lobe = qmc_1d(rng.seed, rng.index, rng.sample, qo + QMC_BSDF_LOBE);
            u_dir = qmc_2d(rng.seed, rng.index, rng.sample, qo + QMC_BSDF_DIR);
        } else {
            u_lobe = ua.w;
            u_dir = ub.xy;
        }
        let s = bsdf_sample(bsdf, wo, u_lobe, u_dir);
        if (!s.ok) {
            break;
        }
        if (!s.delta) {
            if (cached || bounces >= pt_params.max_diffuse_bounces) {
                emission_only = true;
            }
            bounces += 1u;
        }
        let wi = to_world(frame, s.wi);
        if (dot(wi, ng) <= 0.0) {
            break;
        }
        if (cached_mixture) {
            // the same ray estimates the specular lobe's indirect light: f_spec·cos / pdf of the mixture
            var w_spec = s.weight;
            if (!s.delta) {
                w_spec = bsdf_eval_specular(bsdf, wo, s.wi) / s.pdf;
            }
            specular_beta = beta * w_spec;
            has_specular_beta = true;
        }
        beta *= s.weight;
        prev_pdf = s.pdf;
        prev_delta = s.delta;
        prev_nl = nl;
        prev_no_env = no_env;
        if (depth + 1u >= pt_params.rr_start) {
            let q = min(max3(beta), 0.95);
            var u_rr = ub.z;
            if (qmc_vertex) {
                var rr = rng_at(rng, base + DIM_ROULETTE);
                u_rr = rng_next(&rr);
            }
            if (u_rr >= q) {
                break;
            }
            beta /= q;
            specular_beta /= q;
        }
        o = origin;
        d = wi;
    }
    // non-finite samples are dropped, as on the CPU
    if (all(l == l) && max3(abs(l)) < 3.0e38) {
        res.l = l;
    } else {
        res.l = vec3<f32>(0.0);
        res.def_k = vec3<f32>(0.0);
    }
    return res;
}
