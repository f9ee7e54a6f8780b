//! Build facts the binary reports about itself:
//! - `SOOTPATH_GIT_COMMIT`: the checkout's short commit, with `-dirty` when
//!   tracked files differ from it, or `unknown` without git (e.g. a source
//!   tarball); `sootpath --version` and every summary.json carry it.
//! - the `openfoam_missing` cfg: set when `simpleFoam` is not on PATH and CI is
//!   not `true`, so that the OpenFOAM chain test is marked ignored (and shows as
//!   such in the `cargo test` summary) instead of passing without running.
//!   Under `CI=true` it is never set: the test then runs and fails loudly when
//!   OpenFOAM is missing.
//! - the `slurm_missing` cfg: the same for the Slurm test and `sbatch`.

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

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH")
        .map(|paths| std::env::split_paths(&paths).any(|d| d.join(program).is_file()))
        .unwrap_or(false)
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rustc-env=SOOTPATH_GIT_COMMIT={}", commit());
    watch_git();

    println!("cargo:rustc-check-cfg=cfg(openfoam_missing)");
    println!("cargo:rustc-check-cfg=cfg(slurm_missing)");
    println!("cargo:rerun-if-env-changed=PATH");
    println!("cargo:rerun-if-env-changed=CI");
    let ci = std::env::var("CI").as_deref() == Ok("true");
    // The Slurm test (tests/slurm.rs) likewise, on Slurm's sbatch.
    let openfoam_missing = !ci && !on_path("simpleFoam");
    let slurm_missing = !ci && !on_path("sbatch");
    if slurm_missing {
        println!("cargo:rustc-cfg=slurm_missing");
    }
    if openfoam_missing {
        println!("cargo:rustc-cfg=openfoam_missing");
    }
    if openfoam_missing || slurm_missing {
        // Installing OpenFOAM or Slurm later (e.g. apt-get) changes a PATH
        // directory without changing PATH: look again then.
        if let Some(paths) = std::env::var_os("PATH") {
            let mut seen = std::collections::HashSet::new();
            for d in std::env::split_paths(&paths).filter(|d| d.is_dir()) {
                if seen.insert(d.clone()) {
                    println!("cargo:rerun-if-changed={}", d.display());
                }
            }
        }
    }
}
