//! The Python package (python/, docs/python.md): installed into a fresh
//! virtual environment with the one command the guide gives, then the guide's
//! worked example and the tests in python/tests run there against the
//! `sootpath` binary of this build. Runs under CI=true (and fails there if
//! Python or its venv module is missing) and wherever `python3 -m venv`
//! works; elsewhere it says that it did not run.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `cmd`, failing the test with its output if it fails; returns stdout.
fn check(cmd: &mut Command, what: &str) -> String {
    let started = Instant::now();
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    eprintln!("{what}: {:.1} s", started.elapsed().as_secs_f64());
    stdout
}

/// The python blocks of docs/python.md, joined.
fn guide_example() -> String {
    let text = std::fs::read_to_string(repo().join("docs/python.md")).unwrap();
    let mut code = String::new();
    let mut inside = false;
    for line in text.lines() {
        match (inside, line.trim_end()) {
            (false, "```python") => inside = true,
            (true, "```") => inside = false,
            (true, l) => {
                code.push_str(l);
                code.push('\n');
            }
            _ => {}
        }
    }
    assert!(
        code.contains("sootpath.sweep("),
        "docs/python.md has no worked example"
    );
    code
}

/// A command in the venv, with cargo's variables for this test taken away
/// so that the package's own cargo build sees none of them.
fn venv_command(venv: &Path, program: &str) -> Command {
    let mut cmd = Command::new(venv.join("bin").join(program));
    for (k, _) in std::env::vars_os() {
        let k = k.to_string_lossy().into_owned();
        if k.starts_with("CARGO_") && k != "CARGO_HOME" {
            cmd.env_remove(&k);
        }
    }
    cmd.env("VIRTUAL_ENV", venv);
    cmd
}

#[test]
fn python_package_installs_and_passes_its_tests() {
    let ci = std::env::var("CI").is_ok_and(|v| v == "true");
    // Beside the build's own outputs, which are never committed.
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or(repo().join("target"), PathBuf::from);
    let work = target.join("python-package");
    let venv = work.join("venv");
    let _ = std::fs::remove_dir_all(&venv);
    std::fs::create_dir_all(&work).unwrap();
    let made = Command::new("python3")
        .args(["-m", "venv"])
        .arg(&venv)
        .output();
    match made {
        Ok(o) if o.status.success() => {}
        failed => {
            let why = match failed {
                Ok(o) => String::from_utf8_lossy(&o.stderr).into_owned(),
                Err(e) => e.to_string(),
            };
            assert!(
                !ci,
                "CI=true, but `python3 -m venv` fails (.ci/run installs python3-venv): {why}"
            );
            eprintln!(
                "SKIPPED python_package_installs_and_passes_its_tests: `python3 -m venv` fails ({}); \
                 install python3 and python3-venv to test the Python package",
                why.trim()
            );
            return;
        }
    }
    // The guide's install command, run from the repository's root. The
    // build's own folder is kept between runs under target/; opt-level 1
    // halves its compile time, and changes no result (Rust does not reorder
    // floating-point operations at any opt-level), which the tests check
    // against the CLI's files.
    check(
        venv_command(&venv, "pip")
            .args(["install", "--quiet", "./python"])
            .current_dir(repo())
            .env("CARGO_TARGET_DIR", work.join("cargo"))
            .env("CARGO_PROFILE_RELEASE_OPT_LEVEL", "1")
            .env("CARGO_PROFILE_RELEASE_DEBUG", "0"),
        "pip install ./python",
    );
    check(
        venv_command(&venv, "pip").args([
            "install",
            "--quiet",
            "pytest",
            "pandas",
            "matplotlib",
            "tomli; python_version < '3.11'",
        ]),
        "pip install pytest pandas matplotlib",
    );

    // The worked example, where it reads cases/paper/ as from the root.
    let example_dir = work.join("example");
    let _ = std::fs::remove_dir_all(&example_dir);
    std::fs::create_dir_all(&example_dir).unwrap();
    std::os::unix::fs::symlink(repo().join("cases"), example_dir.join("cases")).unwrap();
    std::fs::write(example_dir.join("example.py"), guide_example()).unwrap();
    let printed = check(
        venv_command(&venv, "python")
            .arg("example.py")
            .current_dir(&example_dir)
            .env("MPLBACKEND", "Agg"),
        "docs/python.md example",
    );
    assert!(printed.contains("collisions, f_c = "), "{printed}");
    for figure in ["size_distribution.png", "f_c.png"] {
        let size = std::fs::metadata(example_dir.join(figure)).map_or(0, |m| m.len());
        assert!(size > 1000, "the example wrote no {figure}");
    }
    assert!(example_dir.join("out/python-sweep/stats.csv").is_file());

    // The Python tests; every one must run (none skipped).
    let report = check(
        venv_command(&venv, "python")
            .args(["-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider"])
            .arg(repo().join("python/tests"))
            .current_dir(&work)
            .env("SOOTPATH_BIN", env!("CARGO_BIN_EXE_sootpath")),
        "pytest python/tests",
    );
    eprintln!("{report}");
    let last = report.lines().last().unwrap_or("");
    assert!(
        last.contains(" passed") && !last.contains("skipped") && !last.contains("failed"),
        "pytest: {last}"
    );
}
