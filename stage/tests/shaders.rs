//! Every WGSL file under `shaders/` is known to the runtime, assembles through the runtime's own
//! `#include` resolver, validates with naga, and its uniform/storage structs have the size of the
//! Rust types uploaded into them.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use choreo_stage::gpu_types::{FrameUniform, SpotLight};
use choreo_stage::shaders;

fn shader_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders")
}

fn wgsl_files_on_disk(dir: &Path, prefix: &str, out: &mut BTreeSet<String>) {
    for entry in std::fs::read_dir(dir).expect("shaders/ is readable") {
        let path = entry.expect("directory entry").path();
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if path.is_dir() {
            wgsl_files_on_disk(&path, &format!("{prefix}{name}/"), out);
        } else if name.ends_with(".wgsl") {
            out.insert(format!("{prefix}{name}"));
        }
    }
}

fn parse_and_validate(name: &str) -> naga::Module {
    let source = shaders::resolve(name).unwrap_or_else(|err| panic!("{name}: {err:#}"));
    let module = naga::front::wgsl::parse_str(&source)
        .unwrap_or_else(|err| panic!("{name}: {}", err.emit_to_string(&source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|err| panic!("{name}: {}", err.emit_to_string(&source)));
    module
}

#[test]
fn every_shader_file_is_compiled_in_and_validates() {
    let mut on_disk = BTreeSet::new();
    wgsl_files_on_disk(&shader_dir(), "", &mut on_disk);
    let compiled_in: BTreeSet<String> = shaders::SOURCES
        .iter()
        .map(|(name, _)| (*name).to_owned())
        .collect();
    assert_eq!(
        on_disk, compiled_in,
        "shaders/ and choreo_stage::shaders::SOURCES differ"
    );
    assert!(on_disk.len() >= 8, "only {} shader files", on_disk.len());

    for (name, text) in shaders::SOURCES {
        let disk = std::fs::read_to_string(shader_dir().join(name)).unwrap();
        assert_eq!(&disk, text, "{name}: compiled-in text is stale");
        // Shared files validate on their own too (no entry points, only declarations).
        parse_and_validate(name);
    }

    let entry_points = [
        (
            "skinned.wgsl",
            &["vs_main", "vs_shadow", "fs_main", "fs_reflected"][..],
        ),
        (
            "scenery.wgsl",
            &["vs_main", "fs_main", "vs_glass", "fs_glass"][..],
        ),
        ("floor.wgsl", &["vs_main", "fs_main"][..]),
        ("sky.wgsl", &["vs_main", "fs_main"][..]),
        ("composite.wgsl", &["vs_main", "fs_main"][..]),
    ];
    for (name, expected) in entry_points {
        let module = parse_and_validate(name);
        let found: BTreeSet<&str> = module
            .entry_points
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        for entry in expected {
            assert!(found.contains(entry), "{name}: no entry point {entry}");
        }
    }
}

#[test]
fn shader_structs_match_the_rust_types() {
    let checks = [
        ("skinned.wgsl", "FrameUniform", size_of::<FrameUniform>()),
        ("skinned.wgsl", "SpotLight", size_of::<SpotLight>()),
        ("floor.wgsl", "FrameUniform", size_of::<FrameUniform>()),
        ("sky.wgsl", "FrameUniform", size_of::<FrameUniform>()),
    ];
    for (shader, struct_name, rust_size) in checks {
        let module = parse_and_validate(shader);
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, ty)| ty.name.as_deref() == Some(struct_name))
            .unwrap_or_else(|| panic!("{shader}: no struct {struct_name}"));
        let naga::TypeInner::Struct { span, .. } = ty.inner else {
            panic!("{shader}: {struct_name} is not a struct");
        };
        assert_eq!(
            span as usize, rust_size,
            "{shader}: WGSL {struct_name} is {span} bytes, Rust {rust_size}"
        );
    }
}
