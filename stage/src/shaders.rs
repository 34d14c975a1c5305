//! The stage's WGSL sources and the `#include "path"` scheme that assembles them.
//!
//! Every file under `shaders/` is compiled into the binary with `include_str!`; an `#include` line
//! is replaced by the named file (relative to `shaders/`), each file at most once per shader, so
//! shared structs and bindings in `shaders/common/` are written once. `stage/tests/shaders.rs`
//! validates every shader through [`resolve`], exactly as the renderer loads it.

use anyhow::Context as _;

/// Every WGSL file under `shaders/`, by path relative to that folder.
pub const SOURCES: &[(&str, &str)] = &[
    (
        "common/frame.wgsl",
        include_str!("../../shaders/common/frame.wgsl"),
    ),
    (
        "common/lighting.wgsl",
        include_str!("../../shaders/common/lighting.wgsl"),
    ),
    (
        "common/srgb.wgsl",
        include_str!("../../shaders/common/srgb.wgsl"),
    ),
    (
        "composite.wgsl",
        include_str!("../../shaders/composite.wgsl"),
    ),
    ("floor.wgsl", include_str!("../../shaders/floor.wgsl")),
    ("markers.wgsl", include_str!("../../shaders/markers.wgsl")),
    ("scenery.wgsl", include_str!("../../shaders/scenery.wgsl")),
    ("skinned.wgsl", include_str!("../../shaders/skinned.wgsl")),
    ("sky.wgsl", include_str!("../../shaders/sky.wgsl")),
];

/// The complete WGSL of shader `name` (e.g. `"skinned.wgsl"`), includes expanded.
pub fn resolve(name: &str) -> anyhow::Result<String> {
    let (name, source) = lookup(name).with_context(|| format!("no shader named {name:?}"))?;
    let mut out = String::new();
    let mut included = Vec::new();
    expand(name, source, &mut included, &mut out)?;
    Ok(out)
}

fn lookup(name: &str) -> Option<(&'static str, &'static str)> {
    SOURCES.iter().find(|(n, _)| *n == name).copied()
}

fn expand(
    file: &'static str,
    source: &'static str,
    included: &mut Vec<&'static str>,
    out: &mut String,
) -> anyhow::Result<()> {
    included.push(file);
    for (i, line) in source.lines().enumerate() {
        let Some(rest) = line.trim_start().strip_prefix("#include") else {
            out.push_str(line);
            out.push('\n');
            continue;
        };
        let line_number = i + 1;
        let path = rest
            .trim()
            .strip_prefix('"')
            .and_then(|r| r.strip_suffix('"'))
            .with_context(|| {
                format!("{file}:{line_number}: malformed include, expected #include \"path\"")
            })?;
        let (known_path, text) = lookup(path).with_context(|| {
            format!("{file}:{line_number}: {path:?} is not a known shader file")
        })?;
        if !included.contains(&known_path) {
            expand(known_path, text, included, out)?;
        }
    }
    Ok(())
}

/// A shader module from [`resolve`].
pub(super) fn module(device: &wgpu::Device, name: &str) -> anyhow::Result<wgpu::ShaderModule> {
    let source = resolve(name)?;
    Ok(device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn includes_expand_once_and_errors_name_the_line() {
        let skinned = resolve("skinned.wgsl").unwrap();
        assert_eq!(skinned.matches("struct FrameUniform").count(), 1);
        assert_eq!(skinned.matches("fn irradiance").count(), 1);
        assert!(!skinned.contains("#include"));
        let err = resolve("nope.wgsl").unwrap_err().to_string();
        assert!(err.contains("nope.wgsl"), "{err}");
    }
}
