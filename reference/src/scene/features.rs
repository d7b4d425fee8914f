//! What the loader does not model, named: one warning per glTF feature the file uses and the renderer ignores,
//! with what is rendered instead and how many materials, primitives or nodes it touches. A scene must never lose
//! a feature silently (the README's "Supported glTF features" table lists what is modelled).
use gltf::{material::AlphaMode, texture::WrappingMode, Document};

/// Extensions the loader models (everything else in `extensionsUsed` is named).
/// (KHR_texture_transform on the base-colour texture, the one texture read; other textures are named as unmodelled
/// themselves.)
pub const MODELLED_EXTENSIONS: &[&str] =
    &["KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_ior", "KHR_texture_transform"];

/// What is rendered instead of an extension the loader does not model.
fn instead(ext: &str) -> &'static str {
    match ext {
        "KHR_materials_unlit" => "unlit materials are shaded as lit ones",
        "KHR_materials_transmission" | "KHR_materials_volume" | "KHR_materials_diffuse_transmission" => {
            "transmissive materials are opaque"
        }
        "KHR_materials_clearcoat"
        | "KHR_materials_sheen"
        | "KHR_materials_iridescence"
        | "KHR_materials_anisotropy" => "the base layer alone is shaded",
        "KHR_materials_specular" | "KHR_materials_dispersion" => "the metallic-roughness model's defaults",
        "KHR_materials_variants" => "each primitive's default material",
        "EXT_mesh_gpu_instancing" => "each node's mesh is drawn once, at the node (its instances are not)",
        "KHR_mesh_quantization" => "quantized attributes are read only where their accessor type is supported",
        "KHR_animation_pointer" => "the scene at rest",
        "KHR_xmp_json_ld" => "metadata only",
        _ => "not modelled",
    }
}

/// The warnings for `doc` (each once, in a fixed order).
pub fn unmodelled(doc: &Document) -> Vec<String> {
    let mut out = Vec::new();
    let mut count = |what: &str, n: usize, of: &str, instead: &str| {
        if n > 0 {
            out.push(format!("{what} ({n} {of}{}) are not modelled: {instead}", if n == 1 { "" } else { "s" }));
        }
    };
    let mats: Vec<_> = doc.materials().collect();
    let n = |f: &dyn Fn(&gltf::Material) -> bool| mats.iter().filter(|m| f(m)).count();
    count(
        "normal textures",
        n(&|m| m.normal_texture().is_some()),
        "material",
        "shading uses the interpolated vertex normals",
    );
    count(
        "metallic-roughness textures",
        n(&|m| m.pbr_metallic_roughness().metallic_roughness_texture().is_some()),
        "material",
        "the metallic and roughness factors alone",
    );
    count("emissive textures", n(&|m| m.emissive_texture().is_some()), "material", "the emissive factor alone");
    count("alpha MASK and BLEND", n(&|m| m.alpha_mode() != AlphaMode::Opaque), "material", "every surface is opaque");
    let clamped =
        doc.samplers().filter(|s| s.wrap_s() != WrappingMode::Repeat || s.wrap_t() != WrappingMode::Repeat).count();
    count("texture samplers that clamp or mirror", clamped, "sampler", "every texture repeats");
    let prims: Vec<_> = doc.meshes().flat_map(|m| m.primitives()).collect();
    let p = |f: &dyn Fn(&gltf::Primitive) -> bool| prims.iter().filter(|x| f(x)).count();
    count(
        "vertex colour sets other than COLOR_0",
        p(&|x| x.attributes().any(|(s, _)| matches!(s, gltf::Semantic::Colors(n) if n > 0))),
        "primitive",
        "COLOR_0 alone multiplies the base colour",
    );
    count("morph targets", p(&|x| x.morph_targets().next().is_some()), "primitive", "the base mesh is drawn");
    count(
        "light ranges",
        doc.lights().map_or(0, |l| l.filter(|l| l.range().is_some()).count()),
        "light",
        "inverse-square falloff without a cutoff",
    );
    count("skins", doc.skins().count(), "skin", "meshes are drawn in their bind pose");
    count("animations", doc.animations().count(), "animation", "the scene at rest");
    if doc.scenes().count() > 1 {
        out.push(format!(
            "the file holds {} scenes: only the default one (or the first) is rendered",
            doc.scenes().count()
        ));
    }
    for ext in doc.extensions_used() {
        if !MODELLED_EXTENSIONS.contains(&ext) {
            out.push(format!("extension {ext} is not modelled: {}", instead(ext)));
        }
    }
    out
}
