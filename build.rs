//! Build facts the binary reports about itself:
//! - `SOOTPATH_GIT_COMMIT`: the checkout's short commit, with `-dirty` when
//!   tracked files differ from it, or `unknown` without git (e.g. a source
//!   tarball); `sootpath --version` and every summary.json carry it.
//!
//! Nothing here depends on the environment (PATH, CI): a build from a shell
//! with another PATH reuses the last one. Whether OpenFOAM is installed is
//! asked by the OpenFOAM chain test when it runs (tests/openfoam_reader.rs).

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn commit() -> String {
    let Some(hash) = git(&["rev-parse", "--short", "HEAD"]) else {
        return "unknown".into();
    };
    // --no-optional-locks: a status that rewrites the index would change the
    // index and make the next build rerun this script for nothing.
    let dirty = git(&[
        "--no-optional-locks",
        "status",
        "--porcelain",
        "--untracked-files=no",
    ])
    .is_some_and(|s| !s.is_empty());
    if dirty {
        format!("{hash}-dirty")
    } else {
        hash
    }
}

/// Reruns this script when HEAD moves: a checkout (HEAD), a commit on the
/// current branch (its ref, loose or packed) or a change of what is staged (index).
fn watch_git() {
    let mut paths = vec!["HEAD".to_string(), "index".into(), "packed-refs".into()];
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
        paths.push(r);
    }
    for p in paths {
        if let Some(path) = git(&["rev-parse", "--git-path", &p]) {
            if Path::new(&path).exists() {
                println!("cargo:rerun-if-changed={path}");
            }
        }
    }
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rustc-env=SOOTPATH_GIT_COMMIT={}", commit());
    watch_git();
}
