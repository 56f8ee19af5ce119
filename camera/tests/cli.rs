//! The camera binary on bad input: a clear error and a failing exit code, never a panic.

use std::process::Command;

#[test]
fn a_missing_run_directory_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_camera"))
        .args(["--run", "/nonexistent/run-dir"])
        .output()
        .expect("running camera");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("/nonexistent/run-dir/run.json"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_missing_or_malformed_resume_file_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("camera-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch directory");
    let file = dir.join("camera-resume.json");
    let _ = std::fs::remove_file(&file);
    for content in [None, Some("{\"restarts\": -1}")] {
        if let Some(c) = content {
            std::fs::write(&file, c).expect("resume file");
        }
        let out = Command::new(env!("CARGO_BIN_EXE_camera"))
            .args(["--run", "/nonexistent/run-dir", "--resume"])
            .arg(&file)
            .output()
            .expect("running camera");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(&*file.to_string_lossy()), "{stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
