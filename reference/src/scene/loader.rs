//! The glTF 2.0 loader: bytes to a [`Scene`], validated before anything is allocated (accessors, node graph,
//! instancing, textures' headers), every glTF feature it does not model named (`super::features`). Here the
//! buffers, the node-graph walk, cameras and lights; meshes from their accessors in `loader/accessor.rs`,
//! materials and textures in `loader/material.rs`.
use super::uri::read_uri;
use super::*;
use accessor::{read_mesh, PrimData};
use material::{read_materials, Materials, UvMap};

mod accessor;
mod material;

impl Scene {
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Self::load_with(path, &LoadLimits::default())
    }

    /// [`Scene::load`] under explicit limits.
    pub fn load_with(path: &Path, limits: &LoadLimits) -> Result<Scene, SceneError> {
        if !path.exists() {
            return Err(SceneError::NotFound(path.to_path_buf()));
        }
        let pstr = path.display().to_string();
        // another format by its extension (.obj, .fbx, .usd…): said as such, not as a JSON parser's complaint
        if let Some(ext) = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()) {
            if ext != "gltf" && ext != "glb" {
                return Err(SceneError::Gltf {
                    path: pstr,
                    msg: format!("a .{ext} file: irrcache reads glTF 2.0 scenes (.gltf or .glb; Blender exports them)"),
                });
            }
        }
        let bytes = crate::files::read_regular(path, limits.max_file_bytes)
            .map_err(|msg| SceneError::Gltf { path: pstr.clone(), msg })?;
        let base = path.parent().map(|p| if p.as_os_str().is_empty() { PathBuf::from(".") } else { p.to_path_buf() });
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        Self::from_slice_with(&bytes, base.as_deref(), &pstr, &name, limits)
    }

    pub fn cornell_box() -> Scene {
        Self::from_slice(CORNELL_BOX_GLB, None, "<built-in cornell-box.glb>", "cornell-box")
            .expect("built-in Cornell box loads")
    }

    /// Load from glTF/GLB bytes; `base` resolves relative URIs (None: only embedded data).
    pub fn from_slice(bytes: &[u8], base: Option<&Path>, label: &str, name: &str) -> Result<Scene, SceneError> {
        Self::from_slice_with(bytes, base, label, name, &LoadLimits::default())
    }

    /// [`Scene::from_slice`] under explicit limits.
    pub fn from_slice_with(
        bytes: &[u8],
        base: Option<&Path>,
        label: &str,
        name: &str,
        limits: &LoadLimits,
    ) -> Result<Scene, SceneError> {
        let gerr = |msg: String| SceneError::Gltf { path: label.to_string(), msg };
        let too_large = |msg: String| SceneError::TooLarge { path: label.to_string(), msg };
        let (doc, mut blob) = parse_gltf(bytes).map_err(gerr)?;
        let mut bytes_planned: u64 = 0;
        // buffers
        let mut buffers: Vec<Vec<u8>> = Vec::new();
        for b in doc.buffers() {
            let berr = |msg: String| SceneError::Buffer { path: label.into(), index: b.index(), msg };
            if b.length() as u64 > limits.max_file_bytes {
                return Err(berr(format!(
                    "its byteLength {} is over the limit of {} bytes",
                    b.length(),
                    limits.max_file_bytes
                )));
            }
            let data = match b.source() {
                gltf::buffer::Source::Bin => blob.take().ok_or_else(|| berr("GLB has no BIN chunk".into()))?,
                // only the declared bytes: a file far larger than its byteLength costs nothing more
                gltf::buffer::Source::Uri(uri) => read_uri(uri, base, b.length() as u64, true).map_err(berr)?,
            };
            if data.len() < b.length() {
                return Err(berr(format!("{} bytes, the glTF says {}", data.len(), b.length())));
            }
            bytes_planned += data.len() as u64;
            if bytes_planned > limits.max_bytes {
                return Err(too_large(format!(
                    "its buffers hold {}, over the memory limit of {}",
                    human_bytes(bytes_planned),
                    human_bytes(limits.max_bytes)
                )));
            }
            buffers.push(data);
        }
        let Materials { mut materials, mut uv_maps, textures, mut warnings } =
            read_materials(&doc, &buffers, base, label, limits, &mut bytes_planned)?;
        let default_material = materials.len() as u32;
        materials.push(Material::default());
        uv_maps.push(UvMap::default());
        // every glTF feature the file uses that the renderer does not model, named (never silently dropped)
        warnings.extend(features::unmodelled(&doc));

        let mut s = Scene {
            name: name.to_string(),
            positions: vec![],
            normals: vec![],
            uvs: vec![],
            colors: vec![],
            triangles: vec![],
            tri_material: vec![],
            materials,
            textures,
            suns: vec![],
            points: vec![],
            environment: Vec3::ZERO,
            cameras: vec![],
            stats: LoadStats { warnings, ..LoadStats::default() },
            shading: vec![],
            hot: vec![],
            tri_colors: vec![],
            hash: 0,
        };
        let scene =
            doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| gerr("the glTF has no scene".into()))?;
        if let Some(env) =
            scene.extras().as_ref().and_then(|raw| serde_json::from_str::<serde_json::Value>(raw.get()).ok())
        {
            if let Some(r) = env.pointer("/environment/radiance").and_then(|v| v.as_array()) {
                let v: Vec<f32> = r.iter().filter_map(|x| x.as_f64()).map(|x| x as f32).collect();
                if v.len() == 3 && v.iter().all(|x| x.is_finite() && *x >= 0.0) {
                    s.environment = Vec3::new(v[0], v[1], v[2]);
                } else {
                    s.stats.warnings.push(
                        "scenes[0].extras.environment.radiance is not 3 finite non-negative numbers; ignored".into(),
                    );
                }
            }
        }
        // the node graph: no cycles, bounded depth; how often each node is instanced (a DAG multiplies)
        let instances = node_instances(&doc, &scene, limits).map_err(|(node, msg)| SceneError::Node {
            path: label.into(),
            node,
            msg,
        })?;
        // every mesh that is instanced, read and validated once (local space), before anything is flattened
        let mut meshes: Vec<Option<Vec<PrimData>>> = vec![None; doc.meshes().len()];
        let (mut total_tris, mut total_instances) = (0u64, 0u64);
        for n in doc.nodes() {
            let k = instances[n.index()];
            total_instances = total_instances.saturating_add(k);
            if k == 0 {
                continue;
            }
            if let Some(mesh) = n.mesh() {
                if meshes[mesh.index()].is_none() {
                    let prims = read_mesh(
                        &mesh,
                        &buffers,
                        default_material,
                        &uv_maps,
                        limits.max_bytes / 16,
                        &mut s.stats.warnings,
                    )
                    .map_err(|(prim, msg)| SceneError::Mesh {
                        path: label.into(),
                        mesh: mesh.index(),
                        prim,
                        msg,
                    })?;
                    bytes_planned += prims.iter().map(PrimData::bytes).sum::<u64>();
                    meshes[mesh.index()] = Some(prims);
                }
                let tris =
                    meshes[mesh.index()].as_ref().map_or(0, |p| p.iter().map(|p| p.idx.len() as u64 / 3).sum::<u64>());
                total_tris = total_tris.saturating_add(tris.saturating_mul(k));
            }
        }
        if total_instances > limits.max_instances {
            return Err(too_large(format!(
                "the node graph instances {total_instances} nodes, over the limit of {}",
                limits.max_instances
            )));
        }
        if total_tris > limits.max_triangles {
            return Err(too_large(format!(
                "{total_tris} triangles after instancing, over the limit of {}",
                limits.max_triangles
            )));
        }
        let need = bytes_planned.saturating_add(total_tris.saturating_mul(BYTES_PER_TRIANGLE));
        if need > limits.max_bytes {
            return Err(too_large(format!(
                "{total_tris} triangles after instancing need about {}, over the memory limit of {} (--max-memory)",
                human_bytes(need),
                human_bytes(limits.max_bytes)
            )));
        }
        s.positions.reserve(total_tris as usize * 3);
        // depth-first in file order (reverse push), so "the first camera node" is the first in the file; the graph
        // is acyclic and its size bounded (checked above)
        let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
        stack.reverse();
        while let Some((node, parent)) = stack.pop() {
            let nerr =
                |msg: String| SceneError::Node { path: label.into(), node: item_label(node.index(), node.name()), msg };
            let local = match node.transform() {
                gltf::scene::Transform::Matrix { matrix } => Mat4::from_cols_array_2d(&matrix),
                gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
                    Mat4::from_scale_rotation_translation(
                        Vec3::from(scale),
                        Quat::from_array(rotation),
                        Vec3::from(translation),
                    )
                }
            };
            let world = parent * local;
            let first = stack.len();
            stack.extend(node.children().map(|c| (c, world)));
            stack[first..].reverse();
            if let Some(mesh) = node.mesh() {
                if let Some(prims) = &meshes[mesh.index()] {
                    s.add_mesh(prims, world);
                }
            }
            if let Some(cam) = node.camera() {
                if let gltf::camera::Projection::Perspective(p) = cam.projection() {
                    let name = node.name().or(cam.name()).unwrap_or("camera").to_string();
                    s.cameras.push(perspective_camera(name, &p, world).map_err(nerr)?);
                } else {
                    s.stats.warnings.push(format!("camera {:?} is orthographic; ignored", cam.name()));
                }
            }
            if let Some(light) = node.light() {
                let (color, intensity) = (Vec3::from(light.color()), light.intensity());
                let c = color * intensity;
                if !(color.is_finite()
                    && color.min_element() >= 0.0
                    && intensity.is_finite()
                    && intensity >= 0.0
                    && c.is_finite())
                {
                    return Err(nerr(format!(
                        "light {}: color {:?} x intensity {intensity} must be finite and non-negative",
                        item_label(light.index(), light.name()),
                        color.to_array()
                    )));
                }
                match light.kind() {
                    gltf::khr_lights_punctual::Kind::Directional => {
                        let d = world.transform_vector3(-Vec3::Z).normalize();
                        if !d.is_finite() {
                            return Err(nerr("directional light: the node's world transform has no direction (zero or non-finite matrix)".into()));
                        }
                        s.suns.push(DirectionalLight { direction: d, irradiance: c });
                    }
                    gltf::khr_lights_punctual::Kind::Point => {
                        let p = world.transform_point3(Vec3::ZERO);
                        if !p.is_finite() {
                            return Err(nerr("point light: the node's world position is not finite".into()));
                        }
                        s.points.push(PointLight { position: p, intensity: c, spot: None });
                    }
                    gltf::khr_lights_punctual::Kind::Spot { inner_cone_angle, outer_cone_angle } => {
                        let p = world.transform_point3(Vec3::ZERO);
                        let d = world.transform_vector3(-Vec3::Z).normalize();
                        if !(p.is_finite() && d.is_finite()) {
                            return Err(nerr("spot light: the node's world transform has no position or direction (zero or non-finite matrix)".into()));
                        }
                        let cone = SpotCone::new(d, inner_cone_angle, outer_cone_angle)
                            .map_err(|m| nerr(format!("light {}: {m}", item_label(light.index(), light.name()))))?;
                        s.points.push(PointLight { position: p, intensity: c, spot: Some(cone) });
                    }
                }
            }
        }
        s.stats.triangles = s.triangles.len();
        s.stats.emissive_triangles = s.tri_material.iter().filter(|&&m| s.materials[m as usize].is_emissive()).count();
        if s.triangles.is_empty() {
            return Err(SceneError::Empty {
                path: label.into(),
                dropped: s.stats.dropped_degenerate + s.stats.dropped_non_finite,
            });
        }
        if s.stats.dropped_degenerate > 0 {
            s.stats.warnings.push(format!("{} degenerate triangles dropped", s.stats.dropped_degenerate));
        }
        if s.stats.dropped_non_finite > 0 {
            s.stats
                .warnings
                .push(format!("{} triangles with NaN or infinite vertices dropped", s.stats.dropped_non_finite));
        }
        if s.stats.emissive_triangles == 0 && s.suns.is_empty() && s.points.is_empty() && s.environment == Vec3::ZERO {
            s.stats.warnings.push("the scene has no lights: the image will be black".into());
        }
        // all 1 (no primitive has COLOR_0): no colours, so the scene's arrays and hash are those of before
        if s.colors.iter().all(|&c| c == Vec3::ONE) {
            s.colors = vec![];
        }
        s.pack_triangles();
        s.hash = s.compute_hash();
        Ok(s)
    }

    /// One instance of a mesh (read and validated by [`read_mesh`]) under `world`.
    fn add_mesh(&mut self, prims: &[PrimData], world: Mat4) {
        let nmat = Mat3::from_mat4(world).inverse().transpose();
        let flip = Mat3::from_mat4(world).determinant() < 0.0; // mirrored instance: keep the front face CCW
        for prim in prims {
            let pos: Vec<Vec3> = prim.pos.iter().map(|p| world.transform_point3(*p)).collect();
            for t in prim.idx.chunks_exact(3) {
                let (a, b, c) = if flip { (t[0], t[2], t[1]) } else { (t[0], t[1], t[2]) };
                let (p0, p1, p2) = (pos[a as usize], pos[b as usize], pos[c as usize]);
                if !(p0.is_finite() && p1.is_finite() && p2.is_finite()) {
                    self.stats.dropped_non_finite += 1;
                    continue;
                }
                let ng = (p1 - p0).cross(p2 - p0);
                // relative threshold: area tiny against the edge lengths (zero area, collinear, repeated vertices)
                let scale = (p1 - p0).length_squared().max((p2 - p0).length_squared()).max((p2 - p1).length_squared());
                if !(ng.length_squared() > 1e-12 * scale * scale) || scale == 0.0 {
                    self.stats.dropped_degenerate += 1;
                    continue;
                }
                let ngn = ng.normalize();
                let base = self.positions.len() as u32;
                for (k, &vi) in [a, b, c].iter().enumerate() {
                    self.positions.push([p0, p1, p2][k]);
                    let n = prim
                        .nrm
                        .as_ref()
                        .map(|n| (nmat * n[vi as usize]).normalize_or_zero())
                        .filter(|n| n.is_finite() && n.length_squared() > 0.5)
                        .unwrap_or(ngn);
                    self.normals.push(n);
                    self.uvs
                        .push(prim.uv.as_ref().map(|u| u[vi as usize]).filter(|u| u.is_finite()).unwrap_or(Vec2::ZERO));
                    self.colors.push(prim.col.as_ref().map_or(Vec3::ONE, |c| c[vi as usize]));
                }
                self.triangles.push([base, base + 1, base + 2]);
                self.tri_material.push(prim.material);
            }
        }
    }
}

/// `gltf::Gltf::from_slice` (GLB or JSON, validated) with the checks it misses, found by fuzzing: a GLB header
/// whose length field is under its own 12 bytes (gltf 1.4.0 subtracts unchecked: an overflow panic where overflow
/// checks are on), a primitive's POSITION accessor index past the end (gltf-json 1.4.1's validation indexes
/// `accessors` with it before checking it), and an image with a bufferView but no mimeType, or with neither a
/// bufferView nor a uri (`gltf::Image::source` unwraps both).
fn parse_gltf(bytes: &[u8]) -> Result<(gltf::Document, Option<Vec<u8>>), String> {
    if let (Some(b"glTF"), Some(len)) = (bytes.get(..4), bytes.get(8..12)) {
        let len = u32::from_le_bytes([len[0], len[1], len[2], len[3]]);
        if len < 12 {
            return Err(format!("GLB header: total length {len} is shorter than the 12-byte header"));
        }
    }
    let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| e.to_string())?;
    let json = gltf.document.into_json();
    check_position_indices(&json)?;
    for (i, img) in json.images.iter().enumerate() {
        match (&img.buffer_view, &img.uri, &img.mime_type) {
            (Some(_), _, None) => return Err(format!("images[{i}]: an image in a bufferView needs a mimeType")),
            (None, None, _) => return Err(format!("images[{i}]: neither a uri nor a bufferView")),
            _ => {}
        }
    }
    Ok((gltf::Document::from_json(json).map_err(|e| e.to_string())?, gltf.blob))
}

/// Every primitive's POSITION accessor exists (what gltf-json's validation assumes before it checks indices).
fn check_position_indices(json: &gltf::json::Root) -> Result<(), String> {
    use gltf::json::validation::Checked;
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(i) = prim.attributes.get(&Checked::Valid(gltf::Semantic::Positions)) {
                if i.value() >= json.accessors.len() {
                    return Err(format!(
                        "meshes[{m}].primitives[{p}].attributes.POSITION: accessor {} does not exist (the file has {})",
                        i.value(),
                        json.accessors.len()
                    ));
                }
            }
        }
    }
    Ok(())
}

/// How many times `scene` instances each node (0: unreachable), walking the graph depth-first with an on-stack
/// set: a cycle is refused naming a node on it, and so is a hierarchy deeper than `limits.max_depth`. Counts
/// saturate; the caller checks them against the caps.
fn node_instances(
    doc: &gltf::Document,
    scene: &gltf::Scene,
    limits: &LoadLimits,
) -> Result<Vec<u64>, (String, String)> {
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let label = |i: usize| item_label(i, nodes[i].name());
    let children: Vec<Vec<usize>> = nodes.iter().map(|n| n.children().map(|c| c.index()).collect()).collect();
    let deep = || format!("the node hierarchy below it is deeper than {} levels", limits.max_depth);
    // 0 unvisited, 1 on the stack, 2 done
    let mut state = vec![0u8; nodes.len()];
    let mut height = vec![0usize; nodes.len()];
    let mut post = Vec::with_capacity(nodes.len());
    for root in scene.nodes() {
        let r = root.index();
        if state[r] != 0 {
            continue;
        }
        state[r] = 1;
        let mut stack: Vec<(usize, usize)> = vec![(r, 0)];
        while let Some(top) = stack.last_mut() {
            let v = top.0;
            if let Some(&c) = children[v].get(top.1) {
                top.1 += 1;
                match state[c] {
                    0 => {
                        state[c] = 1;
                        stack.push((c, 0));
                        if stack.len() > limits.max_depth {
                            return Err((label(r), deep()));
                        }
                    }
                    1 if c == v => return Err((label(c), "is its own child (a cycle in the node graph)".into())),
                    1 => {
                        return Err((
                            label(c),
                            format!("is its own ancestor (a cycle in the node graph, through node {})", label(v)),
                        ))
                    }
                    _ => {}
                }
            } else {
                height[v] = 1 + children[v].iter().map(|&c| height[c]).max().unwrap_or(0);
                if height[v] > limits.max_depth {
                    return Err((label(v), deep()));
                }
                state[v] = 2;
                post.push(v);
                stack.pop();
            }
        }
    }
    // reverse post-order is topological: a node's count is final before it passes it to its children
    let mut count = vec![0u64; nodes.len()];
    for root in scene.nodes() {
        count[root.index()] = count[root.index()].saturating_add(1);
    }
    for &v in post.iter().rev() {
        let k = count[v];
        for &c in &children[v] {
            count[c] = count[c].saturating_add(k);
        }
    }
    Ok(count)
}

/// A perspective camera at `world`, its values range-checked (the caller names the node).
fn perspective_camera(name: String, p: &gltf::camera::Perspective, world: Mat4) -> Result<Camera, String> {
    let yfov = p.yfov();
    if !(yfov.is_finite() && (1e-6..std::f32::consts::PI).contains(&yfov)) {
        return Err(format!("camera yfov {yfov} is not an angle in (0, π) radians"));
    }
    let aspect = p.aspect_ratio();
    let max = crate::image::MAX_SIDE as f32;
    if let Some(a) = aspect {
        if !(a.is_finite() && a >= 1.0 / max && a <= max) {
            return Err(format!("camera aspectRatio {a} is not between 1/{max} and {max}"));
        }
    }
    let det = Mat3::from_mat4(world).determinant();
    let (_, rot, pos) = world.to_scale_rotation_translation();
    let (right, up, forward) = ((rot * Vec3::X).normalize(), (rot * Vec3::Y).normalize(), (rot * -Vec3::Z).normalize());
    if !(det != 0.0 && det.is_finite() && pos.is_finite() && right.is_finite() && up.is_finite() && forward.is_finite())
    {
        return Err("the camera's world transform is singular or not finite (a zero matrix or scale?)".into());
    }
    Ok(Camera { name, position: pos, right, up, forward, yfov, aspect })
}
