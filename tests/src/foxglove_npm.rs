//! Foxglove's JSON schemas as npm publishes them (`@foxglove/schemas`), and ajv to
//! validate messages against them: installed, pinned, once under the target
//! directory. Without node or npm a test fails, it does not skip.

use serde_json::Value;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// The packages, pinned: the schemas and the validator must not change under the test.
/// The vendored schemas say which version they are (`assets/foxglove/README.md`).
pub const PACKAGES: [(&str, &str); 3] = [
    ("@foxglove/schemas", "2.1.0"),
    ("ajv", "8.17.1"),
    ("ajv-formats", "3.0.1"),
];

/// The directory holding `node_modules` with [`PACKAGES`], made once for this binary.
pub fn npm_dir(tmp: &Path) -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| install(tmp))
}

fn installed(dir: &Path, name: &str) -> Option<String> {
    let manifest = dir.join("node_modules").join(name).join("package.json");
    let v: Value = serde_json::from_slice(&std::fs::read(manifest).ok()?).ok()?;
    v["version"].as_str().map(str::to_string)
}

fn all_installed(dir: &Path) -> bool {
    PACKAGES
        .iter()
        .all(|(name, version)| installed(dir, name).as_deref() == Some(*version))
}

fn install(tmp: &Path) -> PathBuf {
    let dir = tmp.join("npm-foxglove");
    if !all_installed(&dir) {
        std::fs::create_dir_all(&dir).unwrap();
        // A project of its own, so that npm does not install into an enclosing one.
        std::fs::write(dir.join("package.json"), "{\"private\": true}\n").unwrap();
        let specs: Vec<String> = PACKAGES.iter().map(|(n, v)| format!("{n}@{v}")).collect();
        let status = Command::new("npm")
            .args(["install", "--no-audit", "--no-fund"])
            .args(&specs)
            .current_dir(&dir)
            .status()
            .expect("npm to install the Foxglove schemas and ajv (is npm installed?)");
        assert!(
            status.success(),
            "npm install {specs:?} in {}",
            dir.display()
        );
    }
    assert!(all_installed(&dir), "{PACKAGES:?} in {}", dir.display());
    dir
}

/// Runs the validator (`recorder/tests/validate_foxglove.js`) in `mode` with `args`,
/// `input` on its stdin; the packages under `tmp` (a test's `CARGO_TARGET_TMPDIR`).
pub fn node(tmp: &Path, mode: &str, args: &[String], input: &str) -> Value {
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../recorder/tests/validate_foxglove.js");
    let mut child = Command::new("node")
        .arg(script)
        .arg(npm_dir(tmp))
        .arg(mode)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("node to run the validator (is node installed?)");
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(input.as_bytes()).unwrap();
    drop(stdin);
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "the validator failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}
