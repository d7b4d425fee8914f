//! Meshes from validated accessors: each accessor's type, count, stride and range checked before it is read,
//! sparse substitutions applied, indices checked against the vertices.
use glam::{Vec2, Vec3};
use gltf::accessor::{DataType, Dimensions};

/// One triangle primitive, read and validated, in the mesh's local space.
#[derive(Clone, Debug)]
pub(super) struct PrimData {
    pub(super) pos: Vec<Vec3>,
    pub(super) nrm: Option<Vec<Vec3>>,
    pub(super) uv: Option<Vec<Vec2>>,
    /// COLOR_0, linear rgb (alpha is not modelled: every surface is opaque)
    pub(super) col: Option<Vec<Vec3>>,
    pub(super) idx: Vec<u32>,
    pub(super) material: u32,
}

impl PrimData {
    pub(super) fn bytes(&self) -> u64 {
        (self.pos.len() * 12
            + self.nrm.as_ref().map_or(0, |n| n.len() * 12)
            + self.uv.as_ref().map_or(0, |u| u.len() * 8)
            + self.col.as_ref().map_or(0, |c| c.len() * 12)
            + self.idx.len() * 4) as u64
    }
}

/// The triangle primitives of a mesh; a bad one is `(primitive, message)`.
pub(super) fn read_mesh(
    mesh: &gltf::Mesh,
    buffers: &[Vec<u8>],
    default_material: u32,
    uv_maps: &[super::UvMap],
    max_elems: u64,
    warnings: &mut Vec<String>,
) -> Result<Vec<PrimData>, (usize, String)> {
    let mut out = Vec::new();
    for prim in mesh.primitives() {
        let e = |msg: String| (prim.index(), msg);
        if prim.mode() != gltf::mesh::Mode::Triangles {
            warnings.push(format!(
                "mesh {} primitive {}: mode {:?} is not triangles; skipped",
                mesh.index(),
                prim.index(),
                prim.mode()
            ));
            continue;
        }
        const F32: &[(Dimensions, DataType, bool)] = &[(Dimensions::Vec3, DataType::F32, false)];
        let v3 = |c: [f64; 4]| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
        let pa = prim.get(&gltf::Semantic::Positions).ok_or_else(|| e("no POSITION attribute".into()))?;
        let pos = read_accessor(&pa, buffers, "POSITION", F32, max_elems, v3).map_err(e)?;
        let same_len = |what: &str, n: usize| {
            if n == pos.len() {
                Ok(())
            } else {
                Err(e(format!("{what} has {n} elements, POSITION {}", pos.len())))
            }
        };
        let nrm = match prim.get(&gltf::Semantic::Normals) {
            Some(a) => Some(read_accessor(&a, buffers, "NORMAL", F32, max_elems, v3).map_err(e)?),
            None => None,
        };
        if let Some(n) = &nrm {
            same_len("NORMAL", n.len())?;
        }
        let material = prim.material().index().map(|i| i as u32).unwrap_or(default_material);
        // the set the material's base-colour texture reads, through its KHR_texture_transform (baked here)
        let map = uv_maps.get(material as usize).copied().unwrap_or_default();
        let set_name = format!("TEXCOORD_{}", map.set);
        let uv = match prim.get(&gltf::Semantic::TexCoords(map.set)) {
            Some(a) => {
                let ok = &[
                    (Dimensions::Vec2, DataType::F32, false),
                    (Dimensions::Vec2, DataType::U8, true),
                    (Dimensions::Vec2, DataType::U16, true),
                ];
                let conv = |c: [f64; 4]| map.apply(Vec2::new(c[0] as f32, c[1] as f32));
                Some(read_accessor(&a, buffers, &set_name, ok, max_elems, conv).map_err(e)?)
            }
            None => {
                if map.textured {
                    warnings.push(format!(
                        "mesh {} primitive {}: its material's base-colour texture reads {set_name}, which the primitive lacks; the texture is read at UV (0, 0)",
                        mesh.index(),
                        prim.index()
                    ));
                }
                None
            }
        };
        if let Some(u) = &uv {
            same_len(&set_name, u.len())?;
        }
        let col = match prim.get(&gltf::Semantic::Colors(0)) {
            Some(a) => {
                // glTF's COLOR_0: vec3 or vec4 of float, or of normalized unsigned byte or short
                let ok = &[
                    (Dimensions::Vec3, DataType::F32, false),
                    (Dimensions::Vec4, DataType::F32, false),
                    (Dimensions::Vec3, DataType::U8, true),
                    (Dimensions::Vec4, DataType::U8, true),
                    (Dimensions::Vec3, DataType::U16, true),
                    (Dimensions::Vec4, DataType::U16, true),
                ];
                let c = read_accessor(&a, buffers, "COLOR_0", ok, max_elems, v3).map_err(e)?;
                if let Some((i, bad)) = c.iter().enumerate().find(|(_, c)| !(c.is_finite() && c.min_element() >= 0.0)) {
                    return Err(e(format!(
                        "COLOR_0 accessor {}: element {i} {:?} is not finite and non-negative",
                        a.index(),
                        bad.to_array()
                    )));
                }
                same_len("COLOR_0", c.len())?;
                Some(c)
            }
            None => None,
        };
        let idx: Vec<u32> = match prim.indices() {
            Some(a) => {
                let ok = &[
                    (Dimensions::Scalar, DataType::U8, false),
                    (Dimensions::Scalar, DataType::U16, false),
                    (Dimensions::Scalar, DataType::U32, false),
                ];
                read_accessor(&a, buffers, "indices", ok, max_elems, |c| c[0] as u32).map_err(e)?
            }
            None => (0..pos.len() as u32).collect(),
        };
        if idx.len() % 3 != 0 {
            return Err(e(format!("{} indices is not a multiple of 3", idx.len())));
        }
        if let Some(&bad) = idx.iter().find(|&&i| i as usize >= pos.len()) {
            return Err(e(format!("index {bad} out of range ({} vertices)", pos.len())));
        }
        out.push(PrimData { pos, nrm, uv, col, idx, material });
    }
    Ok(out)
}

/// The bytes of a buffer view, checked to lie within its buffer.
pub(super) fn view_bytes<'b>(view: &gltf::buffer::View, buffers: &'b [Vec<u8>]) -> Result<&'b [u8], String> {
    let buf = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer view {}: no buffer {}", view.index(), view.buffer().index()))?;
    let (off, len) = (view.offset(), view.length());
    off.checked_add(len).and_then(|end| buf.get(off..end)).ok_or_else(|| {
        format!("buffer view {} (offset {off}, length {len}) runs past its buffer ({} bytes)", view.index(), buf.len())
    })
}

/// `n` components of type `ct` at the start of `b`, as f64; normalized integers map to [0, 1] / [−1, 1].
fn decode_components(b: &[u8], ct: DataType, normalized: bool, n: usize) -> [f64; 4] {
    let mut c = [0.0f64; 4];
    let sz = ct.size();
    for (j, out) in c.iter_mut().enumerate().take(n) {
        let x = &b[j * sz..];
        *out = match ct {
            DataType::I8 => {
                let v = x[0] as i8 as f64;
                if normalized {
                    (v / 127.0).max(-1.0)
                } else {
                    v
                }
            }
            DataType::U8 => {
                let v = x[0] as f64;
                if normalized {
                    v / 255.0
                } else {
                    v
                }
            }
            DataType::I16 => {
                let v = i16::from_le_bytes([x[0], x[1]]) as f64;
                if normalized {
                    (v / 32767.0).max(-1.0)
                } else {
                    v
                }
            }
            DataType::U16 => {
                let v = u16::from_le_bytes([x[0], x[1]]) as f64;
                if normalized {
                    v / 65535.0
                } else {
                    v
                }
            }
            DataType::U32 => u32::from_le_bytes([x[0], x[1], x[2], x[3]]) as f64,
            DataType::F32 => f32::from_le_bytes([x[0], x[1], x[2], x[3]]) as f64,
        };
    }
    c
}

/// Read one accessor, validated before anything is read: its type and component type among `allowed`
/// (type, component type, normalized); `count` from 1 to `max_elems`; a byteStride no smaller than the element;
/// offset + stride × (count − 1) + element within its buffer view, and the view within its buffer. A sparse
/// accessor's substitutions are applied (base values from its view, or zeros), with the sparse indices strictly
/// increasing and below `count`. Each element's components go through `conv`.
fn read_accessor<T: Clone>(
    acc: &gltf::Accessor,
    buffers: &[Vec<u8>],
    what: &str,
    allowed: &[(Dimensions, DataType, bool)],
    max_elems: u64,
    conv: impl Fn([f64; 4]) -> T,
) -> Result<Vec<T>, String> {
    let err = |msg: String| format!("{what} accessor {}: {msg}", acc.index());
    let (dims, ct, norm) = (acc.dimensions(), acc.data_type(), acc.normalized());
    if !allowed.iter().any(|&(d, c, n)| d == dims && c == ct && n == norm) {
        let want: Vec<String> =
            allowed.iter().map(|(d, c, n)| format!("{d:?} of {c:?}{}", if *n { " normalized" } else { "" })).collect();
        return Err(err(format!(
            "{dims:?} of {ct:?}{} is not allowed (expected {})",
            if norm { " normalized" } else { "" },
            want.join(" or ")
        )));
    }
    let ncomp = dims.multiplicity();
    let esize = ncomp * ct.size();
    let count = acc.count();
    if count == 0 {
        return Err(err("count is 0 (glTF needs at least 1)".into()));
    }
    if count as u64 > max_elems {
        return Err(err(format!("count {count} is over the limit of {max_elems} elements")));
    }
    let mut out: Vec<T> = match acc.view() {
        Some(view) => {
            let data = view_bytes(&view, buffers).map_err(err)?;
            let stride = view.stride().unwrap_or(esize);
            if stride < esize {
                return Err(err(format!(
                    "byteStride {stride} of buffer view {} is smaller than its {esize}-byte element",
                    view.index()
                )));
            }
            let off = acc.offset();
            let end =
                ((count - 1) as u64).checked_mul(stride as u64).and_then(|x| x.checked_add(off as u64 + esize as u64));
            if end.is_none_or(|e| e > data.len() as u64) {
                return Err(err(format!(
                    "{count} elements of stride {stride} from offset {off} run past buffer view {} ({} bytes)",
                    view.index(),
                    data.len()
                )));
            }
            (0..count).map(|i| conv(decode_components(&data[off + i * stride..], ct, norm, ncomp))).collect()
        }
        None if acc.sparse().is_some() => vec![conv([0.0; 4]); count],
        None => return Err(err("has neither a buffer view nor sparse values".into())),
    };
    if let Some(sp) = acc.sparse() {
        let n = sp.count();
        if n == 0 || n > count {
            return Err(err(format!("sparse count {n} is not between 1 and the accessor's count {count}")));
        }
        let (iv, vv) = (sp.indices(), sp.values());
        let isz = iv.index_type().size();
        let idata = view_bytes(&iv.view(), buffers).map_err(err)?;
        let vdata = view_bytes(&vv.view(), buffers).map_err(err)?;
        let fits = |off: usize, size: usize, len: usize| {
            (n as u64).checked_mul(size as u64).and_then(|x| x.checked_add(off as u64)).is_some_and(|e| e <= len as u64)
        };
        if !fits(iv.offset(), isz, idata.len()) {
            return Err(err(format!(
                "{n} sparse indices from offset {} run past buffer view {}",
                iv.offset(),
                iv.view().index()
            )));
        }
        if !fits(vv.offset(), esize, vdata.len()) {
            return Err(err(format!(
                "{n} sparse values from offset {} run past buffer view {}",
                vv.offset(),
                vv.view().index()
            )));
        }
        let mut prev: Option<usize> = None;
        for k in 0..n {
            let at = iv.offset() + k * isz;
            let b = &idata[at..at + isz];
            let i = match isz {
                1 => b[0] as usize,
                2 => u16::from_le_bytes([b[0], b[1]]) as usize,
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
            };
            if i >= count || prev.is_some_and(|p| i <= p) {
                return Err(err(format!(
                    "sparse index {i} (entry {k}) is out of range or not increasing (count {count})"
                )));
            }
            prev = Some(i);
            out[i] = conv(decode_components(&vdata[vv.offset() + k * esize..], ct, norm, ncomp));
        }
    }
    Ok(out)
}
