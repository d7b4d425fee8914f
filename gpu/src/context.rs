//! The headless wgpu device: adapter by name or the best available (discrete > integrated > virtual > CPU),
//! requested with the adapter's own limits (wgpu's defaults cap storage bindings at 128 MiB) and timestamp queries
//! where supported.
use crate::error::GpuError;
use crate::layout::{EntryFile, Group, Pipeline};

pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    pub timestamps: bool,
    /// shader modules without bounds checks / loop bounding (benchmarks); tests keep the checks
    pub trusted: bool,
    /// seconds per stage label, summed over every dispatch (timestamp queries where the device has them)
    pub stage_seconds: std::sync::Mutex<std::collections::BTreeMap<String, f64>>,
    /// compiled pipelines by (entry, function, trusted)
    pub pipelines: std::sync::Mutex<std::collections::HashMap<String, std::sync::Arc<Pipeline>>>,
    /// bind-group layouts by their bindings, one object per distinct group, so that a scene's or a cache's bind
    /// group fits every pipeline that declares the same group
    pub layouts: std::sync::Mutex<std::collections::HashMap<Group, std::sync::Arc<wgpu::BindGroupLayout>>>,
    /// the bind group of an empty layout: a group an entry point does not use
    pub empty_group: wgpu::BindGroup,
    /// compiled entry files with their groups, by (entry, trusted): parsed once however many entry points a file has
    pub modules: std::sync::Mutex<std::collections::HashMap<String, std::sync::Arc<EntryFile>>>,
    /// the first error no scope caught (out of memory, say) or the device's loss: wgpu's default handler panics;
    /// this one keeps it for the next submit or readback to return (`check_faults`)
    pub faults: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

fn rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// Names of the adapters wgpu can see (Vulkan).
pub fn adapter_names() -> Vec<String> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::VULKAN,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN)).iter().map(|a| a.get_info().name).collect()
}

/// A software rasteriser/compute device (Mesa llvmpipe/lavapipe, SwiftShader, WARP): far slower than the CPU
/// renderer, so `--backend auto` never picks one unasked.
pub fn is_software(info: &wgpu::AdapterInfo) -> bool {
    let n = info.name.to_lowercase();
    info.device_type == wgpu::DeviceType::Cpu
        || ["llvmpipe", "lavapipe", "swiftshader", "warp"].iter().any(|s| n.contains(s))
}

impl GpuContext {
    pub fn new(adapter_name: Option<&str>) -> Result<GpuContext, GpuError> {
        GpuContext::open(adapter_name, true)
    }

    /// The named adapter, else the best one; with `allow_software` false and no name, hardware adapters only
    /// (`GpuError::OnlySoftware` where there are none).
    pub fn open(adapter_name: Option<&str>, allow_software: bool) -> Result<GpuContext, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::VULKAN));
        if adapters.is_empty() {
            return Err(GpuError::NoAdapter);
        }
        adapters.sort_by_key(|a| rank(a.get_info().device_type));
        if adapter_name.is_none() && !allow_software {
            let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
            adapters.retain(|a| !is_software(&a.get_info()));
            if adapters.is_empty() {
                return Err(GpuError::OnlySoftware { available: names.join(", ") });
            }
        }
        let adapter = match adapter_name {
            Some(n) => {
                let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                let pos = adapters.iter().position(|a| a.get_info().name.to_lowercase().contains(&n.to_lowercase()));
                match pos {
                    Some(i) => adapters.swap_remove(i),
                    None => return Err(GpuError::AdapterNotFound { name: n.to_string(), available: names.join(", ") }),
                }
            }
            None => adapters.swap_remove(0),
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut features = wgpu::Features::empty();
        if timestamps {
            features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("irrcache"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        let empty_layout = std::sync::Arc::new(
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("empty"), entries: &[] }),
        );
        let empty_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("empty"),
            layout: &empty_layout,
            entries: &[],
        });
        let layouts = std::sync::Mutex::new(std::collections::HashMap::from([(Group::new(), empty_layout)]));
        let faults: std::sync::Arc<std::sync::Mutex<Option<String>>> = Default::default();
        let keep = |slot: &std::sync::Arc<std::sync::Mutex<Option<String>>>, what: String| {
            let mut f = slot.lock().unwrap_or_else(|p| p.into_inner());
            f.get_or_insert(what);
        };
        let slot = faults.clone();
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
            let what = match &e {
                wgpu::Error::OutOfMemory { .. } => format!("the GPU ran out of memory: {e}"),
                _ => format!("a GPU error no stage caught: {e}"),
            };
            keep(&slot, what)
        }));
        let slot = faults.clone();
        device.set_device_lost_callback(move |reason, msg| {
            if reason != wgpu::DeviceLostReason::Destroyed {
                keep(&slot, format!("the GPU device was lost ({reason:?}): {msg}"))
            }
        });
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
            info,
            limits,
            timestamps,
            trusted: false,
            stage_seconds: Default::default(),
            pipelines: Default::default(),
            layouts,
            empty_group,
            modules: Default::default(),
            faults,
        })
    }

    /// The one layout object of a group's bindings.
    pub fn group_layout(&self, group: &Group) -> std::sync::Arc<wgpu::BindGroupLayout> {
        let mut m = self.layouts.lock().unwrap();
        m.entry(group.clone())
            .or_insert_with(|| {
                std::sync::Arc::new(self.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: None,
                    entries: &crate::layout::entries(group),
                }))
            })
            .clone()
    }

    /// A bind group of `group`'s layout with `bufs` in binding order; a count that does not match is a named error.
    pub fn bind_group(&self, label: &str, group: &Group, bufs: &[&wgpu::Buffer]) -> Result<wgpu::BindGroup, GpuError> {
        if group.len() != bufs.len() {
            let names: Vec<&str> = group.iter().map(|b| b.name.as_str()).collect();
            return Err(GpuError::Validation(format!(
                "{label}: {} buffers for the {} bindings [{}]",
                bufs.len(),
                group.len(),
                names.join(", ")
            )));
        }
        let entries: Vec<wgpu::BindGroupEntry> = group
            .iter()
            .zip(bufs)
            .map(|(b, buf)| wgpu::BindGroupEntry { binding: b.binding, resource: buf.as_entire_binding() })
            .collect();
        Ok(self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &self.group_layout(group),
            entries: &entries,
        }))
    }

    pub fn describe(&self) -> String {
        format!(
            "{} ({:?}, {}, driver {} {})",
            self.info.name, self.info.device_type, self.info.backend, self.info.driver, self.info.driver_info
        )
    }

    /// Compile an entry file (prelude + includes), with or without runtime checks.
    pub fn shader(&self, entry: &str) -> Result<wgpu::ShaderModule, GpuError> {
        let src = crate::shaders::assemble(entry).map_err(GpuError::Shader)?;
        let desc = wgpu::ShaderModuleDescriptor { label: Some(entry), source: wgpu::ShaderSource::Wgsl(src.into()) };
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let m = if self.trusted {
            // SAFETY: the shaders index only within arrayLength-checked ranges and bounded loops; the checked
            // variant runs the same code in every test
            unsafe { self.device.create_shader_module_trusted(desc, wgpu::ShaderRuntimeChecks::unchecked()) }
        } else {
            self.device.create_shader_module(desc)
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader(format!("{entry}: {e}")));
        }
        Ok(m)
    }

    /// The first uncaught GPU error or the device's loss, as an error naming it (the work since is not to be
    /// trusted); Ok while there is none.
    pub fn check_faults(&self) -> Result<(), GpuError> {
        match self.faults.lock().unwrap_or_else(|p| p.into_inner()).clone() {
            Some(f) => Err(GpuError::Fault(f)),
            None => Ok(()),
        }
    }

    /// Fail with a named error if a buffer of `size` bytes for `what` exceeds the device's limits.
    pub fn check_size(&self, what: &str, size: u64) -> Result<(), GpuError> {
        let limit = self.limits.max_storage_buffer_binding_size.min(self.limits.max_buffer_size);
        if size > limit {
            return Err(GpuError::TooLarge { what: what.to_string(), size, limit, device: self.info.name.clone() });
        }
        Ok(())
    }
}
