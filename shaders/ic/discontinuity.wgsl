// Stage: ic/discontinuity, ic/dither · Twin: reference/src/ic/discontinuity.rs, reference/src/ic/dither.rs
// Entry points: `down` (2×2 mean of valid pixels: one pyramid level from the one below), `geometry` (a level's
// geometry discontinuity: max over the 4-neighbourhood of k·|Δn| + max(0, |Δp|/fp − 2)/8, 1 next to a miss),
// `irradiance` (pos.x = interpolated luminance, nrm.x = cache-miss fraction: k·|ΔE|/(E+E') over the neighbourhood
// plus the miss term; k is the irradiance gain here; × ((E+E')/2Ē)^b with the brightness weighting),
// `blend` (all levels up-scaled, weights 2^-l), `dither` (F1 thresholds per level, F2 stochastic).
//#include "lib/rng.wgsl"

struct DiscParams {
    w: u32,          // this level (or the full resolution for blend/dither)
    h: u32,
    w2: u32,         // the next level (down)
    h2: u32,
    levels: u32,
    k: f32,
    density: f32,
    seed: u32,
    pass_index: u32,
    brightness: f32, // irradiance: the weight ((E + E') / 2Ē)^brightness where brightness and Ē are > 0
    e_ref: f32,
    _pad2: u32,
}

@group(1) @binding(0) var<storage, read> dp: DiscParams;
// level input: position (xyz) + valid (w > 0.5); normal (xyz) + footprint (w)
@group(1) @binding(1) var<storage, read> pos_in: array<vec4<f32>>;
@group(1) @binding(2) var<storage, read> nrm_in: array<vec4<f32>>;
@group(1) @binding(3) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(1) @binding(4) var<storage, read_write> nrm_out: array<vec4<f32>>;
// maps of all levels, concatenated; offsets/sizes per level (x: offset, y: width, z: height, w: threshold bits)
@group(1) @binding(5) var<storage, read_write> maps: array<f32>;
@group(1) @binding(6) var<storage, read> level_info: array<vec4<u32>>;
@group(1) @binding(7) var<storage, read_write> out_u32: array<u32>;
@group(1) @binding(8) var<storage, read_write> out_f32: array<f32>;

@compute @workgroup_size(8, 8)
fn down(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= dp.w2 || gid.y >= dp.h2) {
        return;
    }
    var sp = vec3<f32>(0.0);
    var sn = vec3<f32>(0.0);
    var sf = 0.0;
    var n = 0u;
    for (var k = 0u; k < 4u; k++) {
        let sx = 2u * gid.x + (k & 1u);
        let sy = 2u * gid.y + (k >> 1u);
        if (sx < dp.w && sy < dp.h) {
            let i = sy * dp.w + sx;
            if (pos_in[i].w > 0.5) {
                sp += pos_in[i].xyz;
                sn += nrm_in[i].xyz;
                sf += nrm_in[i].w;
                n += 1u;
            }
        }
    }
    let o = gid.y * dp.w2 + gid.x;
    if (n > 0u) {
        let inv = 1.0 / f32(n);
        // a level-(l+1) pixel spans twice the footprint
        pos_out[o] = vec4<f32>(sp * inv, 1.0);
        nrm_out[o] = vec4<f32>(sn * inv, 2.0 * (sf * inv));
    } else {
        pos_out[o] = vec4<f32>(0.0);
        nrm_out[o] = vec4<f32>(0.0);
    }
}

fn safe_normalize(v: vec3<f32>) -> vec3<f32> {
    let l = length(v);
    if (l > 0.0 && l < 3.0e38) {
        return v * (1.0 / l);
    }
    return vec3<f32>(0.0);
}

fn pair(i: u32, j: u32) -> f32 {
    let dn = length(safe_normalize(nrm_in[i].xyz) - safe_normalize(nrm_in[j].xyz));
    let scale = max(max(nrm_in[i].w, nrm_in[j].w), 1e-12);
    let dpos = max(length(pos_in[i].xyz - pos_in[j].xyz) / scale - 2.0, 0.0) / 8.0;
    return dp.k * dn + dpos;
}

fn irradiance_pair(i: u32, j: u32) -> f32 {
    let s = pos_in[i].x + pos_in[j].x;
    if (s > 0.0) {
        var w = 1.0;
        if (dp.brightness > 0.0 && dp.e_ref > 0.0) {
            w = pow(s / (2.0 * dp.e_ref), dp.brightness);
        }
        return dp.k * abs(pos_in[i].x - pos_in[j].x) / s * w;
    }
    return 0.0;
}

// max over the 4-neighbourhood of a pixel of a level: the pair term between valid pixels, 1 next to an invalid one
fn neighbour_max(x: u32, y: u32, irradiance_map: bool) -> f32 {
    let i = y * dp.w + x;
    if (pos_in[i].w <= 0.5) {
        return 0.0;
    }
    var d = 0.0;
    let offs = array<vec2<i32>, 4>(vec2<i32>(-1, 0), vec2<i32>(1, 0), vec2<i32>(0, -1), vec2<i32>(0, 1));
    for (var k = 0u; k < 4u; k++) {
        let nx = i32(x) + offs[k].x;
        let ny = i32(y) + offs[k].y;
        if (nx < 0 || ny < 0 || nx >= i32(dp.w) || ny >= i32(dp.h)) {
            continue;
        }
        let j = u32(ny) * dp.w + u32(nx);
        if (pos_in[j].w > 0.5) {
            d = max(d, select(pair(i, j), irradiance_pair(i, j), irradiance_map));
        } else {
            d = max(d, 1.0);
        }
    }
    return clamp(d, 0.0, 1.0);
}

// each writes this level's map at maps[level_info[pass_index].x ..]
@compute @workgroup_size(8, 8)
fn geometry(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= dp.w || gid.y >= dp.h) {
        return;
    }
    maps[level_info[dp.pass_index].x + gid.y * dp.w + gid.x] = neighbour_max(gid.x, gid.y, false);
}

@compute @workgroup_size(8, 8)
fn irradiance(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= dp.w || gid.y >= dp.h) {
        return;
    }
    let i = gid.y * dp.w + gid.x;
    maps[level_info[dp.pass_index].x + i] = min(neighbour_max(gid.x, gid.y, true) + nrm_in[i].x, 1.0);
}

fn map_at(l: u32, x: u32, y: u32) -> f32 {
    let li = level_info[l];
    return maps[li.x + min(y, li.z - 1u) * li.y + min(x, li.y - 1u)];
}

@compute @workgroup_size(8, 8)
fn blend(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= dp.w || gid.y >= dp.h) {
        return;
    }
    var s = 0.0;
    var wsum = 0.0;
    var wl = 1.0;
    for (var l = 0u; l < dp.levels; l++) {
        s += wl * map_at(l, gid.x >> l, gid.y >> l);
        wsum += wl;
        wl *= 0.5;
    }
    out_f32[gid.y * dp.w + gid.x] = s / wsum;
}

// out_u32: 1 where the pixel is selected (before the eligibility filter, which the host applies)
@compute @workgroup_size(8, 8)
fn dither(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= dp.w || gid.y >= dp.h) {
        return;
    }
    let i = gid.y * dp.w + gid.x;
    var sel = false;
    for (var l = 0u; l < dp.levels; l++) {
        let t = bitcast<f32>(level_info[l].w);
        let half = (1u << l) / 2u;
        let bx = gid.x >> l;
        let by = gid.y >> l;
        let rx = min((bx << l) + half, dp.w - 1u);
        let ry = min((by << l) + half, dp.h - 1u);
        if (rx == gid.x && ry == gid.y && map_at(l, bx, by) >= t) {
            sel = true;
        }
    }
    if (!sel) {
        var r = rng_new(dp.seed ^ 0xD17E0000u, i, dp.pass_index);
        if (rng_next(&r) < dp.density * out_f32[i]) {
            sel = true;
        }
    }
    out_u32[i] = select(0u, 1u, sel);
}
