//! What the `perimeter plan` process tests share: running the binary, reading its JSON, temp
//! scenario files, and the check every refusal must pass.

#![allow(dead_code)] // each test binary uses a different part of this module

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

use serde_json::Value;

pub const BIN: &str = env!("CARGO_BIN_EXE_perimeter");

pub fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(name)
}

/// A fresh directory under the system's temp dir, removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = std::env::temp_dir().join(format!("perimeter-cli-plan-{}-{tag}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create a temp dir");
        Self(dir)
    }

    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, text).expect("write a temp scenario");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `perimeter plan PATH [--json]`, with `RUST_LOG` unset so stderr holds only errors.
pub fn plan(path: &Path, json: bool) -> Output {
    let mut command = Command::new(BIN);
    command.arg("plan").arg(path);
    if json {
        command.arg("--json");
    }
    command.env_remove("RUST_LOG").output().expect("run perimeter")
}

pub fn json_of(output: &Output) -> Value {
    serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", String::from_utf8_lossy(&output.stdout)))
}

pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// Exit 1, one line on stderr starting with `error: ` and containing every part, nothing on
/// stdout, no panic. `case` names the input in the failure messages.
pub fn assert_refused(case: &str, output: &Output, parts: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{case}: exit status {:?}, stderr {stderr}", output.status);
    assert!(!stderr.contains("panicked"), "{case}: panicked: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{case}: stderr is not one line: {stderr}");
    assert!(stderr.starts_with("error: "), "{case}: {stderr}");
    for part in parts {
        assert!(stderr.contains(part), "{case}: expected {part:?} in {stderr}");
    }
    assert!(output.stdout.is_empty(), "{case}: printed a report for a refused plan");
}
