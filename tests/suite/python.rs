//! The Python package's tests (python/tests, pytest), against this build's
//! `cobot` binary: one Rust test, so that the README's one command runs them.

use crate::common::python::python;

#[test]
fn the_python_package_passes_its_tests() {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = std::process::Command::new(python())
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "-W",
            "error::DeprecationWarning",
            // pytest's own temporary folders under the build's (it empties
            // them at the start), not one more in /tmp each run.
            "--basetemp",
        ])
        .arg(crate::common::cli::scratch("pytest"))
        .arg(repo.join("python/tests"))
        .env("COBOT_BIN", env!("CARGO_BIN_EXE_cobot"))
        .current_dir(repo)
        .output()
        .expect("pytest");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "pytest failed:\n{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Every test ran: none skipped for a missing tool.
    let summary = out.lines().last().unwrap_or_default();
    assert!(
        summary.contains(" passed") && !summary.contains("skipped"),
        "{summary}"
    );
}
