//! Hostile and careless input: every case below once panicked,
//! hung, lost data or gave a silently wrong answer. Each must now give a
//! clear error naming the input, or work. The property tests at the end
//! mutate case files, events.csv and VTK files at random (a bounded number of
//! cases) and require that nothing panics.

mod common;
use proptest::prelude::*;
use sootpath::input::config::Case;
use sootpath::input::openfoam::{read_turbulence, SampleSpec};
use sootpath::study::story;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_sootpath");

fn sootpath(args: &[&str], cwd: Option<&Path>) -> Output {
    let mut c = Command::new(BIN);
    c.args(args);
    if let Some(d) = cwd {
        c.current_dir(d);
    }
    c.output().unwrap()
}

/// Exit status 2, one `error:` paragraph with every piece of `want`, no panic.
fn assert_refused(o: &Output, want: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "status {:?}: {err}", o.status);
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.starts_with("error: "), "{err}");
    for w in want {
        assert!(err.contains(w), "error lacks {w:?}: {err}");
    }
}

fn baseline() -> String {
    common::repo("cases/paper/baseline.toml")
        .display()
        .to_string()
}

/// A small, fast run's arguments.
const SMALL: &[&str] = &[
    "--set",
    "particles.count=200",
    "--set",
    "run.end_time_s=2e-5",
    "--quiet",
];

fn load(overrides: &[&str]) -> Result<Case, String> {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Case::load(&common::repo("cases/paper/baseline.toml"), &o).map_err(|e| e.to_string())
}

fn resolve_err(overrides: &[&str]) -> String {
    let case = load(overrides).unwrap();
    sootpath::run::resolve(&case)
        .err()
        .expect("must be refused")
        .0
}

fn run_err(overrides: &[&str]) -> String {
    let case = load(overrides).unwrap();
    let control = sootpath::run::RunControl {
        checkpoint: None,
        threads: 1,
        progress: false,
        interrupt: None,
    };
    match sootpath::run::run(&case, &control) {
        Ok(_) => panic!("must be refused"),
        Err(e) => e.0,
    }
}

// ---------- a small finished run directory with agglomerations ----------

/// A finished run written once per test binary: 3000 9-um particles with a
/// strong Hamaker constant, so there are agglomerations and friction contacts.
fn master_run() -> &'static Path {
    static DIR: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &DIR.get_or_init(|| {
        let case = common::case(
            "cases/paper/baseline.toml",
            &[
                "particles.count=3000",
                "particles.diameter_m=9e-6",
                "collision.hamaker_j=1e-18",
                "run.end_time_s=2e-4",
            ],
        );
        let r = common::run_case(&case, 2);
        assert!(r.sim.counts.agglomerations >= 5 && r.sim.counts.friction_collisions >= 2);
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        sootpath::output::run_dir::write_run(&out, &r, false).unwrap();
        (tmp, out)
    })
    .1
}

/// A copy of the master run directory to damage.
fn run_copy() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    fs::create_dir(&dir).unwrap();
    for e in fs::read_dir(master_run()).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            fs::copy(e.path(), dir.join(e.file_name())).unwrap();
        }
    }
    (tmp, dir)
}

fn lines(path: &Path) -> Vec<String> {
    fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

fn write_lines(path: &Path, l: &[String]) {
    fs::write(path, l.join("\n") + "\n").unwrap();
}

/// The data rows of events.csv (header first) and the index of an agglomeration row.
fn events_and_first_merge(dir: &Path) -> (Vec<String>, usize) {
    let l = lines(&dir.join("events.csv"));
    let k = l
        .iter()
        .position(|r| r.contains(",agglomeration,"))
        .unwrap();
    (l, k)
}

fn story_err(dir: &Path) -> String {
    match story::load_run_dir(dir) {
        Ok(_) => panic!("{} must be refused", dir.display()),
        Err(e) => e,
    }
}

fn set_field(row: &str, col: usize, value: &str) -> String {
    let mut f: Vec<&str> = row.split(',').collect();
    f[col] = value;
    f.join(",")
}

// Columns of events.csv.
const ID1: usize = 2;
const ID2: usize = 3;
const SURVIVOR: usize = 10;

#[test]
fn story_on_an_intact_run_is_accepted() {
    let run = story::load_run_dir(master_run()).unwrap();
    story::story(&run, None).unwrap();
}

#[test]
fn story_event_id_beyond_n_is_refused() {
    let (_t, dir) = run_copy();
    let (mut l, k) = events_and_first_merge(&dir);
    l[k] = set_field(&l[k], ID2, "3000");
    write_lines(&dir.join("events.csv"), &l);
    let e = story_err(&dir);
    assert!(
        e.contains("events.csv") && e.contains("id 3000 does not exist"),
        "{e}"
    );
}

#[test]
fn story_agglomeration_without_survivor_is_refused() {
    let (_t, dir) = run_copy();
    let (mut l, k) = events_and_first_merge(&dir);
    l[k] = set_field(&l[k], SURVIVOR, "");
    write_lines(&dir.join("events.csv"), &l);
    let e = story_err(&dir);
    assert!(e.contains("without a survivor_id"), "{e}");
}

#[test]
fn story_survivor_outside_the_pair_is_refused() {
    let (_t, dir) = run_copy();
    let (mut l, k) = events_and_first_merge(&dir);
    l[k] = set_field(&l[k], SURVIVOR, "2999");
    write_lines(&dir.join("events.csv"), &l);
    assert!(story_err(&dir).contains("neither of them"));
}

#[test]
fn story_cut_particles_csv_is_refused() {
    let (_t, dir) = run_copy();
    let l = lines(&dir.join("particles.csv"));
    write_lines(&dir.join("particles.csv"), &l[..l.len() / 2]);
    let e = story_err(&dir);
    assert!(e.contains("particles.csv") && e.contains("3000"), "{e}");
    // Cut in the middle of a row.
    let text = fs::read_to_string(master_run().join("particles.csv")).unwrap();
    fs::write(dir.join("particles.csv"), &text[..text.len() - 7]).unwrap();
    let e = story_err(&dir);
    assert!(e.contains("particles.csv"), "{e}");
}

/// A absorbs B, then B absorbs A: building the lineage looped forever.
#[test]
fn story_mutual_absorption_is_refused_without_hanging() {
    let (_t, dir) = run_copy();
    let (mut l, k) = events_and_first_merge(&dir);
    let f: Vec<&str> = l[k].split(',').collect();
    let (a, b, s) = (f[ID1], f[ID2], f[SURVIVOR]);
    let absorbed = if s == a { b } else { a };
    let reverse = set_field(&l[k], SURVIVOR, absorbed);
    l.insert(k + 1, reverse);
    write_lines(&dir.join("events.csv"), &l);
    let e = story_err(&dir);
    assert!(e.contains("after it was absorbed"), "{e}");
}

#[test]
fn story_merge_row_twice_is_refused() {
    let (_t, dir) = run_copy();
    let (mut l, k) = events_and_first_merge(&dir);
    let row = l[k].clone();
    l.insert(k + 1, row);
    write_lines(&dir.join("events.csv"), &l);
    assert!(story_err(&dir).contains("after it was absorbed"));
}

#[test]
fn story_empty_events_csv_is_refused() {
    let (_t, dir) = run_copy();
    fs::write(dir.join("events.csv"), "").unwrap();
    let e = story_err(&dir);
    assert!(e.contains("0 rows for `counts.collisions`"), "{e}");
}

#[test]
fn story_header_only_events_csv_is_refused() {
    let (_t, dir) = run_copy();
    let l = lines(&dir.join("events.csv"));
    write_lines(&dir.join("events.csv"), &l[..1]);
    let e = story_err(&dir);
    assert!(e.contains("counts.collisions"), "{e}");
}

#[test]
fn story_cut_events_csv_is_refused() {
    let (_t, dir) = run_copy();
    let l = lines(&dir.join("events.csv"));
    write_lines(&dir.join("events.csv"), &l[..l.len() - 3]);
    assert!(story_err(&dir).contains("counts."));
    let text = fs::read_to_string(master_run().join("events.csv")).unwrap();
    fs::write(dir.join("events.csv"), &text[..text.len() - 30]).unwrap();
    assert!(story_err(&dir).contains("events.csv"));
}

#[test]
fn story_shuffled_events_csv_is_refused() {
    let (_t, dir) = run_copy();
    let mut l = lines(&dir.join("events.csv"));
    l[1..].reverse();
    write_lines(&dir.join("events.csv"), &l);
    let e = story_err(&dir);
    assert!(e.contains("events.csv") && e.contains("line"), "{e}");
}

#[test]
fn story_particles_csv_of_another_run_is_refused() {
    let (_t, dir) = run_copy();
    let mut l = lines(&dir.join("particles.csv"));
    // Mark an absorbed particle untouched.
    let k = l.iter().position(|r| r.contains(",absorbed,")).unwrap();
    l[k] = l[k].replace(",absorbed,", ",untouched,");
    write_lines(&dir.join("particles.csv"), &l);
    let e = story_err(&dir);
    assert!(e.contains("not from the same run"), "{e}");
}

/// A re-run that does not reproduce the record is refused and writes no file
/// (the story CSVs were written before the check).
#[test]
fn story_writes_nothing_when_the_rerun_differs() {
    let (_t, dir) = run_copy();
    let path = dir.join("summary.json");
    let mut s: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
    s["case"]["run"]["seed"] = serde_json::json!(99);
    fs::write(&path, serde_json::to_string(&s).unwrap()).unwrap();
    let before: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let o = sootpath(&["story", dir.to_str().unwrap(), "--threads", "2"], None);
    assert_refused(&o, &["does not reproduce the recorded run"]);
    let after: Vec<_> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(before.len(), after.len(), "files were written: {after:?}");
}

/// `sootpath story DIR | head -1`: the reader goes away; no panic, success.
#[test]
fn story_into_a_closed_pipe_ends_quietly_with_success() {
    let mut child = Command::new(BIN)
        .args(["story", master_run().to_str().unwrap(), "--no-trajectories"])
        .args(["--out", &format!("{}/../pipe", master_run().display())])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "{err}");
}

/// `sootpath sweep FILE --list | head -3`: the same for the case listing.
#[test]
fn sweep_list_into_a_closed_pipe_ends_quietly_with_success() {
    let tmp = tempfile::tempdir().unwrap();
    let mut child = Command::new(BIN)
        .args([
            "sweep",
            common::repo("cases/paper/paper.toml").to_str().unwrap(),
        ])
        .args(["--out", tmp.path().join("s").to_str().unwrap(), "--list"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "{err}");
}

// ---------- VTK files ----------

fn openfoam(path: &str) -> PathBuf {
    common::repo("tests/data/openfoam/pipe_v2_T293.15").join(path)
}

const LEGACY_ASCII: &str = "legacy-ascii/pipe_v2_T293.15_357.vtk";
const LEGACY_BINARY: &str = "legacy-binary/pipe_v2_T293.15_357.vtk";
const VTU: &str = "VTK/pipe_v2_T293.15_357/internal.vtu";

/// Writes `bytes` as `name` in a temporary directory and reads it.
fn read_mutated(name: &str, bytes: &[u8]) -> Result<(), String> {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join(name);
    fs::write(&p, bytes).unwrap();
    read_turbulence(&p, &SampleSpec::Radial { r_over_r: 0.5 })
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn replace_once(bytes: &[u8], from: &str, to: &str) -> Vec<u8> {
    let at = bytes
        .windows(from.len())
        .position(|w| w == from.as_bytes())
        .unwrap_or_else(|| panic!("{from} not in the file"));
    [&bytes[..at], to.as_bytes(), &bytes[at + from.len()..]].concat()
}

#[test]
fn legacy_vtk_with_a_wrong_cells_count_is_refused() {
    for file in [LEGACY_ASCII, LEGACY_BINARY] {
        let bytes = fs::read(openfoam(file)).unwrap();
        read_mutated("x.vtk", &bytes).unwrap();
        for wrong in [
            "CELLS 23 194",
            "CELLS 21 194",
            "CELLS 22 190",
            "CELLS 22 200",
            "CELLS 4000000000 194",
            "CELLS 22 4000000000",
        ] {
            let e = read_mutated("x.vtk", &replace_once(&bytes, "CELLS 22 194", wrong))
                .expect_err(wrong);
            assert!(
                e.contains("x.vtk") && e.contains("CELL"),
                "{file}, {wrong}: {e}"
            );
            assert!(
                !e.contains("failed on it"),
                "{file}, {wrong}: caught only as a panic: {e}"
            );
        }
    }
}

#[test]
fn truncated_legacy_vtk_says_it_is_cut_short() {
    for file in [LEGACY_ASCII, LEGACY_BINARY] {
        let bytes = fs::read(openfoam(file)).unwrap();
        for cut in [bytes.len() / 5, bytes.len() / 2, bytes.len() - 40] {
            let e = read_mutated("x.vtk", &bytes[..cut]).expect_err("cut");
            assert!(e.contains("x.vtk"), "{e}");
            assert!(
                e.contains("cut short") || e.contains("file ends") || e.contains("only"),
                "{file} cut at {cut}: {e}"
            );
            assert!(!e.contains("Complete") && !e.contains("Digit"), "{e}");
        }
    }
}

#[test]
fn vtu_that_claims_zlib_compression_is_refused() {
    let bytes = fs::read(openfoam(VTU)).unwrap();
    let claimed = replace_once(
        &bytes,
        "<VTKFile type='UnstructuredGrid'",
        "<VTKFile type='UnstructuredGrid' compressor='vtkZLibDataCompressor'",
    );
    let e = read_mutated("internal.vtu", &claimed).unwrap_err();
    assert!(
        e.contains("internal.vtu") && e.contains("vtkZLibDataCompressor"),
        "{e}"
    );
}

// ---------- case files and --set ----------

#[test]
fn huge_particle_counts_are_refused_up_front() {
    // i64::MAX particles: a capacity overflow before.
    let e = load(&["particles.count=9223372036854775807"]).unwrap_err();
    assert!(e.contains("particles.count"), "{e}");
    // 2e9 tiny particles in a large box: an 8 GB (or larger) allocation before.
    let e = run_err(&[
        "particles.count=2000000000",
        "particles.diameter_m=1e-8",
        "domain.edge_m=1",
    ]);
    assert!(e.contains("particles.count") && e.contains("memory"), "{e}");
}

#[test]
fn tiny_size_bins_are_refused_up_front() {
    let e = load(&["output.size_bin_width_m=1e-16"]).unwrap_err();
    assert!(
        e.contains("output.size_bin_width_m") && e.contains("bins"),
        "{e}"
    );
}

#[test]
fn absurd_step_counts_are_refused() {
    for o in [
        ["run.dt_s=1e-15", "run.end_time_s=1e-4"],
        ["run.dt_s=1e-300", "run.end_time_s=1"],
        ["run.dt_s=5e-6", "run.end_time_s=1e6"],
    ] {
        let e = load(&o).unwrap_err();
        assert!(e.contains("run.dt_s"), "{o:?}: {e}");
    }
}

#[test]
fn zero_gas_velocity_with_the_analytic_source_is_refused() {
    let e = resolve_err(&["gas.velocity_m_s=0"]);
    assert!(
        e.contains("gas.velocity_m_s") && e.contains("no turbulence"),
        "{e}"
    );
}

#[test]
fn end_time_off_the_step_grid_is_warned_with_the_step_it_ends_on() {
    let case = load(&[
        "run.dt_s=3e-4",
        "run.end_time_s=5e-4",
        "particles.count=200",
    ])
    .unwrap();
    let r = sootpath::run::resolve(&case).unwrap();
    let w = r.warnings.join("\n");
    assert!(
        w.contains("run.end_time_s") && w.contains("step 2") && w.contains("6e-4"),
        "{w}"
    );
    let case = load(&[]).unwrap();
    let r = sootpath::run::resolve(&case).unwrap();
    assert!(!r.warnings.iter().any(|w| w.contains("whole number")));
}

#[test]
fn keys_that_do_not_apply_are_refused() {
    let e = load(&["collision.stochastic_cells_per_edge=8"]).unwrap_err();
    assert!(
        e.contains("collision.stochastic_cells_per_edge") && e.contains("stochastic"),
        "{e}"
    );
    let e = load(&["turbulence.r_over_r=0.5"]).unwrap_err();
    assert!(
        e.contains("turbulence.r_over_r") && e.contains("openfoam"),
        "{e}"
    );
    let e = load(&["turbulence.sample=average"]).unwrap_err();
    assert!(e.contains("turbulence.sample"), "{e}");
    load(&[
        "collision.detection=stochastic",
        "collision.stochastic_cells_per_edge=8",
    ])
    .unwrap();
}

#[test]
fn out_of_range_diameter_and_pressure_are_refused() {
    for (o, key) in [
        ("particles.diameter_m=1e-300", "particles.diameter_m"),
        ("gas.pressure_pa=1e300", "gas.pressure_pa"),
        ("gas.temperature_k=1e-300", "gas.temperature_k"),
        ("particles.density_kg_m3=1e300", "particles.density_kg_m3"),
    ] {
        let e = load(&[o]).unwrap_err();
        assert!(e.contains(key), "{o}: {e}");
    }
}

#[test]
fn set_values_that_are_not_toml_are_refused_unless_bare_words() {
    for bad in [
        "particles.diameter_m=5e-6x",
        "particles.count=[1,",
        "run.seed=-x",
        "name=",
    ] {
        let e = load(&[bad]).unwrap_err();
        assert!(
            e.contains("not valid TOML") && e.contains("quote"),
            "{bad}: {e}"
        );
    }
    let c = load(&["collision.detection=paper", "name=my-case.v2"]).unwrap();
    assert_eq!(c.name, "my-case.v2");
}

#[test]
fn seeds_above_i64_max_are_accepted() {
    let c = load(&["run.seed=18446744073709551615"]).unwrap();
    assert_eq!(c.run.seed, u64::MAX);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let mut args = vec![
        "run",
        baseline_static(),
        "--out",
        out.to_str().unwrap(),
        "--seed",
        "18446744073709551615",
    ];
    args.extend_from_slice(SMALL);
    let o = sootpath(&args, None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["run"]["seed"].as_u64(), Some(u64::MAX));
    // and a run directory with such a seed reads back
    story::load_run_dir(&out).unwrap();
    // In a case file, as a string of digits.
    let case = fs::read_to_string(baseline())
        .unwrap()
        .replace("seed = 1", "seed = \"18446744073709551615\"");
    let c = Case::from_toml_str(&case, "x.toml", &[]).unwrap();
    assert_eq!(c.run.seed, u64::MAX);
    assert!(load(&["run.seed=-1"]).unwrap_err().contains("run.seed"));
}

#[test]
fn negative_threads_give_a_clear_error() {
    let o = sootpath(
        &[
            "run",
            baseline_static(),
            "--out",
            "/tmp/never",
            "--threads",
            "-1",
        ],
        None,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err.contains("--threads") && err.contains("at least 1"),
        "{err}"
    );
    assert!(!err.contains("unexpected argument"), "{err}");
}

#[test]
fn relative_turbulence_file_is_relative_to_the_case_file() {
    let tmp = tempfile::tempdir().unwrap();
    let sub = tmp.path().join("cases");
    let data = sub.join("pipe_v2_T293.15_357");
    fs::create_dir_all(&data).unwrap();
    fs::copy(
        openfoam("VTK/pipe_v2_T293.15_357.vtm"),
        sub.join("pipe.vtm"),
    )
    .unwrap();
    fs::copy(openfoam(VTU), data.join("internal.vtu")).unwrap();
    let text = fs::read_to_string(baseline()).unwrap().replace(
        "source = \"analytic\"",
        "source = \"openfoam\"\nfile = \"pipe.vtm\"",
    );
    let case = sub.join("case.toml");
    fs::write(&case, text).unwrap();
    // Run from elsewhere: the package root, not the case's directory.
    let c = Case::load(&case, &[]).unwrap();
    assert!(c.turbulence.file.as_ref().unwrap().is_absolute());
    sootpath::run::resolve(&c).unwrap();
    let o = sootpath(
        &["turbulence", case.to_str().unwrap()],
        Some(&common::repo("src")),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

// ---------- output directories ----------

#[test]
fn out_dot_and_dotdot_with_force_are_refused_and_lose_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let keep = tmp.path().join("keep.txt");
    fs::write(&keep, "mine").unwrap();
    fs::create_dir_all(tmp.path().join("a/b")).unwrap();
    for out in [".", "a/b/..", "a/.."] {
        let mut args = vec!["run", baseline_static(), "--out", out, "--force"];
        args.extend_from_slice(SMALL);
        let o = sootpath(&args, Some(tmp.path()));
        assert_refused(&o, &["names no directory of its own"]);
        assert_eq!(fs::read_to_string(&keep).unwrap(), "mine");
        assert!(tmp.path().join("a/b").is_dir());
    }
    // The working directory under another name is refused too.
    let here = tmp.path().join("a");
    let mut args = vec![
        "run",
        baseline_static(),
        "--out",
        here.to_str().unwrap(),
        "--force",
    ];
    args.extend_from_slice(SMALL);
    let o = sootpath(&args, Some(&here));
    assert_refused(&o, &["working directory"]);
}

fn baseline_static() -> &'static str {
    static B: OnceLock<String> = OnceLock::new();
    B.get_or_init(baseline)
}

#[test]
fn unwritable_out_is_refused_before_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("plain-file");
    fs::write(&file, "x").unwrap();
    let out = file.join("sub/run");
    // A case that would take long: refused before it runs, not after.
    let o = sootpath(
        &[
            "run",
            baseline_static(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--set",
            "run.end_time_s=1",
        ],
        None,
    );
    assert_refused(&o, &["cannot write the output directory", "plain-file"]);
}

#[test]
fn a_250_character_out_name_works() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r".repeat(250));
    let mut args = vec!["run", baseline_static(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(SMALL);
    let o = sootpath(&args, None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("summary.json").is_file());
}

#[test]
fn force_replaces_whole_and_stale_temp_dirs_are_removed() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("old-file.txt"), "old").unwrap();
    // A temporary directory of a process that has died (killed mid-write).
    let dead = Command::new("true").spawn().unwrap();
    let pid = dead.id();
    let mut dead = dead;
    dead.wait().unwrap();
    let stale = tmp.path().join(common::temp_dir_name(pid, 0));
    fs::create_dir(&stale).unwrap();
    fs::write(stale.join("summary.json"), "{}").unwrap();
    let mut args = vec![
        "run",
        baseline_static(),
        "--out",
        out.to_str().unwrap(),
        "--force",
    ];
    args.extend_from_slice(SMALL);
    let o = sootpath(&args, None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("old-file.txt").exists());
    assert!(out.join("summary.json").is_file());
    let left: Vec<String> = fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        left,
        vec!["run".to_string()],
        "temporary directories left: {left:?}"
    );
}

// ---------- bounded property tests: no panic on mutated input ----------

/// One edit of a file's bytes.
#[derive(Debug, Clone)]
enum Edit {
    /// Replace the byte at (position mod length).
    Byte(usize, u8),
    /// Cut the file at (position mod length).
    Cut(usize),
    /// Delete (len mod 64) bytes from (position mod length).
    Delete(usize, usize),
    /// Replace the n-th number (mod their count) with this text.
    Number(usize, String),
    /// Duplicate the line at (position mod lines).
    DupLine(usize),
    /// Swap two lines.
    SwapLines(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    let number = prop_oneof![
        any::<u32>().prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:e}")),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("1e308".to_string()),
        Just("".to_string()),
    ];
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(p, b)| Edit::Byte(p, b)),
        any::<usize>().prop_map(Edit::Cut),
        (any::<usize>(), any::<usize>()).prop_map(|(p, n)| Edit::Delete(p, n)),
        (any::<usize>(), number).prop_map(|(k, v)| Edit::Number(k, v)),
        any::<usize>().prop_map(Edit::DupLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
    ]
}

fn apply(bytes: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    for e in edits {
        if b.is_empty() {
            break;
        }
        let n = b.len();
        match e {
            Edit::Byte(p, v) => b[p % n] = *v,
            Edit::Cut(p) => b.truncate(p % n),
            Edit::Delete(p, len) => {
                let at = p % n;
                let end = (at + len % 64).min(n);
                b.drain(at..end);
            }
            Edit::Number(k, v) => {
                let mut spans = Vec::new();
                let mut i = 0;
                while i < n {
                    if b[i].is_ascii_digit() {
                        let s = i;
                        while i < n && (b[i].is_ascii_digit() || b".eE-+".contains(&b[i])) {
                            i += 1;
                        }
                        spans.push((s, i));
                    } else {
                        i += 1;
                    }
                }
                if let Some(&(s, t)) = spans.get(k % spans.len().max(1)) {
                    b.splice(s..t, v.bytes());
                }
            }
            Edit::DupLine(p) | Edit::SwapLines(p, _) => {
                let mut lines: Vec<Vec<u8>> =
                    b.split(|&c| c == b'\n').map(<[u8]>::to_vec).collect();
                let m = lines.len();
                match e {
                    Edit::DupLine(_) => {
                        let l = lines[p % m].clone();
                        lines.insert(p % m, l);
                    }
                    Edit::SwapLines(_, q) => lines.swap(p % m, q % m),
                    _ => unreachable!(),
                }
                b = lines.join(&b'\n');
            }
        }
    }
    b
}

/// A fixed seed: CI runs the same bounded set of mutations every time (change
/// it here to explore others; runs of 4000-6000 cases were clean).
fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5007_9a7f),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    /// Case files: parse, validate and resolve (the analytic source: no file
    /// reads) never panic, whatever the edits.
    #[test]
    fn mutated_case_files_never_panic(edits in prop::collection::vec(edit(), 1..4)) {
        let text = fs::read(baseline()).unwrap();
        let text = String::from_utf8_lossy(&apply(&text, &edits)).into_owned();
        if let Ok(case) = Case::from_toml_str(&text, "mutated.toml", &[]) {
            let _ = sootpath::run::resolve(&case);
            let _ = case.steps();
            let _ = case.output_every();
            let _ = case.vtk_every();
        }
    }

    /// events.csv and particles.csv of a finished run: the checks refuse or
    /// accept, and the story of an accepted directory is told, without panic.
    #[test]
    fn mutated_run_directories_never_panic(
        events in prop::collection::vec(edit(), 0..3),
        particles in prop::collection::vec(edit(), 0..2),
    ) {
        let (_t, dir) = run_copy();
        for (name, e) in [("events.csv", &events), ("particles.csv", &particles)] {
            let b = fs::read(dir.join(name)).unwrap();
            fs::write(dir.join(name), apply(&b, e)).unwrap();
        }
        if let Ok(run) = story::load_run_dir(&dir) {
            if let Ok(s) = story::story(&run, None) {
                let _ = s.text();
            }
            let _ = story::story(&run, Some(7));
        }
    }

    /// Legacy (ascii and binary) and XML VTK exports: read_turbulence returns
    /// a value or an error, never a panic.
    #[test]
    fn mutated_vtk_files_never_panic(
        which in 0usize..3,
        edits in prop::collection::vec(edit(), 1..4),
    ) {
        let (file, name) = [(LEGACY_ASCII, "m.vtk"), (LEGACY_BINARY, "m.vtk"), (VTU, "m.vtu")][which];
        let bytes = apply(&fs::read(openfoam(file)).unwrap(), &edits);
        let result = std::panic::catch_unwind(|| read_mutated(name, &bytes));
        prop_assert!(result.is_ok(), "panicked on {file} with {edits:?}");
    }
}

#[test]
fn a_gas_temperature_that_looks_like_celsius_is_warned_about() {
    let warned = |t: &str| {
        let c = load(&[&format!("gas.temperature_k={t}")]).unwrap();
        sootpath::run::resolve(&c).unwrap().warnings
    };
    let w = warned("20");
    assert!(
        w.iter()
            .any(|w| w.contains("gas.temperature_k = 20 K") && w.contains("give 293.15 K")),
        "{w:?}"
    );
    assert!(!warned("293.15").iter().any(|w| w.contains("Celsius")));
}
