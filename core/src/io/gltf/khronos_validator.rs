//! Runs the Khronos glTF validator (npm `gltf-validator`, installed by
//! `packaging/install-gltf-validator.sh`) on exported bytes, for tests.

use std::path::PathBuf;

/// What the validator found.
#[derive(Debug)]
pub struct Validation {
    pub errors: u64,
    pub warnings: u64,
    /// The validator's issue list as JSON, for failure messages.
    pub report: String,
}

/// Validates GLB bytes; `None` (after saying why on stderr) when node or the validator is missing.
pub fn validate_glb(bytes: &[u8]) -> Option<Validation> {
    let prefix = std::env::var_os("CHOREO_NODE_MODULES")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/choreo/node"))
        })?;
    let module = prefix.join("node_modules").join("gltf-validator");
    if !module.join("package.json").is_file() {
        eprintln!(
            "skipping Khronos validation: {} missing (run packaging/install-gltf-validator.sh)",
            module.display()
        );
        return None;
    }
    let dir = tempfile::tempdir().ok()?;
    let file = dir.path().join("export.glb");
    std::fs::write(&file, bytes).ok()?;
    let script = "const v = require(process.argv[1]); const fs = require('fs');\
        v.validateBytes(new Uint8Array(fs.readFileSync(process.argv[2])), {maxIssues: 200})\
        .then(r => console.log(JSON.stringify(r.issues)))\
        .catch(e => { console.error(e); process.exit(2); });";
    let output = match std::process::Command::new("node")
        .arg("-e")
        .arg(script)
        .arg(&module)
        .arg(&file)
        .output()
    {
        Ok(output) => output,
        Err(err) => {
            eprintln!("skipping Khronos validation: cannot run node: {err}");
            return None;
        }
    };
    assert!(
        output.status.success(),
        "validator failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report = String::from_utf8_lossy(&output.stdout).into_owned();
    let issues: serde_json::Value = serde_json::from_str(&report).expect("validator JSON");
    Some(Validation {
        errors: issues["numErrors"].as_u64().unwrap_or(u64::MAX),
        warnings: issues["numWarnings"].as_u64().unwrap_or(u64::MAX),
        report,
    })
}
