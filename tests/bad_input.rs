//! Every file in tests/bad_cases states, in `# expect:` lines, the pieces its
//! error message must contain. The run must fail with exit status 2, a
//! one-paragraph message naming the key and the problem, no panic, and no
//! output directory left behind.

use std::path::Path;
use std::process::Command;

#[test]
fn bad_cases_give_clear_errors() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_cases");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(
        files.len() >= 15,
        "expected the bad-case set, found {}",
        files.len()
    );
    let tmp = tempfile::tempdir().unwrap();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        let expects: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("# expect: "))
            .collect();
        assert!(
            !expects.is_empty(),
            "{} states no expectation",
            file.display()
        );
        let out = tmp.path().join(file.file_stem().unwrap());
        let o = Command::new(env!("CARGO_BIN_EXE_sootpath"))
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .arg("--quiet")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}: status {:?}, stderr {stderr}",
            file.display(),
            o.status
        );
        assert!(
            !stderr.contains("panicked"),
            "{}: panicked: {stderr}",
            file.display()
        );
        assert!(
            stderr.starts_with("error: "),
            "{}: {stderr}",
            file.display()
        );
        assert_eq!(
            stderr.trim_end().lines().count(),
            1,
            "{}: not one paragraph: {stderr}",
            file.display()
        );
        for e in expects {
            assert!(
                stderr.contains(e),
                "{}: error lacks {e:?}: {stderr}",
                file.display()
            );
        }
        assert!(
            stderr.contains(file.file_name().unwrap().to_str().unwrap()),
            "{}: file not named: {stderr}",
            file.display()
        );
        assert!(
            !out.exists(),
            "{}: left an output directory",
            file.display()
        );
    }
}

/// A tiny baseline run into `out`, with or without --force.
fn tiny_run(out: &Path, force: bool) -> std::process::Output {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/paper/baseline.toml");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_sootpath"));
    cmd.arg("run")
        .arg(case)
        .arg("--quiet")
        .arg("--out")
        .arg(out);
    cmd.args([
        "--set",
        "particles.count=100",
        "--set",
        "run.end_time_s=1e-5",
    ]);
    if force {
        cmd.arg("--force");
    }
    cmd.output().unwrap()
}

#[test]
fn non_empty_output_directory_is_refused_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("keep.txt"), "mine").unwrap();
    let o = tiny_run(tmp.path(), false);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert!(tmp.path().join("keep.txt").exists());
    let o = tiny_run(tmp.path(), true);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(tmp.path().join("summary.json").exists() && !tmp.path().join("keep.txt").exists());
}
