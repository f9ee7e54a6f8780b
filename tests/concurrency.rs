//! Several writers of one output directory (docs/cluster.md, "What holds
//! when tasks overlap"): two `sootpath run` into the same `--out`, SIGKILL at
//! many points of a `--force` replacement, job-array tasks of one sweep
//! (two of them running the same case) writing into one sweep directory
//! while it is collected.

mod common;
use sootpath::output::run_dir::{publish_run, write_run, Published};
use sootpath::study::sweep::{self, Status, Sweep};
use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

fn baseline() -> String {
    common::repo("cases/paper/baseline.toml")
        .display()
        .to_string()
}

/// `sootpath run` of the baseline into `out` with `particles` particles over
/// `steps` steps of 5 us, on one thread.
fn spawn_run(out: &Path, particles: usize, steps: usize, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_sootpath"))
        .args(["run", &baseline(), "--out", out.to_str().unwrap()])
        .args(["--threads", "1", "--quiet"])
        .args(["--set", &format!("particles.count={particles}")])
        .args(["--set", &format!("run.end_time_s={}", steps as f64 * 5e-6)])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Names in `dir` other than `keep`.
fn others(dir: &Path, keep: &str) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != keep)
        .collect()
}

/// Waits (at most 20 s) until a temporary directory of a writer appears in `dir`.
fn wait_for_temp(dir: &Path) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(20)
        && !others(dir, "run").iter().any(|n| n.ends_with(".tmp"))
    {
        std::thread::yield_now();
    }
}

/// Checks that `dir` is one whole run directory and returns its particle
/// count: its summary.json parses and every per-particle file has the rows
/// of that count (so no file comes from another run).
fn whole_run(dir: &Path) -> usize {
    let text = fs::read_to_string(dir.join("summary.json"))
        .unwrap_or_else(|e| panic!("{}: no summary.json: {e}", dir.display()));
    let s: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{}: summary.json cut: {e}", dir.display()));
    let n = s["particles"]["initial"].as_u64().unwrap() as usize;
    let rows = |f: &str| {
        fs::read_to_string(dir.join(f))
            .unwrap_or_else(|e| panic!("{}/{f}: {e}", dir.display()))
            .lines()
            .count()
            - 1
    };
    assert_eq!(rows("particles.csv"), n, "{}: particles.csv", dir.display());
    let collisions = s["counts"]["collisions"].as_u64().unwrap() as usize;
    assert_eq!(
        rows("events.csv"),
        collisions,
        "{}: events.csv",
        dir.display()
    );
    for f in ["timeseries.csv", "size_distribution.csv", "lineage.csv"] {
        assert!(dir.join(f).is_file(), "{}: no {f}", dir.display());
    }
    n
}

#[test]
fn two_runs_into_one_out_one_wins_and_the_other_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    // Runs of about a second, so the two overlap; told apart by their counts.
    let a = spawn_run(&out, 20000, 40, &[]);
    let b = spawn_run(&out, 20001, 40, &[]);
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let (lost, count) = match (a.status.success(), b.status.success()) {
        (true, false) => (b, 20000),
        (false, true) => (a, 20001),
        _ => panic!(
            "expected one run to succeed and one to be refused: {:?} {}, {:?} {}",
            a.status,
            String::from_utf8_lossy(&a.stderr),
            b.status,
            String::from_utf8_lossy(&b.stderr)
        ),
    };
    let e = String::from_utf8_lossy(&lost.stderr);
    assert_eq!(lost.status.code(), Some(2), "{e}");
    assert!(
        e.contains("is being written by another sootpath process") && e.contains("pid "),
        "{e}"
    );
    assert_eq!(whole_run(&out), count, "the winner's results, whole");
    // Neither the lock file nor a temporary directory is left.
    assert_eq!(others(tmp.path(), "run"), Vec::<String>::new());
}

#[test]
fn a_directory_filled_meanwhile_is_kept_unless_replacing_is_asked_for() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let first = common::run_case(
        &common::case(
            "cases/paper/baseline.toml",
            &["particles.count=300", "run.end_time_s=1e-5"],
        ),
        1,
    );
    let second = common::run_case(
        &common::case(
            "cases/paper/baseline.toml",
            &["particles.count=301", "run.end_time_s=1e-5"],
        ),
        1,
    );
    assert_eq!(
        publish_run(&out, &first, &|_| false).unwrap(),
        Published::Written
    );
    assert_eq!(
        publish_run(&out, &second, &|_| false).unwrap(),
        Published::Kept
    );
    assert_eq!(whole_run(&out), 300);
    let e = write_run(&out, &second, false).unwrap_err();
    assert!(e.contains("exists and is not empty"), "{e}");
    assert_eq!(whole_run(&out), 300);
    assert_eq!(
        publish_run(&out, &second, &|_| true).unwrap(),
        Published::Written
    );
    assert_eq!(whole_run(&out), 301);
    assert_eq!(others(tmp.path(), "run"), Vec::<String>::new());
}

/// A `sootpath run --force` into a directory holding a run is killed
/// (SIGKILL) at many points, most of them while it writes and swaps its
/// results in; a watcher meanwhile checks that the name never lacks a
/// summary.json or a particles.csv. After every kill the directory is one
/// whole run, the old one or the new one.
#[test]
fn sigkill_during_a_force_replacement_leaves_one_whole_run_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    assert!(spawn_run(&out, 15000, 4, &[]).wait().unwrap().success());
    let mut counts: HashSet<usize> = HashSet::from([whole_run(&out)]);

    let stop = AtomicBool::new(false);
    let looks = AtomicUsize::new(0);
    let iterations = 40;
    let mut killed_while_writing = 0;
    std::thread::scope(|s| {
        let watcher = s.spawn(|| {
            while !stop.load(Ordering::Relaxed) {
                for f in ["summary.json", "particles.csv"] {
                    assert!(
                        out.join(f).is_file(),
                        "{f} missing under {} during a replacement",
                        out.display()
                    );
                }
                looks.fetch_add(1, Ordering::Relaxed);
            }
        });
        for k in 0..iterations {
            // Each run has its own particle count, so a mix of two shows.
            let n = 15001 + k;
            let mut child = spawn_run(&out, n, 4, &["--force"]);
            // Every third kill at a time from the start; the others after
            // its temporary directory appears, 0.2 ms to 53 ms later in
            // steps of 25 %: through the writing, swap and clean-up (tens of
            // ms here) on a fast machine as on a slow one.
            if k % 3 == 0 {
                std::thread::sleep(Duration::from_millis(20 * k as u64));
            } else {
                wait_for_temp(tmp.path());
                let j = (k - k / 3 - 1) as i32;
                std::thread::sleep(Duration::from_secs_f64(2e-4 * 1.25f64.powi(j)));
            }
            let _ = child.kill();
            let status = child.wait().unwrap();
            if status.success() {
                counts.insert(n);
            } else if k % 3 != 0 {
                killed_while_writing += 1;
            }
            let now = whole_run(&out);
            assert!(
                counts.contains(&now) || now == n,
                "kill {k}: {} holds a run of {now} particles, neither the old one nor the new one",
                out.display()
            );
            counts.insert(now);
        }
        stop.store(true, Ordering::Relaxed);
        watcher.join().unwrap();
    });
    eprintln!(
        "{iterations} runs, {killed_while_writing} killed after their temporary directory appeared, \
         {} finished; {} looks by the watcher",
        counts.len() - 1,
        looks.load(Ordering::Relaxed)
    );
    assert!(
        killed_while_writing >= iterations / 4,
        "only {killed_while_writing} runs were killed while writing: the test did not test"
    );
    // A last, whole run removes what the killed ones left.
    assert!(spawn_run(&out, 15000, 4, &["--force"])
        .wait()
        .unwrap()
        .success());
    assert_eq!(whole_run(&out), 15000);
    assert_eq!(others(tmp.path(), "run"), Vec::<String>::new());
}

/// Job-array tasks of one sweep at once, each case by two tasks (a
/// requeued task while the first still runs), while another thread collects
/// the directory over and over: every collection reads only whole cases,
/// every task exits 0, and the tables equal those of a plain sweep.
#[test]
fn array_tasks_running_the_same_cases_at_once_leave_whole_cases() {
    let tmp = tempfile::tempdir().unwrap();
    let path = common::write_sweep(
        tmp.path(),
        r#"set = ["particles.count=2000", "run.end_time_s=2e-4", "output.interval_s=1e-4"]
replicates = 2
[vary]
"particles.diameter_m" = [5e-6, 7e-6]
"#,
    );
    let sw = Sweep::load(&path, &[]).unwrap();
    let n = sw.cases.len();
    let plain = tmp.path().join("plain");
    let (_, plain_results, plain_stats) = common::sweep_tables(&sw, &plain);
    let out: PathBuf = tmp.path().join("array");
    let stop = AtomicBool::new(false);
    let collections = AtomicUsize::new(0);
    let outputs = std::thread::scope(|s| {
        let collector = s.spawn(|| {
            while !stop.load(Ordering::Relaxed) {
                if out.join(sweep::MANIFEST).is_file() {
                    let rows = sweep::collect(&sw, &out).unwrap();
                    for r in rows {
                        assert!(
                            matches!(r.status, Status::Ok | Status::Pending),
                            "case {}: {:?}",
                            r.case,
                            r.status
                        );
                        if r.status == Status::Ok {
                            whole_run(&Sweep::run_dir(&out, &sw.cases[r.case]));
                        }
                    }
                    collections.fetch_add(1, Ordering::Relaxed);
                }
            }
        });
        let tasks: Vec<Child> = (0..2 * n)
            .map(|k| {
                Command::new(env!("CARGO_BIN_EXE_sootpath"))
                    .args([
                        "sweep",
                        path.to_str().unwrap(),
                        "--out",
                        out.to_str().unwrap(),
                    ])
                    .args(["--index", &(k % n).to_string(), "--threads", "1"])
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let outputs: Vec<_> = tasks
            .into_iter()
            .map(|t| t.wait_with_output().unwrap())
            .collect();
        stop.store(true, Ordering::Relaxed);
        collector.join().unwrap();
        outputs
    });
    for o in &outputs {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let logs: String = outputs
        .iter()
        .map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
        .collect();
    let wrote = logs.matches(": ok, ").count() - logs.matches("finished first by another").count();
    eprintln!(
        "{} tasks for {n} cases: {wrote} wrote a case, {} found it finished first by another, \
         {} skipped it; {} collections",
        2 * n,
        logs.matches("finished first by another").count(),
        logs.matches("skipped 1 already finished").count(),
        collections.load(Ordering::Relaxed)
    );
    assert_eq!(wrote, n, "every case written exactly once:\n{logs}");
    let rows = sweep::collect(&sw, &out).unwrap();
    sweep::write_tables(&sw, &rows, &out).unwrap();
    let drop_timing = |t: common::Table| -> Vec<Vec<(String, String)>> {
        t.into_iter()
            .map(|row| {
                let mut cells: Vec<(String, String)> = row
                    .into_iter()
                    .filter(|(k, _)| !k.starts_with("wall_time_s"))
                    .collect();
                cells.sort();
                cells
            })
            .collect()
    };
    assert_eq!(
        drop_timing(common::read_csv(&out.join("results.csv"))),
        drop_timing(plain_results)
    );
    assert_eq!(
        drop_timing(common::read_csv(&out.join("stats.csv"))),
        drop_timing(plain_stats)
    );
    let runs = out.join("runs");
    let names: HashSet<String> = sw.cases.iter().map(|c| c.name.clone()).collect();
    for left in others(&runs, "") {
        assert!(names.contains(&left), "left in runs/: {left}");
    }
}
