//! What a reader of a run's output is told (docs/model.md section 7): the
//! final line under `--quiet`, the `langevin` reminder, ghost contacts in
//! `events.csv`, the frame of the written velocities, the particle velocity
//! variance of `timeseries.csv`, and the guide's example sweep, run as printed.

mod common;

use common::{case, read_csv, run_case, written};
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_sootpath");
const BASELINE: &str = "cases/paper/baseline.toml";

fn sootpath(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn stderr_lines(o: &Output) -> Vec<String> {
    String::from_utf8_lossy(&o.stderr)
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn run_quiet_prints_the_final_line_with_the_langevin_reminder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let base = common::repo(BASELINE).display().to_string();
    let o = sootpath(&[
        "run",
        &base,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "particles.count=2000",
        "--set",
        "run.end_time_s=2e-5",
        "--quiet",
    ]);
    let lines = stderr_lines(&o);
    assert!(o.status.success(), "{lines:?}");
    // Only warnings and the final line; no info notes, no progress.
    let last = lines.last().expect("a final line");
    assert!(
        lines[..lines.len() - 1]
            .iter()
            .all(|l| l.starts_with("warning: ")),
        "{lines:?}"
    );
    assert!(
        last.starts_with("4 steps, ") && last.contains(&format!("results in {}", out.display())),
        "{last}"
    );
    // The reminder's ratio is summary.json's theory ratio, to two figures.
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let ratio = s["theory"]["kinetic_collisions"].as_f64().unwrap()
        / s["theory"]["saffman_turner_collisions"].as_f64().unwrap();
    let shown = sootpath::output::rates::significant(ratio, 2);
    assert!(ratio > 100.0, "{ratio}");
    assert!(
        last.contains(&format!(
            "langevin motion: rates of kinetic theory, {shown} x Saffman-Turner"
        )),
        "{last}"
    );
    let note = s["motion"]["note"].as_str().unwrap();
    assert!(
        note.contains("kinetic theory") && note.contains(&format!("{shown} times")),
        "{note}"
    );
    // Other models carry no such note.
    let c = case(
        BASELINE,
        &[
            "motion.model=\"ballistic\"",
            "motion.velocity_std_m_s=0.1",
            "particles.count=200",
            "run.end_time_s=1e-5",
        ],
    );
    let s = sootpath::output::run_dir::summary(&run_case(&c, 1));
    assert!(s["motion"]["note"].is_null(), "{}", s["motion"]);
}

/// The first ```toml block of docs/guide.md's "Parameter sweeps", with its
/// base case named by absolute path.
fn guide_example_sweep() -> String {
    let guide = std::fs::read_to_string(common::repo("docs/guide.md")).unwrap();
    let from = guide.find("## Parameter sweeps").unwrap();
    let start = from + guide[from..].find("```toml\n").unwrap() + "```toml\n".len();
    let end = start + guide[start..].find("```").unwrap();
    let text = &guide[start..end];
    let base = common::repo(BASELINE).display().to_string();
    assert!(text.contains("base = \"baseline.toml\""), "{text}");
    text.replacen("base = \"baseline.toml\"", &format!("base = {base:?}"), 1)
}

#[test]
fn the_guide_example_sweep_runs_and_quiet_prints_its_final_line() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("example.toml");
    std::fs::write(&file, guide_example_sweep()).unwrap();
    let out = tmp.path().join("sweep");
    // The file as printed; only its size is cut for the test.
    let o = sootpath(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--replicates",
        "1",
        "--set",
        "particles.count=300",
        "--set",
        "run.end_time_s=1e-5",
        "--threads",
        "2",
        "--quiet",
    ]);
    let lines = stderr_lines(&o);
    assert!(o.status.success(), "{lines:?}");
    // Base point, two more diameters and one more velocity.
    let last = lines.last().unwrap();
    assert!(
        last.starts_with("4 of 4 cases finished, 0 failed, 0 pending"),
        "{lines:?}"
    );
    // The linked k and epsilon reached the runs at 0.5 m/s.
    let results = read_csv(&out.join("results.csv"));
    let slow: Vec<_> = results
        .iter()
        .filter(|r| r["gas.velocity_m_s"] == "0.5")
        .collect();
    assert_eq!(slow.len(), 1, "{results:?}");
    let k: f64 = slow[0]["k_m2_s2"].parse().unwrap();
    assert_eq!(k, 1.21e-3);
}

/// The share of like and unlike pairs among `events` (rows of events.csv):
/// (d1 = d2 = small, d1 = d2 = large, unlike).
fn pair_kinds(events: &[std::collections::HashMap<String, String>]) -> [usize; 3] {
    let mut n = [0; 3];
    for e in events {
        let (a, b): (f64, f64) = (e["d1_m"].parse().unwrap(), e["d2_m"].parse().unwrap());
        n[match (a == b, a < 7e-6) {
            (true, true) => 0,
            (true, false) => 1,
            (false, _) => 2,
        }] += 1;
    }
    n
}

#[test]
fn ghost_contacts_are_written_and_split_into_like_and_unlike_pairs() {
    // Bidisperse ghosts under langevin: independent velocities of (nearly)
    // equal variance, so pairs meet at rates in proportion to (d_i + d_j)^2:
    // 5-5 : 9-9 : 5-9 = 50 : 162 : 196 for equal numbers.
    let c = case(
        BASELINE,
        &[
            "particles.count=10000",
            "particles.second.count=10000",
            "particles.second.diameter_m=9e-6",
            "collision.ghost=true",
            "run.end_time_s=5e-4",
        ],
    );
    let r = run_case(&c, 2);
    let (_guard, dir) = written(&r);
    let events = read_csv(&dir.join("events.csv"));
    let n = r.sim.counts.ghost_contacts as usize;
    assert!(n > 1000, "{n}");
    assert_eq!(events.len(), n);
    assert_eq!(r.sim.counts.collisions as usize, n);
    assert!(events.iter().all(|e| e["outcome"] == "ghost"
        && e["survivor_id"].is_empty()
        && e["normal_velocity_m_s"].parse::<f64>().unwrap() > 0.0));
    let kinds = pair_kinds(&events);
    for (k, expected) in [50.0, 162.0, 196.0].iter().enumerate() {
        let p = expected / 408.0;
        let sd = (p * (1.0 - p) / n as f64).sqrt();
        let share = kinds[k] as f64 / n as f64;
        assert!(
            (share - p).abs() < 4.0 * sd,
            "kind {k}: {share} vs {p} ({kinds:?})"
        );
    }

    // Under correlated drift (no field, a fixed box acceleration) equal sizes
    // move together: every contact is of an unlike pair.
    let c = case(
        BASELINE,
        &[
            "motion.model=\"correlated\"",
            "motion.field_scale=0",
            "motion.box_acceleration_m_s2=[2.0, 0.0, 0.0]",
            "collision.ghost=true",
            "particles.count=20000",
            "particles.second.count=20000",
            "particles.second.diameter_m=9e-6",
            "run.end_time_s=2e-3",
            "run.dt_s=5e-5",
        ],
    );
    let r = run_case(&c, 2);
    let (_guard, dir) = written(&r);
    let events = read_csv(&dir.join("events.csv"));
    assert_eq!(events.len() as u64, r.sim.counts.ghost_contacts);
    let kinds = pair_kinds(&events);
    assert!(kinds[2] >= 20 && kinds[0] + kinds[1] == 0, "{kinds:?}");
}

#[test]
fn written_velocities_are_in_the_box_frame() {
    // correlated, no field, a_b fixed at (2, 0, 0) m/s^2: in the box frame
    // every particle sits at its terminal velocity -tau_p a_b from the first
    // step to the last; relative to the mean flow the frame itself would gain
    // a_b t (here 2 mm/s over the run, 8 times tau_p |a_b|).
    let a = 2.0;
    let c = case(
        BASELINE,
        &[
            "motion.model=\"correlated\"",
            "motion.field_scale=0",
            "motion.box_acceleration_m_s2=[2.0, 0.0, 0.0]",
            "collision.ghost=true",
            "particles.count=2000",
            "run.dt_s=5e-5",
            "run.end_time_s=1e-3",
            "output.vtk_interval_s=2.5e-4",
        ],
    );
    let r = run_case(&c, 2);
    let drift = -r.resolved.stokes.relaxation_time_s * a;
    assert!(a * 1e-3 > 5.0 * drift.abs());
    let (_guard, dir) = written(&r);
    let rows = read_csv(&dir.join("particles.csv"));
    let mean = |k: &str| {
        rows.iter()
            .map(|r| r[k].parse::<f64>().unwrap())
            .sum::<f64>()
            / rows.len() as f64
    };
    assert!(
        (mean("vx_m_s") / drift - 1.0).abs() < 0.01,
        "{} vs {drift}",
        mean("vx_m_s")
    );
    assert!(mean("vy_m_s").abs() < 1e-3 * drift.abs());
    // The VTK snapshots hold the same frame at every time.
    assert_eq!(r.particle_snapshots.len(), 5);
    assert!(Path::new(&dir.join("particles.pvd")).is_file());
    for s in &r.particle_snapshots {
        let vx = s.vel.iter().map(|v| v[0]).sum::<f64>() / s.vel.len() as f64;
        assert!((vx / drift - 1.0).abs() < 0.01, "t = {}: {vx}", s.time_s);
    }
}

#[test]
fn timeseries_reports_the_particle_velocity_variance() {
    // 8 um, elastic and frictionless, 100 steps (docs/model.md section 4).
    let run = |extra: &str| {
        let c = case(
            BASELINE,
            &[
                "particles.count=20000",
                "particles.diameter_m=8e-6",
                "collision.restitution=1",
                "collision.friction=0",
                "collision.agglomeration=false",
                "run.end_time_s=5e-4",
                "output.interval_s=5e-5",
                extra,
            ],
        );
        let r = run_case(&c, 2);
        let (guard, dir) = written(&r);
        let rows = read_csv(&dir.join("timeseries.csv"));
        drop(guard);
        let var: Vec<f64> = rows
            .iter()
            .map(|r| r["particle_velocity_variance_m2_s2"].parse().unwrap())
            .collect();
        (r, var)
    };
    let (ghost, g) = run("collision.ghost=true");
    let (elastic, e) = run("collision.ghost=false");
    assert_eq!(g.len(), 11);
    // Without outcomes the variance stays the stationary u'^2 T_L/(T_L + tau_p),
    // within the sampling error of 3N numbers (relative sd (2/3N)^1/2).
    let t = &ghost.resolved.turbulence;
    let tau = ghost.resolved.stokes.relaxation_time_s;
    let stationary = t.u_rms_m_s.powi(2) * t.lagrangian_time_s / (t.lagrangian_time_s + tau);
    let sd = (2.0 / (3.0 * 20000.0f64)).sqrt();
    for v in &g {
        assert!(
            (v / stationary - 1.0).abs() < 4.0 * sd,
            "{v} vs {stationary}"
        );
    }
    // The same start; collisions that conserve energy still cool the particles.
    assert_eq!(e[0], g[0]);
    assert!(elastic.sim.counts.collisions > 3000);
    assert!(e[10] < 0.95 * g[10], "{e:?} vs {g:?}");
    assert!(e.windows(2).skip(1).all(|w| w[1] < w[0]), "{e:?}");
}

#[test]
fn help_says_what_run_requires_and_what_story_writes() {
    let run = String::from_utf8(sootpath(&["run", "--help"]).stdout).unwrap();
    assert!(
        run.contains("sootpath run <CASE> --out <DIR>")
            && run.contains("sootpath run --resume <DIR>"),
        "{run}"
    );
    let story = String::from_utf8(sootpath(&["story", "--help"]).stdout).unwrap();
    assert!(
        story.contains("_story.svg") && story.contains("_story.png"),
        "{story}"
    );
}

#[test]
fn turbulence_prints_the_openfoam_sample_one_entry_a_line() {
    let export = common::repo("tests/data/openfoam/pipe_v2_T293.15");
    let o = sootpath(&[
        "turbulence",
        "--set",
        "turbulence.source=openfoam",
        "--set",
        &format!("turbulence.file={:?}", export.display().to_string()),
    ]);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(o.status.success(), "{text}");
    let lines: Vec<&str> = text.lines().collect();
    let at = lines.iter().position(|l| *l == "openfoam sample:").unwrap();
    let entries: Vec<&str> = lines[at + 1..]
        .iter()
        .take_while(|l| l.starts_with("  "))
        .copied()
        .collect();
    assert!(entries.len() >= 10, "{text}");
    assert!(!text.contains('{') && !text.contains("\":"), "{text}");
    let k = entries
        .iter()
        .find(|l| l.trim_start().starts_with("k_m2_s2"))
        .unwrap();
    assert!(k.ends_with("1.50767e-2"), "{k}");
    assert!(
        entries
            .iter()
            .any(|l| l.contains("temperature_k") && l.contains("293.15 (from ")),
        "{text}"
    );
}

#[test]
fn story_without_its_openfoam_export_suggests_no_trajectories() {
    let tmp = tempfile::tempdir().unwrap();
    // A copy of a committed export, deleted once the run is written.
    let export = tmp.path().join("pipe");
    let from = common::repo("tests/data/openfoam/pipe_v2_T293.15");
    std::fs::create_dir_all(export.join("VTK/pipe_v2_T293.15_357")).unwrap();
    for f in [
        "result.json",
        "VTK/pipe_v2_T293.15_357.vtm",
        "VTK/pipe_v2_T293.15_357/internal.vtu",
    ] {
        std::fs::copy(from.join(f), export.join(f)).unwrap();
    }
    let out = tmp.path().join("run");
    let base = common::repo(BASELINE).display().to_string();
    let o = sootpath(&[
        "run",
        &base,
        "--out",
        out.to_str().unwrap(),
        "--set",
        "particles.count=3000",
        "--set",
        "particles.diameter_m=9e-6",
        "--set",
        "collision.hamaker_j=1e-18",
        "--set",
        "run.end_time_s=5e-5",
        "--set",
        "turbulence.source=openfoam",
        "--set",
        &format!("turbulence.file={:?}", export.display().to_string()),
        "--quiet",
    ]);
    assert!(o.status.success(), "{:?}", stderr_lines(&o));
    std::fs::remove_dir_all(&export).unwrap();
    let o = sootpath(&["story", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("turbulence.file") && err.contains("`--no-trajectories` writes the story"),
        "{err}"
    );
    let o = sootpath(&["story", out.to_str().unwrap(), "--no-trajectories"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn an_interrupted_run_names_the_command_that_resumes_it() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let checkpoint = tmp.path().join("run.checkpoint.json");
    let base = common::repo(BASELINE).display().to_string();
    // Long enough to be interrupted after its first checkpoint.
    let child = Command::new(BIN)
        .args([
            "run",
            &base,
            "--out",
            out.to_str().unwrap(),
            "--set",
            "particles.count=2000",
            "--set",
            "run.end_time_s=20",
            "--set",
            "run.checkpoint_interval_s=1e-4",
            "--threads",
            "1",
            "--quiet",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while !checkpoint.is_file() {
        assert!(started.elapsed().as_secs() < 60, "no checkpoint written");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: signals the child this test started, by its id.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("interrupted at step")
            && err.contains(&format!(
                "continue it with `sootpath run --resume {}`",
                out.display()
            )),
        "{err}"
    );
}
