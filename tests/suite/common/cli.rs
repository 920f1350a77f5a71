//! Running the binary as a user would.

use std::path::PathBuf;
use std::process::{Command, Output};

pub fn cobot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args(args)
        .output()
        .expect("run cobot")
}

/// `name` in the command-line tests' scratch folder.
pub fn tmp(name: &str) -> PathBuf {
    scratch("cli").join(name)
}

/// The scratch folder of a group of tests, under the build's own temporary
/// folder (`target/tmp`): emptied the first time this run asks for it, so
/// that runs do not pile up files, and what the last run wrote stays there
/// to look at.
pub fn scratch(group: &str) -> PathBuf {
    static MADE: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("suite")
        .join(group);
    let mut made = MADE.lock().unwrap_or_else(|p| p.into_inner());
    if !made.iter().any(|g| g == group) {
        let _ = std::fs::remove_dir_all(&dir);
        made.push(group.to_string());
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Runs cobot and requires it to succeed (its output in the failure message).
pub fn cobot_ok(args: &[&str]) -> Output {
    let o = cobot(args);
    assert!(o.status.success(), "cobot {}: {}", args.join(" "), text(&o));
    o
}
