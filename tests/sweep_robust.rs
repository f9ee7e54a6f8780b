//! Sweeps under careless use: seeds, case and figure names, directories that
//! belong to another sweep, changed inputs on resume, `--index` and
//! `--collect` checked before the disk is touched, stale temporary
//! directories, the number of cases at a time, and Ctrl-C keeping what is done.

mod common;
use common::quiet_sweep as quiet;
use sootpath::study::sweep::{self, Status, Sweep};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

fn base() -> String {
    common::repo("cases/paper/baseline.toml")
        .display()
        .to_string()
}

fn write(dir: &Path, file: &str, body: &str) -> PathBuf {
    let path = dir.join(file);
    std::fs::write(&path, format!("base = {:?}\n{body}", base())).unwrap();
    path
}

/// The sweep file `s.toml` in `dir`: SMALL, then `extra`, one case of 300
/// particles; and the sweep it loads.
fn one_case_sweep(dir: &Path, extra: &str) -> (PathBuf, Sweep) {
    let body = format!("{SMALL}\n{extra}[vary]\n\"particles.count\" = [300]\n");
    let path = write(dir, "s.toml", &body);
    let s = Sweep::load(&path, &[]).unwrap();
    (path, s)
}

/// 400 particles, 10 steps.
const SMALL: &str =
    r#"set = ["particles.count=400", "run.end_time_s=5e-5", "output.interval_s=2.5e-5"]"#;

fn sootpath(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sootpath"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn a_varied_seed_is_honoured() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "s.toml", "[vary]\n\"run.seed\" = [5, 6, 7]\n");
    let s = Sweep::load(&path, &[]).unwrap();
    let seeds: Vec<u64> = s.cases.iter().map(|c| c.case.run.seed).collect();
    // The base case's seed (1) is the base point, then each varied value.
    assert_eq!(seeds, [1, 5, 6, 7]);
    let recorded: Vec<u64> = s.cases.iter().map(|c| c.seed).collect();
    assert_eq!(recorded, seeds);

    // Replicates on top of a varied seed would collide with the varied values.
    let path = write(
        dir.path(),
        "s.toml",
        "replicates = 2\n[vary]\n\"run.seed\" = [5, 6]\n",
    );
    let e = Sweep::load(&path, &[]).unwrap_err();
    assert!(e.contains("replicates") && e.contains("run.seed"), "{e}");
    let path = write(
        dir.path(),
        "s.toml",
        "base_seed = 3\n[vary]\n\"run.seed\" = [5, 6]\n",
    );
    let e = Sweep::load(&path, &[]).unwrap_err();
    assert!(e.contains("base_seed"), "{e}");
}

#[test]
fn a_sweep_wide_seed_override_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "s.toml",
        "replicates = 2\n[vary]\n\"particles.count\" = [300]\n",
    );
    let e = Sweep::load(&path, &["run.seed=7".into()]).unwrap_err();
    assert!(
        e.contains("--set `run.seed=7`") && e.contains("base_seed"),
        "{e}"
    );
    let path = write(
        dir.path(),
        "s.toml",
        "replicates = 2\nset = [\"run.seed = 7\"]\n[vary]\n\"particles.count\" = [300]\n",
    );
    let e = Sweep::load(&path, &[]).unwrap_err();
    assert!(e.contains("key `set`") && e.contains("run.seed"), "{e}");
    // The sweep's own rule: replicate r has seed base_seed + r.
    let path = write(
        dir.path(),
        "s.toml",
        "replicates = 2\nbase_seed = 40\n[vary]\n\"particles.count\" = [300]\n",
    );
    let s = Sweep::load(&path, &[]).unwrap();
    let seeds: Vec<u64> = s.cases.iter().map(|c| c.case.run.seed).collect();
    assert_eq!(seeds, [40, 41, 40, 41]);
}

#[test]
fn case_and_figure_names_stay_inside_the_sweep_directory() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "s.toml",
        "[vary]\n\"name\" = [\"../../../../x\", \"/etc/y\", \".hidden\", \"a b\"]\n",
    );
    let s = Sweep::load(&path, &[]).unwrap();
    let out = dir.path().join("out");
    for c in &s.cases {
        assert!(
            !c.name.contains('/') && !c.name.starts_with('.'),
            "{}",
            c.name
        );
        let run = Sweep::run_dir(&out, c);
        assert_eq!(run.parent().unwrap(), out.join("runs"), "{}", c.name);
        assert_eq!(run.file_name().unwrap().to_str().unwrap(), c.name);
    }
    // The values themselves are untouched.
    assert_eq!(s.cases[1].case.name, "../../../../x");
    // Long names are shortened, and stay apart.
    let a = sweep::dir_name(&format!("{}a", "k".repeat(300)));
    let b = sweep::dir_name(&format!("{}b", "k".repeat(300)));
    assert!(a.len() <= 120 && b.len() <= 120 && a != b, "{a} {b}");

    let bad = write(
        dir.path(),
        "s.toml",
        "[vary]\n\"particles.count\" = [300]\n[[figure]]\nname = \"../../escape\"\nkind = \"stokes\"\n",
    );
    let e = Sweep::load(&bad, &[]).unwrap_err();
    assert!(
        e.contains("figure[0].name") && e.contains("plain file name"),
        "{e}"
    );
}

#[test]
fn a_directory_of_another_sweep_or_of_nothing_is_not_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let body = format!("{SMALL}\n[vary]\n\"particles.count\" = [300]\n");
    let path = write(dir.path(), "a.toml", &body);
    let s = Sweep::load(&path, &[]).unwrap();

    // A directory with a results table that no sweep manifest claims.
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("results.csv"), "precious\n").unwrap();
    let e = sweep::run_sweep(&s, &out, &quiet(2)).unwrap_err();
    assert!(e.contains("--force") && e.contains("results.csv"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("results.csv")).unwrap(),
        "precious\n"
    );
    assert!(!out.join("runs").exists());

    // The directory of sweep a refuses sweep b, even for the same cases.
    let own = dir.path().join("own");
    sweep::run_sweep(&s, &own, &quiet(2)).unwrap();
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(own.join(sweep::MANIFEST)).unwrap()).unwrap();
    assert!(manifest["sweep_file"].as_str().unwrap().ends_with("a.toml"));
    let other = write(dir.path(), "b.toml", &body);
    let t = Sweep::load(&other, &[]).unwrap();
    let e = sweep::run_sweep(&t, &own, &quiet(2)).unwrap_err();
    assert!(e.contains("a.toml") && e.contains("--force"), "{e}");
    let e = sweep::check_dir(&t, &own, false, true).unwrap_err();
    assert!(e.contains("a.toml"), "{e}");
    // Taking it over is explicit.
    let mut force = quiet(2);
    force.force = true;
    sweep::run_sweep(&t, &own, &force).unwrap();
    // The owner itself resumes.
    let o = sweep::run_sweep(&t, &own, &quiet(2)).unwrap();
    assert_eq!((o.ran, o.skipped), (0, 2));
}

#[test]
fn the_manifest_records_inputs_and_resume_refuses_changed_cases() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "s.toml",
        &format!("{SMALL}\nreplicates = 2\n[vary]\n\"gas.velocity_m_s\" = [1.0]\n"),
    );
    let set = ["collision.detection=paper".to_string()];
    let s = Sweep::load(&path, &set).unwrap();
    let out = dir.path().join("out");
    let o = sweep::run_sweep_with(&s, &out, &quiet(2), &set).unwrap();
    assert_eq!(o.ran, 4);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(sweep::MANIFEST)).unwrap()).unwrap();
    assert_eq!(m["set"][0], "collision.detection=paper");
    assert_eq!(m["replicates"], 2);
    assert!(m["sweep_text"]
        .as_str()
        .unwrap()
        .contains("gas.velocity_m_s"));
    assert!(m["base_text"].as_str().unwrap().contains("[particles]"));
    assert_eq!(m["case_0_resolved"]["particles"]["count"], 400);
    assert_eq!(m["cases"].as_array().unwrap().len(), 4);
    assert_eq!(
        m["cases"][3]["differs_from_case_0"]["gas.velocity_m_s"],
        1.0
    );
    assert_eq!(m["cases"][1]["differs_from_case_0"]["run.seed"], 2);

    // Other inputs into the same directory: every finished case is refused, by name.
    let changed = ["collision.detection=trajectory".to_string()];
    let s2 = Sweep::load(&path, &changed).unwrap();
    let e = sweep::run_sweep_with(&s2, &out, &quiet(2), &changed).unwrap_err();
    assert!(
        e.contains("4 finished case(s)")
            && e.contains("base_r0")
            && e.contains("collision.detection: \"paper\" -> \"trajectory\"")
            && e.contains("--force"),
        "{e}"
    );
    // Collecting them does not pass them off as results of these inputs.
    let rows = sweep::collect(&s2, &out).unwrap();
    assert!(rows.iter().all(|r| matches!(r.status, Status::Changed(_))));
    assert!(rows.iter().all(|r| r.metrics.iter().all(|v| v.is_nan())));
    // With --force they are rerun.
    let mut force = quiet(2);
    force.force = true;
    let o = sweep::run_sweep_with(&s2, &out, &force, &changed).unwrap();
    assert_eq!((o.ran, o.skipped, o.rerun_changed.len()), (4, 0, 4));
    let rows = sweep::collect(&s2, &out).unwrap();
    assert!(rows.iter().all(|r| r.status == Status::Ok));

    // A changed replicate count adds cases and keeps the finished ones.
    let s3 = Sweep::load_with(&path, &changed, Some(3)).unwrap();
    let o = sweep::run_sweep_with(&s3, &out, &quiet(2), &changed).unwrap();
    assert_eq!((o.ran, o.skipped), (2, 4));
}

#[test]
fn index_and_collect_are_checked_before_the_disk_is_touched() {
    let dir = tempfile::tempdir().unwrap();
    let (path, s) = one_case_sweep(dir.path(), "");
    let out = dir.path().join("out");
    let mut c = quiet(1);
    c.only = Some(5);
    let e = sweep::run_sweep(&s, &out, &c).unwrap_err();
    assert!(e.contains("--index 5") && e.contains("0 to 1"), "{e}");
    assert!(!out.exists());

    let sweep_file = path.to_str().unwrap();
    let missing = dir.path().join("mistyped");
    let missing = missing.to_str().unwrap();
    for args in [
        vec!["sweep", sweep_file, "--out", missing, "--index", "5"],
        vec![
            "sweep", sweep_file, "--out", missing, "--list", "--index", "99",
        ],
        vec!["sweep", sweep_file, "--out", missing, "--collect"],
        vec![
            "sweep",
            sweep_file,
            "--out",
            missing,
            "--collect",
            "--index",
            "1",
        ],
    ] {
        let o = sootpath(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}: {err}");
        assert!(
            err.contains("--index") || err.contains("not a sweep directory"),
            "{args:?}: {err}"
        );
        assert!(!Path::new(missing).exists(), "{args:?}");
    }
    // --list of one valid case.
    let o = sootpath(&[
        "sweep", sweep_file, "--out", missing, "--list", "--index", "1",
    ]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(text.lines().count(), 2, "{text}");
    assert!(text.contains("particles.count=300_r0"), "{text}");
}

/// A pid that no process has now: a child that has been waited for.
fn dead_pid() -> u32 {
    let mut child = Command::new("true").spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    pid
}

#[test]
fn stale_temporary_directories_of_dead_processes_are_removed() {
    if !Path::new("/proc/self").exists() {
        eprintln!("no /proc: liveness of a pid cannot be told here; nothing to check");
        return;
    }
    // A sweep's runs are written by the run-directory writer, which clears
    // temporaries of dead processes of this host from runs/ as it writes.
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = one_case_sweep(dir.path(), "");
    let out = dir.path().join("out");
    let runs = out.join("runs");
    std::fs::create_dir_all(&runs).unwrap();
    let stale = runs.join(common::temp_dir_name(dead_pid(), 0));
    let alive = runs.join(common::temp_dir_name(std::process::id(), 999_999));
    for d in [&stale, &alive] {
        std::fs::create_dir(d).unwrap();
        std::fs::write(d.join("summary.json"), "{}").unwrap();
    }
    // --force: the directory holds only the planted temporaries, no manifest.
    let mut c = quiet(1);
    c.force = true;
    sweep::run_sweep(&s, &out, &c).unwrap();
    assert!(!stale.exists());
    // A live process's temporary (this one's) is left alone.
    assert!(alive.exists());
}

#[test]
fn at_most_the_stated_number_of_jobs_run_at_once() {
    // Each job runs its own rayon pool, as a case does: with nested rayon
    // pools the waiting worker would steal the next job.
    let items: Vec<usize> = (0..8).collect();
    let active = AtomicUsize::new(0);
    let most = AtomicUsize::new(0);
    let done = Mutex::new(Vec::new());
    let job = |&i: &usize| {
        let now = active.fetch_add(1, Ordering::SeqCst) + 1;
        most.fetch_max(now, Ordering::SeqCst);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            use rayon::prelude::*;
            (0..4u64).into_par_iter().for_each(|_| {
                std::thread::sleep(std::time::Duration::from_millis(5));
            });
        });
        active.fetch_sub(1, Ordering::SeqCst);
        done.lock().unwrap().push(i);
    };
    sweep::run_queue(&items, 2, &|| false, &job);
    assert!(
        most.load(Ordering::SeqCst) <= 2,
        "{}",
        most.load(Ordering::SeqCst)
    );
    let mut done = done.into_inner().unwrap();
    done.sort();
    assert_eq!(done, items);

    // The sweep states its split and keeps to it.
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "s.toml",
        &format!("{SMALL}\n[vary]\n\"particles.count\" = [300, 350]\n"),
    );
    let s = Sweep::load(&path, &[]).unwrap();
    let o = sweep::run_sweep(&s, &dir.path().join("out"), &quiet(4)).unwrap();
    assert_eq!((o.ran, o.concurrent, o.threads_per_case), (3, 3, 1));
    let o = sweep::run_sweep(&s, &dir.path().join("out2"), &quiet(7)).unwrap();
    assert_eq!((o.concurrent, o.threads_per_case), (3, 2));
}

#[test]
fn an_interrupted_sweep_keeps_every_finished_case() {
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = one_case_sweep(dir.path(), "replicates = 2\n");
    let out = dir.path().join("out");
    let flag = AtomicBool::new(false);
    // Ctrl-C as the first case finishes.
    let on_case = |r: &sweep::CaseReport| {
        assert!(r.result.is_ok());
        assert!(Sweep::run_dir(&out, r.case).join("summary.json").is_file());
        flag.store(true, Ordering::SeqCst);
    };
    let mut c = quiet(1);
    c.interrupt = Some(&flag);
    c.on_case = Some(&on_case);
    let o = sweep::run_sweep(&s, &out, &c).unwrap();
    assert!(o.interrupted);
    assert_eq!(o.ran, 1);
    let rows = sweep::collect(&s, &out).unwrap();
    let states: Vec<&str> = rows.iter().map(|r| r.status.name()).collect();
    assert_eq!(states, ["ok", "pending", "pending", "pending"]);
    // Resuming runs the rest only.
    let o = sweep::run_sweep(&s, &out, &quiet(2)).unwrap();
    assert_eq!((o.ran, o.skipped), (3, 1));
}

#[test]
fn a_listing_cut_short_by_a_closed_pipe_ends_quietly() {
    use std::io::{BufRead, BufReader};
    let dir = tempfile::tempdir().unwrap();
    let values: Vec<String> = (2..3000).map(|s| s.to_string()).collect();
    let path = write(
        dir.path(),
        "s.toml",
        &format!("[vary]\n\"run.seed\" = [{}]\n", values.join(", ")),
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_sootpath"))
        .args(["sweep", path.to_str().unwrap(), "--out", "unused", "--list"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The reader is gone: like `sootpath sweep ... --list | head -1`.
    let out = child.wait_with_output().unwrap();
    assert!(first.starts_with("index"), "{first}");
    assert!(
        out.status.success(),
        "{:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}
