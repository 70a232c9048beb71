//! Records which source a build was made from, so that every `summary.json` and every row of a
//! sweep's `results.csv` names it: `JAMFLOW_VERSION` = `<package version>+<12-digit git commit>`,
//! with `.modified` appended when tracked code (crates, apps, Cargo.toml, Cargo.lock) differed from
//! that commit at build time. Without git or outside a checkout (a crates.io download) it is the
//! package version alone. Semver build metadata, so `0.1.0+1e07f07abcde` still reads as 0.1.0.

use std::path::{Path, PathBuf};
use std::process::Command;

fn git(root: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(root)
        .args(args)
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let root = manifest.join("../..");
    let version = std::env::var("CARGO_PKG_VERSION").expect("cargo sets it");
    let code = ["crates", "apps", "Cargo.toml", "Cargo.lock"];
    let full = match git(&root, &["rev-parse", "--short=12", "HEAD"]) {
        Some(rev) if !rev.is_empty() && rev.bytes().all(|b| b.is_ascii_hexdigit()) => {
            let mut args = vec!["status", "--porcelain", "--untracked-files=no", "--"];
            args.extend(code);
            let modified = git(&root, &args).is_some_and(|s| !s.is_empty());
            format!("{version}+{rev}{}", if modified { ".modified" } else { "" })
        }
        _ => version,
    };
    println!("cargo:rustc-env=JAMFLOW_VERSION={full}");

    // Rerun when the commit or the tracked code changes. Only paths that exist are named: cargo
    // reruns a build script on every build while a named path is missing.
    let mut watch: Vec<PathBuf> = code.iter().map(|c| root.join(c)).collect();
    let abs = |p: String| {
        let p = PathBuf::from(p);
        if p.is_absolute() {
            p
        } else {
            root.join(p)
        }
    };
    if let Some(dir) = git(&root, &["rev-parse", "--git-dir"]).map(abs) {
        watch.push(dir.join("HEAD"));
        watch.push(dir.join("index"));
    }
    if let Some(common) = git(&root, &["rev-parse", "--git-common-dir"]).map(abs) {
        watch.push(common.join("packed-refs"));
        if let Some(head_ref) = git(&root, &["symbolic-ref", "-q", "HEAD"]) {
            watch.push(common.join(head_ref));
        }
    }
    for p in watch.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
}
