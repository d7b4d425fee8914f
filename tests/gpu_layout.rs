//! No GPU needed: every WGSL entry point parses and validates with naga (so a broken shader fails CI anywhere),
//! the Rust Pod twins have the WGSL structs' member offsets and sizes, and no .wgsl file redefines a prelude
//! constant.
use irrcache_gpu::{naga, shaders, types};

#[test]
fn every_entry_point_validates() {
    for e in shaders::ENTRIES {
        shaders::validate(e).unwrap_or_else(|err| panic!("{err}"));
    }
}

#[test]
fn pod_twins_match_the_wgsl_layout() {
    let modules: Vec<naga::Module> = shaders::ENTRIES.iter().map(|e| shaders::validate(e).unwrap()).collect();
    let mut checked = Vec::new();
    for (name, size, fields) in types::fields() {
        let (_, ty) = modules
            .iter()
            .flat_map(|m| m.types.iter())
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("WGSL struct {name} not found"));
        check(name, size, &fields, &ty.inner);
        checked.push(name);
    }
    // every WGSL struct that names a Rust twin in its comment (`struct X {  // gpu::types::GpuX`, `// reference::…`,
    // `// obvhs::…`) is one of those checked: a new shared struct cannot skip the check
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut twins = Vec::new();
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "wgsl") {
                for line in std::fs::read_to_string(&p).unwrap().lines() {
                    let Some(rest) = line.strip_prefix("struct ") else { continue };
                    let name = rest.split([' ', '{']).next().unwrap().to_string();
                    if rest.split("//").nth(1).is_some_and(|c| c.contains("::")) {
                        twins.push(name);
                    }
                }
            }
        }
    }
    assert!(twins.len() >= 20, "the scan found the shared structs ({} of them)", twins.len());
    let missed: Vec<&String> = twins.iter().filter(|t| !checked.contains(&t.as_str())).collect();
    assert!(
        missed.is_empty(),
        "WGSL structs with a Rust twin whose layout no test checks (add them to gpu::types::fields): {missed:?}"
    );
}

fn check(name: &str, size: usize, fields: &[(&str, usize)], inner: &naga::TypeInner) {
    let naga::TypeInner::Struct { members, span } = inner else { panic!("{name} is not a struct") };
    assert_eq!(*span as usize, size, "{name}: WGSL span {span} vs Rust size {size}");
    assert_eq!(members.len(), fields.len(), "{name}: WGSL has {} members, Rust lists {}", members.len(), fields.len());
    for (m, (fname, off)) in members.iter().zip(fields) {
        assert_eq!(m.name.as_deref(), Some(*fname), "{name}: member order");
        assert_eq!(m.offset as usize, *off, "{name}.{fname}: WGSL offset {} vs Rust {off}", m.offset);
    }
}

#[test]
fn no_shader_redefines_a_prelude_constant() {
    let names = shaders::prelude_names();
    assert!(names.len() > 5);
    for (path, src) in shaders::SOURCES {
        for n in &names {
            assert!(
                !src.contains(&format!("const {n}:")) && !src.contains(&format!("const {n} ")),
                "{path} defines {n}, which the Rust prelude owns"
            );
        }
    }
}

#[test]
fn every_shader_file_is_embedded() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut files = Vec::new();
    for sub in ["", "lib", "test"] {
        for e in std::fs::read_dir(dir.join(sub)).unwrap().flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "wgsl") {
                files.push(if sub.is_empty() {
                    p.file_name().unwrap().to_string_lossy().into_owned()
                } else {
                    format!("{sub}/{}", p.file_name().unwrap().to_string_lossy())
                });
            }
        }
    }
    for f in files {
        assert!(
            shaders::SOURCES.iter().any(|(p, _)| *p == f),
            "shaders/{f} is not listed in gpu/src/shaders.rs::SOURCES"
        );
    }
}

#[test]
fn every_stage_lives_under_its_name() {
    // one name per stage (reference::stage::Stage): its CPU module, GPU module and shader exist where the id says,
    // and every shader entry point belongs to a stage (or is a test probe)
    use irrcache::reference::stage::Stage;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut shaders_named = std::collections::BTreeSet::new();
    for s in Stage::ALL {
        let f = s.files();
        for p in [f.cpu, f.gpu, f.shader].into_iter().flatten() {
            assert!(root.join(p).is_file(), "{s}: {p} does not exist");
        }
        // the id is the module path, except where Stage::files documents why not
        let named = [
            f.cpu == Some(&*format!("reference/src/{}.rs", s.id())),
            f.gpu == Some(&*format!("gpu/src/{}.rs", s.id())),
            f.shader == Some(&*format!("shaders/{}.wgsl", s.id())),
        ];
        let exceptions = match s {
            Stage::Raycast => [false, true, true],  // the CPU casters are reference/src/accel/
            Stage::Dither => [true, false, false],  // the GPU dithers in the discontinuity chain
            Stage::Insert => [false, false, false], // CPU only, in ic/cache.rs
            Stage::Sort => [false, true, true],     // GPU only
            Stage::Refine => [true, false, false],  // the GPU refines through its ic/evaluate
            _ => [true, true, true],
        };
        assert_eq!(named, exceptions, "{s}: {f:?}");
        if let Some(sh) = f.shader {
            shaders_named.insert(sh.trim_start_matches("shaders/").to_string());
        }
        // and its GPU-vs-CPU tests under the same name: tests/diff/<dir>.rs (dither is checked in its chain)
        let diff = root.join("tests/diff").join(format!("{}.rs", s.dir()));
        match s {
            Stage::Dither => assert!(root.join("tests/diff/ic_discontinuity.rs").is_file()),
            Stage::Insert => assert!(f.gpu.is_none(), "ic/insert gained a GPU twin: give it tests/diff/ic_insert.rs"),
            _ => assert!(diff.is_file(), "{s}: no {}", diff.display()),
        }
    }
    for e in shaders::ENTRIES {
        assert!(shaders_named.contains(*e) || e.starts_with("test/"), "shader entry {e} belongs to no stage::Stage");
    }
}

#[test]
fn bind_groups_come_from_the_shaders_and_keep_their_roles() {
    // gpu/src/layout.rs: group 0 is the scene, 2 the cache, each the library's whole group wherever an entry point
    // uses it (so one GpuScene / GpuCache bind group fits every pipeline); 1 the stage's own, 3 a step; no more
    // than 4 groups (wgpu's default max_bind_groups)
    use irrcache_gpu::layout::{self, Kind, CACHE, SCENE, STAGE, STEP};
    let scene = layout::scene_group();
    let cache = layout::cache_group();
    assert_eq!(scene.len(), 11, "lib/scene.wgsl: {scene:?}");
    assert!(
        scene[..9].iter().all(|b| b.kind == Kind::Storage)
            && scene[9].kind == Kind::Uniform
            && scene[9].name == "scene_info"
            && scene[10].kind == Kind::Storage
            && scene[10].name == "tri_colors"
    );
    assert_eq!(
        cache.iter().map(|b| (b.binding, b.name.as_str())).collect::<Vec<_>>(),
        [(0, "ic_records"), (1, "oct_nodes"), (2, "oct_refs"), (3, "cache_info")]
    );
    let mut uses = [0usize; 4];
    for e in shaders::ENTRIES {
        let (m, info) = shaders::analyse(e).unwrap();
        let declared = layout::module_groups(&m).unwrap();
        assert!(declared.len() <= 4, "{e}: {} groups", declared.len());
        for ep in &m.entry_points {
            let groups = layout::entry_groups(&m, &info, &ep.name).unwrap();
            for (g, bindings) in groups.iter().enumerate() {
                if bindings.is_empty() {
                    continue;
                }
                uses[g] += 1;
                assert_eq!(bindings, &declared[g], "{e}:{}: group {g} is the module's whole group", ep.name);
                match g as u32 {
                    SCENE => assert_eq!(bindings, scene, "{e}:{}: group 0 is the scene's", ep.name),
                    CACHE => assert_eq!(bindings, cache, "{e}:{}: group 2 is the cache's", ep.name),
                    STAGE | STEP => assert!(
                        bindings.iter().all(|b| !scene.contains(b) && !cache.contains(b)),
                        "{e}:{}: group {g} repeats a scene or cache binding",
                        ep.name
                    ),
                    _ => unreachable!(),
                }
            }
        }
    }
    assert!(uses.iter().all(|&u| u > 0), "every role is used by some entry point: {uses:?}");
    // an entry point that reads no scene gets an empty group 0: the lookups bind only their queries and the cache
    let (m, info) = shaders::analyse("ic/interpolate.wgsl").unwrap();
    let g = layout::entry_groups(&m, &info, "main").unwrap();
    assert!(g[0].is_empty());
    assert_eq!(
        g[1].iter().map(|b| (b.name.as_str(), b.kind)).collect::<Vec<_>>(),
        [("queries", Kind::Storage), ("results", Kind::StorageRw)]
    );
    assert_eq!(&g[2], cache);
}
