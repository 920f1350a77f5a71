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
/// folder (`target/tmp/suite/PID/GROUP`), so that runs do not pile up files in
/// the system's: each run starts by removing the folders of runs whose
/// process has ended and empties its own, and what the last run wrote stays
/// there to look at. Runs at the same time keep to their own folders.
pub fn scratch(group: &str) -> PathBuf {
    static PRUNED: std::sync::Once = std::sync::Once::new();
    let suite = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("suite");
    PRUNED.call_once(|| {
        let alive = |pid: &str| std::path::Path::new("/proc").join(pid).exists();
        if !std::path::Path::new("/proc/self").exists() {
            return; // no way to tell an ended run here: keep everything
        }
        for entry in std::fs::read_dir(&suite).into_iter().flatten().flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.parse::<u32>().is_ok() && !alive(&name) {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    });
    let dir = suite.join(std::process::id().to_string()).join(group);
    // Emptied at this run's first use: a process id can come round again.
    static MADE: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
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
