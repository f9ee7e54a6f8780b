//! Uncertainty of what a run counts (docs/model.md section 7): every count
//! and frequency of summary.json carries its 95 % interval, a run with few
//! collisions is warned about, and run.stop_at_collisions stops a run at the
//! step that reaches the count.

mod common;
use sootpath::output::run_dir::summary;
use sootpath::physics::uncertainty::{poisson_ci95, wilson_ci95};

fn pair(v: &serde_json::Value) -> [f64; 2] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

#[test]
fn every_count_and_frequency_carries_its_interval() {
    let r = common::run_case(&common::merging_case(&[]), 2);
    let s = summary(&r);
    let c = &s["counts"];
    let fields = c.as_object().unwrap();
    let counts: Vec<&String> = fields.keys().filter(|k| !k.ends_with("_ci95")).collect();
    assert!(counts.len() >= 10, "{counts:?}");
    for k in counts {
        let n = c[k].as_u64().unwrap();
        assert_eq!(
            pair(&c[format!("{k}_ci95")]),
            poisson_ci95(n),
            "counts.{k}_ci95"
        );
    }
    let n = c["collisions"].as_u64().unwrap();
    let a = c["agglomerations"].as_u64().unwrap();
    let fr = c["friction_collisions"].as_u64().unwrap();
    assert!(n > 100 && a > 0 && fr > 0, "{n} {a} {fr}");
    let f = &s["frequencies"];
    let volume = r.case.domain.edge_m.powi(3);
    let (t, n0) = (r.sim.time, r.initial_diameters.len() as f64);
    for (k, count, exposure) in [
        ("f_c_per_m3_s", n, volume * t),
        ("f_a_per_m3_s", a, volume * t),
        ("f_fc_per_m3_s", fr, volume * t),
        ("f_c_per_particle_s", n, n0 * t),
        ("f_a_per_particle_s", a, n0 * t),
        ("f_fc_per_particle_s", fr, n0 * t),
    ] {
        let [lo, hi] = pair(&f[format!("{k}_ci95")]);
        let [plo, phi] = poisson_ci95(count);
        let value = f[k].as_f64().unwrap();
        assert!((lo - plo / exposure).abs() <= 1e-12 * hi, "{k}: {lo}");
        assert!((hi - phi / exposure).abs() <= 1e-12 * hi, "{k}: {hi}");
        assert!(
            lo < value && value < hi,
            "{k}: {value} outside [{lo}, {hi}]"
        );
    }
    assert_eq!(pair(&f["f_a_over_f_c_ci95"]), wilson_ci95(a, n).unwrap());
    // Enough collisions: no warning about them.
    let warnings = s["warnings"].as_array().unwrap();
    assert!(
        !warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("collision")),
        "{warnings:?}"
    );
}

#[test]
fn a_run_without_collisions_says_so_and_how_far_it_is_from_ten_percent() {
    // 200 particles for two steps: no collision.
    let case = common::case(
        "cases/paper/baseline.toml",
        &["particles.count=200", "run.end_time_s=1e-5"],
    );
    let r = common::run_case(&case, 1);
    assert_eq!(r.sim.counts.collisions, 0);
    let s = summary(&r);
    assert!(s["frequencies"]["f_a_over_f_c_ci95"].is_null());
    assert_eq!(pair(&s["frequencies"]["f_c_per_m3_s_ci95"])[0], 0.0);
    let warnings: Vec<&str> = s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    let w = warnings
        .iter()
        .find(|w| w.contains("no collision in the run"))
        .unwrap_or_else(|| panic!("no warning about collisions: {warnings:?}"));
    assert!(
        w.contains("more seeds") && w.contains("times longer"),
        "{w}"
    );
}

#[test]
fn stop_at_collisions_stops_at_the_step_that_reaches_the_count() {
    let full = common::run_case(&common::merging_case(&[]), 2);
    let target = full.sim.counts.collisions / 3;
    assert!(target >= 30, "{target}");
    // The step during which the full run's count reaches the target (events
    // carry the 0-based index of their step; the run has then done step + 1).
    let event_step = full.sim.events[target as usize - 1].step;
    let step = event_step + 1;
    let set = format!("run.stop_at_collisions={target}");
    let stopped = common::run_case(&common::merging_case(&[&set]), 2);
    assert_eq!(stopped.sim.step, step);
    assert!(stopped.sim.counts.collisions >= target);
    let before = full
        .sim
        .events
        .iter()
        .filter(|e| e.step < event_step)
        .count() as u64;
    assert!(before < target, "the step before already had {before}");
    // The stopped run is the full run up to that step.
    let at_step = full
        .sim
        .events
        .iter()
        .filter(|e| e.step <= event_step)
        .count() as u64;
    assert_eq!(stopped.sim.counts.collisions, at_step);
    let s = summary(&stopped);
    assert_eq!(s["run"]["stopped_by"], "run.stop_at_collisions");
    assert_eq!(s["run"]["steps"].as_u64().unwrap(), step);
    let t = s["run"]["end_time_s"].as_f64().unwrap();
    assert!(
        (t - step as f64 * stopped.case.run.dt_s).abs() < 1e-12,
        "{t}"
    );
    // Frequencies over the time actually simulated.
    let f_c = s["frequencies"]["f_c_per_m3_s"].as_f64().unwrap();
    let expected = at_step as f64 / (stopped.case.domain.edge_m.powi(3) * t);
    assert!((f_c / expected - 1.0).abs() < 1e-12, "{f_c} {expected}");
    // The time series ends on the stopping step.
    assert_eq!(stopped.samples.last().unwrap().time_s, t);
    // A target beyond the run's collisions: the end time comes first.
    let never = format!("run.stop_at_collisions={}", full.sim.counts.collisions + 1);
    let r = common::run_case(&common::merging_case(&[&never]), 2);
    assert_eq!(r.sim.step, full.sim.step);
    assert_eq!(summary(&r)["run"]["stopped_by"], "run.end_time_s");
}

#[test]
fn the_final_line_gives_the_intervals_and_the_warning_goes_to_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_sootpath"))
        .arg("run")
        .arg(common::repo("cases/paper/baseline.toml"))
        .args(["--out", dir.path().join("run").to_str().unwrap()])
        .args([
            "--set",
            "particles.count=3000",
            "--set",
            "run.end_time_s=5e-5",
        ])
        .args(["--set", "run.stop_at_collisions=2", "--threads", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("run/summary.json")).unwrap(),
    )
    .unwrap();
    let n = s["counts"]["collisions"].as_u64().unwrap();
    let [lo, hi] = poisson_ci95(n);
    assert!(
        stderr.contains(&format!("{n} [{lo:.1}, {hi:.1}] collisions")),
        "{stderr}"
    );
    assert!(
        stderr.contains("stopped by run.stop_at_collisions"),
        "{stderr}"
    );
    assert!(stderr.contains("95 % intervals in brackets"), "{stderr}");
    assert!(
        stderr.contains(&format!("warning: only {n} collision")),
        "{stderr}"
    );
}
