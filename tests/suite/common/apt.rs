//! Debian packages a test needs, installed where missing (as root), one
//! install at a time: two tests installing at once would meet on dpkg's lock.

use std::process::Command;
use std::sync::Mutex;

static APT: Mutex<()> = Mutex::new(());

/// Installs `packages` unless `present()` says they are there; panics with
/// the reason when they cannot be (not root, apt-get failed).
pub fn install(packages: &[&str], present: impl Fn() -> bool) {
    let _one = APT.lock().unwrap_or_else(|e| e.into_inner());
    if present() {
        return;
    }
    let root = Command::new("id")
        .arg("-u")
        .output()
        .map(|o| o.stdout == b"0\n");
    assert!(
        root.unwrap_or(false),
        "{} missing and this test is not root: install them with apt-get",
        packages.join(", ")
    );
    let mut install = vec!["install", "-y", "-qq", "--no-install-recommends"];
    install.extend_from_slice(packages);
    for args in [vec!["update", "-qq"], install] {
        let o = Command::new("apt-get")
            .args(["-o", "DPkg::Lock::Timeout=600"])
            .args(&args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .output()
            .expect("apt-get");
        assert!(
            o.status.success(),
            "apt-get {args:?} failed: {}",
            super::cli::text(&o)
        );
    }
    assert!(
        present(),
        "{} missing after the install",
        packages.join(", ")
    );
}
