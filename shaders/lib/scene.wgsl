// Scene bindings (group 0) and what a hit means: twin of reference/src/surface.rs and Scene::albedo.

@group(0) @binding(0) var<storage, read> nodes: array<Bvh2Node>;
@group(0) @binding(1) var<storage, read> prim_indices: array<u32>;
@group(0) @binding(2) var<storage, read> tris: array<TriShading>;
@group(0) @binding(3) var<storage, read> materials: array<Material>;
@group(0) @binding(4) var<storage, read> texels: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> textures: array<TexInfo>;
@group(0) @binding(6) var<storage, read> lights: array<LightRef>;
@group(0) @binding(7) var<storage, read> tri_light: array<u32>;
@group(0) @binding(8) var<storage, read> punctual: array<Punctual>;
@group(0) @binding(9) var<uniform> scene_info: SceneInfo;
// Scene::tri_colors: three (rgb, 0) per triangle with vertex colours (TriShading::color)
@group(0) @binding(10) var<storage, read> tri_colors: array<vec4<f32>>;

fn f32_inf() -> f32 {
    var bits = 0x7f800000u;
    return bitcast<f32>(bits);
}

// x if finite, else 0 (NaN ≠ NaN; |inf| ≥ 3e38)
fn fin(x: f32) -> f32 {
    return select(0.0, x, x == x && abs(x) < 3.0e38);
}

struct Surface {
    p: vec3<f32>,
    ng: vec3<f32>,
    ns: vec3<f32>,
    uv: vec2<f32>,
    color: vec3<f32>,   // interpolated vertex colour, 1 without
    material: u32,
    prim: u32,
    front: bool,
    area: f32,
}

fn surface(o: vec3<f32>, d: vec3<f32>, t: f32, prim: u32) -> Surface {
    let ts = tris[prim];
    let v0 = ts.p0;
    let p = o + d * t;
    let e1 = ts.e1;
    let e2 = ts.e2;
    let c = cross(e1, e2);
    let area2 = length(c);
    let ng = c / area2;
    let dd = p - v0;
    let d00 = dot(e1, e1);
    let d01 = dot(e1, e2);
    let d11 = dot(e2, e2);
    let d20 = dot(dd, e1);
    let d21 = dot(dd, e2);
    let den = area2 * area2;
    let b1 = min(max(fin((d11 * d20 - d01 * d21) / den), 0.0), 1.0);
    let b2 = min(max(fin((d00 * d21 - d01 * d20) / den), 0.0), 1.0 - b1);
    let b0 = 1.0 - b1 - b2;
    let n0 = vec3<f32>(ts.n[0], ts.n[1], ts.n[2]);
    let n1 = vec3<f32>(ts.n[3], ts.n[4], ts.n[5]);
    let n2 = vec3<f32>(ts.n[6], ts.n[7], ts.n[8]);
    let nsum = n0 * b0 + n1 * b1 + n2 * b2;
    let nl = length(nsum);
    var ns = ng;
    if (nl > 0.0 && nl < 3.0e38) {
        ns = nsum * (1.0 / nl);
    }
    let uv = vec2<f32>(ts.uv[0], ts.uv[1]) * b0 + vec2<f32>(ts.uv[2], ts.uv[3]) * b1 + vec2<f32>(ts.uv[4], ts.uv[5]) * b2;
    var color = vec3<f32>(1.0);
    if (ts.color != NO_COLOR) {
        let k = 3u * ts.color;
        color = tri_colors[k].xyz * b0 + tri_colors[k + 1u].xyz * b1 + tri_colors[k + 2u].xyz * b2;
    }
    return Surface(p, ng, ns, uv, color, ts.material, prim, dot(ng, d) < 0.0, 0.5 * area2);
}

// The normals turned to the side `wo` leaves from; a shading normal still facing away falls back to the geometric
// one (as reference/src/pt.rs does). Shared by the path tracer and the world-space candidates.
fn facing(s: Surface, wo: vec3<f32>) -> Surface {
    var r = s;
    if (dot(s.ng, wo) < 0.0) {
        r.ng = -s.ng;
        r.ns = -s.ns;
    }
    if (dot(r.ns, wo) <= 0.0) {
        r.ns = r.ng;
    }
    return r;
}

fn texel(ti: TexInfo, ix: i32, iy: i32) -> vec3<f32> {
    let w = i32(ti.width);
    let h = i32(ti.height);
    let x = ((ix % w) + w) % w;
    let y = ((iy % h) + h) % h;
    return texels[ti.offset + u32(y * w + x)].xyz;
}

fn sample_texture(tex: u32, uv: vec2<f32>) -> vec3<f32> {
    let ti = textures[tex];
    let x = uv.x * f32(ti.width) - 0.5;
    let y = uv.y * f32(ti.height) - 0.5;
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    let ix = i32(x0);
    let iy = i32(y0);
    let a = mix(texel(ti, ix, iy), texel(ti, ix + 1, iy), vec3<f32>(fx));
    let b = mix(texel(ti, ix, iy + 1), texel(ti, ix + 1, iy + 1), vec3<f32>(fx));
    return mix(a, b, vec3<f32>(fy));
}

// Scene::albedo: factor × vertex colour × texture
fn albedo(m: Material, s: Surface) -> vec3<f32> {
    let base = m.base_color * s.color;
    if (m.texture == NO_TEXTURE) {
        return base;
    }
    return base * sample_texture(m.texture, s.uv);
}
