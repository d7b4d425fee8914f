//! Bind-group layouts read from the shaders themselves: naga's parse of the assembled entry file lists every
//! buffer a group declares, so a binding added to a `.wgsl` file needs no matching string in Rust.
//!
//! Groups have fixed roles in every shader (`tests/gpu_layout.rs` checks them):
//! 0 the scene (`lib/scene.wgsl`, one bind group per `GpuScene`), 1 the stage's own buffers, 2 the irradiance
//! cache (`lib/cache.wgsl`, one bind group per `GpuCache`), 3 a per-dispatch step uniform or a pass's extras.
//! A group's layout holds every buffer the module declares in it when the entry point uses any of them, and is
//! empty when it uses none (bound to `GpuContext::empty_group`); so the scene and cache layouts are always the
//! whole library's, and one scene or cache bind group serves every pipeline.
//!
//! The compiled objects that carry these groups (`Pipeline`, `EntryFile`) live here too, below the context that
//! caches them (`GpuContext::pipeline` in `dispatch`).
use crate::error::GpuError;
use crate::shaders;
use std::sync::OnceLock;

pub const SCENE: u32 = 0;
pub const STAGE: u32 = 1;
pub const CACHE: u32 = 2;
pub const STEP: u32 = 3;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    Uniform,
    /// read-only storage
    Storage,
    /// read-write storage
    StorageRw,
}

/// One binding: its number, kind and WGSL name.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Binding {
    pub binding: u32,
    pub kind: Kind,
    pub name: String,
}

/// A group's bindings in binding order.
pub type Group = Vec<Binding>;

/// Bindings of every group `0..=highest` that entry point `function` of `module` needs (see the module comment).
pub fn entry_groups(
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
    function: &str,
) -> Result<Vec<Group>, String> {
    let ep = module
        .entry_points
        .iter()
        .position(|e| e.name == function)
        .ok_or_else(|| format!("no entry point {function}"))?;
    let fi = info.get_entry_point(ep);
    let all = module_groups(module)?;
    let used: Vec<bool> = (0..all.len() as u32)
        .map(|g| {
            module
                .global_variables
                .iter()
                .any(|(h, v)| v.binding.as_ref().is_some_and(|b| b.group == g) && !fi[h].is_empty())
        })
        .collect();
    let mut out: Vec<Group> = all.into_iter().zip(&used).map(|(g, &u)| if u { g } else { vec![] }).collect();
    while out.last().is_some_and(|g| g.is_empty()) {
        out.pop();
    }
    Ok(out)
}

/// Every group the module declares (used or not), each in binding order; groups it skips are empty.
pub fn module_groups(module: &naga::Module) -> Result<Vec<Group>, String> {
    let mut groups: Vec<Group> = vec![];
    for (_, v) in module.global_variables.iter() {
        let Some(b) = &v.binding else { continue };
        let name = v.name.clone().unwrap_or_default();
        let kind = match v.space {
            naga::AddressSpace::Uniform => Kind::Uniform,
            naga::AddressSpace::Storage { access } if access.contains(naga::StorageAccess::STORE) => Kind::StorageRw,
            naga::AddressSpace::Storage { .. } => Kind::Storage,
            other => return Err(format!("{name}: {other:?} bindings are not supported (buffers only)")),
        };
        if groups.len() <= b.group as usize {
            groups.resize(b.group as usize + 1, vec![]);
        }
        groups[b.group as usize].push(Binding { binding: b.binding, kind, name });
    }
    for g in &mut groups {
        g.sort_by_key(|b| b.binding);
    }
    Ok(groups)
}

/// The scene's group as `lib/scene.wgsl` declares it (read through an entry that includes it).
pub fn scene_group() -> &'static Group {
    static G: OnceLock<Group> = OnceLock::new();
    G.get_or_init(|| library_group("raycast.wgsl", SCENE))
}

/// The cache's group as `lib/cache.wgsl` declares it.
pub fn cache_group() -> &'static Group {
    static G: OnceLock<Group> = OnceLock::new();
    G.get_or_init(|| library_group("ic/interpolate.wgsl", CACHE))
}

fn library_group(entry: &str, group: u32) -> Group {
    // the shaders are compiled into the binary and validated by tests/gpu_layout.rs, so this cannot fail at run time
    let (m, _) = shaders::analyse(entry).unwrap_or_else(|e| panic!("built-in shader {entry}: {e}"));
    module_groups(&m).unwrap_or_else(|e| panic!("built-in shader {entry}: {e}")).swap_remove(group as usize)
}

pub fn entries(group: &Group) -> Vec<wgpu::BindGroupLayoutEntry> {
    group
        .iter()
        .map(|b| wgpu::BindGroupLayoutEntry {
            binding: b.binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match b.kind {
                    Kind::Uniform => wgpu::BufferBindingType::Uniform,
                    Kind::Storage => wgpu::BufferBindingType::Storage { read_only: true },
                    Kind::StorageRw => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect()
}

/// A compute pipeline with the layouts of its groups, read from the shader (`layout::entry_groups`).
pub struct Pipeline {
    pub pipeline: wgpu::ComputePipeline,
    /// "entry:function", for errors
    pub label: String,
    /// the bindings of each group `0..`, empty where the entry point uses none of a group's
    pub groups: Vec<Group>,
    /// each group as the module declares it: what `GpuContext::bind` builds, so one bind group serves every
    /// entry point of the file (those that use none of it bind the empty group instead)
    pub declared: Vec<Group>,
}

/// An entry file compiled for one context (`GpuContext::modules`), with the groups it declares and those each entry point uses.
pub struct EntryFile {
    pub module: wgpu::ShaderModule,
    pub declared: Vec<Group>,
    pub functions: std::collections::HashMap<String, Vec<Group>>,
}

impl Pipeline {
    /// The bind groups to set, `groups` given by role ([scene, stage, cache, step], as many as the caller has):
    /// `empty` (`GpuContext::empty_group`) where the entry point uses none of a group's bindings.
    pub(crate) fn bound<'g>(
        &self,
        empty: &'g wgpu::BindGroup,
        groups: &[&'g wgpu::BindGroup],
    ) -> Result<Vec<&'g wgpu::BindGroup>, GpuError> {
        self.groups
            .iter()
            .enumerate()
            .map(|(i, g)| match (g.is_empty(), groups.get(i)) {
                (true, _) => Ok(empty),
                (false, Some(b)) => Ok(*b),
                (false, None) => Err(GpuError::Validation(format!(
                    "{}: group {i} ({}) is not bound",
                    self.label,
                    g.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", ")
                ))),
            })
            .collect()
    }
}
