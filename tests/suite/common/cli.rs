//! Running the binary as a user would.

use std::path::PathBuf;
use std::process::{Command, Output};

pub fn cobot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cobot"))
        .args(args)
        .output()
        .expect("run cobot")
}

pub fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cobot-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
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
