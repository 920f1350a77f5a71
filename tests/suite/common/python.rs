//! The Python side's virtual environment, made once per test run before any
//! Python test uses it (so that no two tests race for an installer): Python's
//! venv with the pinned packages of python/requirements-dev.txt, from the
//! package registry, and the package built into it by maturin.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

static ENV: OnceLock<Result<PathBuf, String>> = OnceLock::new();

/// The environment's Python, set up on first use.
pub fn python() -> PathBuf {
    match ENV.get_or_init(set_up) {
        Ok(env) => env.join("bin/python"),
        Err(e) => panic!("the Python environment could not be set up: {e}"),
    }
}

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn run(cmd: &mut Command, what: &str) -> Result<(), String> {
    let o = cmd.output().map_err(|e| format!("{what}: {e}"))?;
    if o.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{what} failed ({}):\n{}\n{}",
            o.status,
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ))
    }
}

fn set_up() -> Result<PathBuf, String> {
    let env = Path::new(env!("CARGO_TARGET_TMPDIR")).join("py-env");
    let python = env.join("bin/python");
    if !python.exists() {
        let venv = || {
            Command::new("python3")
                .args(["-m", "venv"])
                .arg(&env)
                .output()
        };
        if !venv().is_ok_and(|o| o.status.success()) {
            // A machine without Python's venv: Debian's, as root.
            run(
                Command::new("apt-get")
                    .args(["install", "-y", "-q", "python3", "python3-venv"])
                    .env("DEBIAN_FRONTEND", "noninteractive"),
                "apt-get install python3 python3-venv",
            )?;
            run(
                Command::new("python3").args(["-m", "venv"]).arg(&env),
                "python3 -m venv",
            )?;
        }
    }
    // The pinned packages, installed again only when the pins change.
    let requirements = repo().join("python/requirements-dev.txt");
    let pins = std::fs::read_to_string(&requirements).map_err(|e| e.to_string())?;
    let stamp = env.join("requirements.installed");
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(&pins) {
        run(
            Command::new(&python)
                .args([
                    "-m",
                    "pip",
                    "install",
                    "-q",
                    "--disable-pip-version-check",
                    "-r",
                ])
                .arg(&requirements),
            "pip install -r python/requirements-dev.txt",
        )?;
        std::fs::write(&stamp, &pins).map_err(|e| e.to_string())?;
    }
    // The package itself, built from this tree (cargo does nothing when it is
    // up to date).
    let path = std::env::var_os("PATH").unwrap_or_default();
    let mut paths = vec![env.join("bin")];
    paths.extend(std::env::split_paths(&path));
    run(
        Command::new(env.join("bin/maturin"))
            .args(["develop", "--release", "--quiet", "-m"])
            .arg(repo().join("python/Cargo.toml"))
            .env("VIRTUAL_ENV", &env)
            .env(
                "PATH",
                std::env::join_paths(paths).map_err(|e| e.to_string())?,
            ),
        "maturin develop --release",
    )?;
    Ok(env)
}
