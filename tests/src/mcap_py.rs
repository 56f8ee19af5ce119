//! Recordings as another implementation reads them: the `mcap` package from PyPI
//! (`recorder/tests/read_mcap.py`), in a virtual environment made once under the
//! target directory. Nothing is skipped: without Python or PyPI a test fails.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The PyPI package, pinned: the reader must not change under the tests.
pub const MCAP_PY: &str = "mcap==1.6.0";

/// The environment's interpreter under `tmp` (a test's `CARGO_TARGET_TMPDIR`), made
/// once per test binary.
pub fn python(tmp: &Path) -> PathBuf {
    static PYTHON: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    PYTHON.get_or_init(|| make_python(tmp)).clone()
}

fn make_python(tmp: &Path) -> PathBuf {
    let venv = tmp.join("py-mcap");
    let python = venv.join("bin/python");
    let ready = |p: &Path| {
        Command::new(p)
            .args(["-c", "import mcap.stream_reader"])
            .status()
            .is_ok_and(|s| s.success())
    };
    if !ready(&python) {
        let made = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .expect("python3 to make a virtual environment");
        assert!(made.success(), "python3 -m venv {}", venv.display());
        let pip = Command::new(venv.join("bin/pip"))
            .args(["install", "--quiet", "--disable-pip-version-check", MCAP_PY])
            .status()
            .expect("pip");
        assert!(pip.success(), "pip install {MCAP_PY}");
    }
    assert!(ready(&python), "{MCAP_PY} importable in {}", venv.display());
    python
}

/// What the independent reader finds in the segment at `path`: per topic the
/// message count, sequences, schema and encoding; the attachments; the first and last
/// log time; whether the file ends before its footer.
pub fn read(tmp: &Path, path: &Path) -> Value {
    read_with(tmp, path, None)
}

/// As [`read`], writing every JSON message into `json_lines` too, a line
/// `{"schema": name, "message": value}` each.
pub fn read_with(tmp: &Path, path: &Path, json_lines: Option<&Path>) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../recorder/tests/read_mcap.py");
    let out = Command::new(python(tmp))
        .arg(script)
        .arg(path)
        .args(json_lines)
        .output()
        .expect("running the independent reader");
    assert!(
        out.status.success(),
        "the independent reader failed on {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the reader's JSON")
}
