//! Parameter sweeps: expansion (one at a time, product, linked keys), resume
//! and failure records, replicate statistics, and the figures.

mod common;
use common::{quiet_sweep as control, read_csv, sweep_tables, write_sweep};
use sootpath::study::sweep::{self, Status, Sweep};
use std::path::Path;

/// A tiny, quick case: 400 particles, 10 steps.
const SMALL: &str =
    r#"set = ["particles.count=400", "run.end_time_s=5e-5", "output.interval_s=2.5e-5"]"#;

#[test]
fn one_at_a_time_expansion_shares_the_base_point() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(
        dir.path(),
        r#"
mode = "one_at_a_time"
replicates = 2
base_seed = 10
[vary]
"particles.diameter_m" = [3e-6, 5e-6]
"gas.temperature_k" = [293.15, 373.15]
"#,
    );
    let s = Sweep::load(&path, &[]).unwrap();
    let names: Vec<&str> = s.cases.iter().map(|c| c.name.as_str()).collect();
    // 5e-6 m and 293.15 K are the base values: they are the base point, run once.
    assert_eq!(
        names,
        [
            "base_r0",
            "base_r1",
            "gas.temperature_k=373.15_r0",
            "gas.temperature_k=373.15_r1",
            "particles.diameter_m=3e-6_r0",
            "particles.diameter_m=3e-6_r1",
        ]
    );
    let seeds: Vec<u64> = s.cases.iter().map(|c| c.seed).collect();
    assert_eq!(seeds, [10, 11, 10, 11, 10, 11]);
    assert_eq!(s.cases[3].case.gas.temperature_k, 373.15);
    assert_eq!(s.cases[3].case.run.seed, 11);
    assert_eq!(s.cases[3].case.particles.diameter_m(), 5e-6);
    assert_eq!(s.cases[4].case.particles.diameter_m(), 3e-6);
    // Values per key, resolved for the base point too.
    let t = s.key_index("gas.temperature_k").unwrap();
    assert_eq!(s.cases[0].values[t].as_f64(), Some(293.15));
}

#[test]
fn product_expansion_and_linked_keys() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(
        dir.path(),
        r#"
mode = "product"
set = ["turbulence.source=given", "turbulence.k_m2_s2=1.0", "turbulence.epsilon_m2_s3=1.0"]
[vary]
"gas.velocity_m_s" = [0.5, 2.0]
"collision.detection" = ["trajectory", "stochastic", "paper"]
[linked."gas.velocity_m_s"]
"turbulence.k_m2_s2" = [0.1, 2.0]
"turbulence.epsilon_m2_s3" = [0.3, 4.0]
"#,
    );
    let s = Sweep::load(&path, &[]).unwrap();
    assert_eq!(s.cases.len(), 6);
    assert_eq!(
        s.cases[0].name,
        "collision.detection=trajectory+gas.velocity_m_s=0.5_r0"
    );
    for c in &s.cases {
        let (k, e) = if c.case.gas.velocity_m_s == 0.5 {
            (0.1, 0.3)
        } else {
            (2.0, 4.0)
        };
        assert_eq!(c.case.turbulence.k_m2_s2, Some(k), "{}", c.name);
        assert_eq!(c.case.turbulence.epsilon_m2_s3, Some(e), "{}", c.name);
    }
    let modes: std::collections::BTreeSet<String> = s
        .cases
        .iter()
        .map(|c| format!("{:?}", c.case.collision.detection))
        .collect();
    assert_eq!(modes.len(), 3);
}

#[test]
fn sweep_file_errors_name_file_key_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let check = |body: &str, wanted: &[&str]| {
        let path = write_sweep(dir.path(), body);
        let e = Sweep::load(&path, &[]).unwrap_err();
        assert!(e.contains("sweep.toml"), "{e}");
        for w in wanted {
            assert!(e.contains(w), "expected `{w}` in: {e}");
        }
    };
    check("colour = 1\n[vary]\n\"run.seed\" = [1]\n", &["colour"]);
    check(
        "mode = \"random\"\n[vary]\n\"run.seed\" = [1]\n",
        &["mode", "random"],
    );
    check(
        "[vary]\n\"particles.count\" = 5\n",
        &["vary.particles.count", "list"],
    );
    check(
        "[vary]\n\"particles.colour\" = [1]\n",
        &["particles.colour=1", "colour"],
    );
    check(
        "[vary]\n\"particles.count\" = [0]\n",
        &["particles.count", "at least 2"],
    );
    check(
        "[vary]\n\"gas.velocity_m_s\" = [1.0, 2.0]\n[linked.\"gas.velocity_m_s\"]\n\"turbulence.k_m2_s2\" = [1.0]\n",
        &["linked.gas.velocity_m_s.turbulence.k_m2_s2", "2 values"],
    );
    check(
        "[vary]\n\"run.seed\" = [1]\n[[figure]]\nname = \"f\"\nkind = \"frequencies\"\nx = \"gas.velocity_m_s\"\n",
        &["figure[0].x", "gas.velocity_m_s"],
    );
}

#[test]
fn resume_skips_finished_cases_and_records_failures() {
    let dir = tempfile::tempdir().unwrap();
    // Ballistic motion at 1000 m/s moves particles further in a step than half
    // the box: that case fails at run time, the others must not mind.
    let path = write_sweep(
        dir.path(),
        &format!(
            r#"{SMALL}
replicates = 2
[vary]
"motion.velocity_std_m_s" = [0.1, 0.2, 1000.0]
"#
        ),
    );
    let extra = [
        "motion.model=ballistic".to_string(),
        "motion.velocity_std_m_s=0.1".to_string(),
    ];
    let s = Sweep::load(&path, &extra).unwrap();
    assert_eq!(s.cases.len(), 6);
    let out = dir.path().join("out");
    let o = sweep::run_sweep(&s, &out, &control(2)).unwrap();
    assert_eq!(o.ran, 4);
    assert_eq!(o.failed.len(), 2);
    assert!(o.failed[0].1.contains("half the box"), "{}", o.failed[0].1);
    let rows = sweep::collect(&s, &out).unwrap();
    let failed: Vec<&str> = rows
        .iter()
        .filter(|r| matches!(r.status, Status::Failed(_)))
        .map(|r| s.cases[r.case].name.as_str())
        .collect();
    assert_eq!(
        failed,
        [
            "motion.velocity_std_m_s=1000_r0",
            "motion.velocity_std_m_s=1000_r1"
        ]
    );
    sweep::write_tables(&s, &rows, &out).unwrap();
    let table = read_csv(&out.join("results.csv"));
    assert_eq!(table.len(), 6);
    let bad = table.iter().find(|r| r["status"] == "failed").unwrap();
    assert!(bad["error"].contains("run.dt_s"), "{}", bad["error"]);

    // Rerun: the finished cases are skipped (their files untouched), the failed ones retried.
    let stamp = |name: &str| {
        std::fs::metadata(out.join("runs").join(name).join("summary.json"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before = stamp("base_r0");
    let o = sweep::run_sweep(&s, &out, &control(2)).unwrap();
    assert_eq!((o.ran, o.skipped, o.failed.len()), (0, 4, 2));
    assert_eq!(stamp("base_r0"), before);

    // A single job-array task.
    let fresh = dir.path().join("array");
    let mut c = control(1);
    c.only = Some(3);
    let o = sweep::run_sweep(&s, &fresh, &c).unwrap();
    assert_eq!(o.ran, 1);
    let rows = sweep::collect(&s, &fresh).unwrap();
    let states: Vec<&str> = rows.iter().map(|r| r.status.name()).collect();
    assert_eq!(
        states,
        ["pending", "pending", "pending", "ok", "pending", "pending"]
    );
}

#[test]
fn replicate_statistics() {
    let (m, s) = sweep::mean_std(&[1.0, 2.0, 3.0, 4.0]);
    assert_eq!(m, 2.5);
    assert!((s - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
    let (m, s) = sweep::mean_std(&[7.0]);
    assert_eq!(m, 7.0);
    assert!(s.is_nan());

    // stats.csv against results.csv by hand.
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(
        dir.path(),
        &format!(
            r#"{SMALL}
replicates = 3
[vary]
"particles.diameter_m" = [9e-6]
"#
        ),
    );
    let s = Sweep::load(&path, &["collision.hamaker_j=1e-18".to_string()]).unwrap();
    let out = dir.path().join("out");
    let (_, results, stats) = sweep_tables(&s, &out);
    assert_eq!(stats.len(), 2);
    for st in &stats {
        let reps: Vec<f64> = results
            .iter()
            .filter(|r| r["point"] == st["point"])
            .map(|r| r["collisions"].parse().unwrap())
            .collect();
        assert_eq!(reps.len(), 3);
        let mean = reps.iter().sum::<f64>() / 3.0;
        let sd = (reps.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
        let got_m: f64 = st["collisions_mean"].parse().unwrap();
        let got_s: f64 = st["collisions_std"].parse().unwrap();
        assert!(
            (got_m - mean).abs() <= 1e-9 * mean.max(1.0),
            "{got_m} {mean}"
        );
        assert!((got_s - sd).abs() <= 1e-9 * sd.max(1.0), "{got_s} {sd}");
        assert_eq!(st["runs_ok"], "3");
    }
}

#[test]
fn figures_have_one_series_per_point() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(
        dir.path(),
        &format!(
            r#"{SMALL}
replicates = 2
[vary]
"particles.diameter_m" = [3e-6, 5e-6, 7e-6]
[[figure]]
name = "sizes"
kind = "size_distribution"
x = "particles.diameter_m"
x_label = "d_pi (μm)"
x_scale = 1e6
[[figure]]
name = "freq"
kind = "frequencies"
x = "particles.diameter_m"
x_label = "initial diameter d_pi (μm)"
x_scale = 1e6
[[figure]]
name = "stokes"
kind = "stokes"
"#
        ),
    );
    // Enough collisions for every point to have an f_a/f_c for the fit.
    let extra = [
        "collision.hamaker_j=1e-18",
        "particles.count=4000",
        "run.end_time_s=2.5e-4",
    ]
    .map(String::from);
    let s = Sweep::load(&path, &extra).unwrap();
    let out = dir.path().join("out");
    sweep::run_sweep(&s, &out, &control(2)).unwrap();
    let rows = sweep::collect(&s, &out).unwrap();
    let files = sootpath::study::plot::draw_figures(&s, &rows, &out).unwrap();
    for f in ["sizes", "freq", "stokes"] {
        for ext in ["svg", "png"] {
            let p = out.join("figures").join(format!("{f}.{ext}"));
            assert!(files.contains(&p), "{}", p.display());
            assert!(
                std::fs::metadata(&p).unwrap().len() > 1000,
                "{}",
                p.display()
            );
        }
    }
    let texts = |name: &str| -> Vec<String> {
        let svg = std::fs::read_to_string(out.join("figures").join(name)).unwrap();
        svg.split("<text")
            .skip(1)
            .map(|t| {
                let body = &t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()];
                body.trim().to_string()
            })
            .collect()
    };
    // One legend entry per value of d_pi.
    let t = texts("sizes.svg");
    let legend: Vec<&String> = t.iter().filter(|s| s.starts_with("d_pi (μm) = ")).collect();
    assert_eq!(
        legend,
        ["d_pi (μm) = 3", "d_pi (μm) = 5", "d_pi (μm) = 7"],
        "{t:?}"
    );
    assert!(t.contains(&"diameter d (μm)".to_string()), "{t:?}");
    let t = texts("freq.svg");
    for label in [
        "f_c, collisions",
        "f_a, agglomerations",
        "f_fc, friction collisions",
        "f_a/f_c (-)",
    ] {
        assert_eq!(
            t.iter().filter(|s| *s == label).count(),
            1,
            "{label}: {t:?}"
        );
    }
    assert!(t.contains(&"initial diameter d_pi (μm)".to_string()));
    assert!(t.contains(&"frequency (m⁻³ s⁻¹)".to_string()), "{t:?}");
    let t = texts("stokes.svg");
    assert_eq!(
        t.iter().filter(|s| s.starts_with("fit: f_a/f_c")).count(),
        1
    );
    assert!(out.join("figures/stokes_fit.csv").is_file());
}

#[test]
fn power_fit_recovers_a_power_law() {
    let pts: Vec<(f64, f64)> = [1e-3, 3e-3, 1e-2, 3e-2]
        .iter()
        .map(|&x: &f64| (x, 0.02 * x.powf(-0.5)))
        .collect();
    let (a, b, r2, n) = sootpath::study::plot::power_fit(&pts).unwrap();
    assert!((a - 0.02).abs() < 1e-12 && (b + 0.5).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
    assert_eq!(n, 4);
}

/// The text elements of an SVG: (x, text).
fn svg_texts(path: &Path) -> Vec<(f64, String)> {
    let svg = std::fs::read_to_string(path).unwrap();
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let head = &t[..t.find('>').unwrap()];
            let x = head
                .split("x=\"")
                .nth(1)
                .and_then(|r| r.split('"').next())
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN);
            let body = &t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()];
            (x, body.trim().to_string())
        })
        .collect()
}

fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn figures_read_as_a_reviewer_asks() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(
        dir.path(),
        &format!(
            r#"{SMALL}
replicates = 2
[vary]
"gas.velocity_m_s" = [0.15, 0.5, 1.0, 3.0]
[[figure]]
name = "freq"
kind = "frequencies"
x = "gas.velocity_m_s"
log_x = true
width_in = 5
height_in = 4
dpi = 80
[[figure]]
name = "sizes"
kind = "size_distribution"
x = "gas.velocity_m_s"
"#
        ),
    );
    // No Hamaker attraction to speak of: nothing agglomerates, f_a = 0 everywhere.
    let extra = [
        "collision.hamaker_j=1e-30",
        "particles.count=3000",
        "run.end_time_s=1e-4",
    ]
    .map(String::from);
    let s = Sweep::load(&path, &extra).unwrap();
    let out = dir.path().join("out");
    sweep::run_sweep(&s, &out, &control(2)).unwrap();
    let rows = sweep::collect(&s, &out).unwrap();
    assert!(rows.iter().all(|r| r.metric("agglomerations") == 0.0));
    assert!(rows.iter().any(|r| r.metric("collisions") > 0.0));
    sootpath::study::plot::draw_figures(&s, &rows, &out).unwrap();
    let fig = |name: &str| out.join("figures").join(name);
    let t = svg_texts(&fig("freq.svg"));
    let has = |s: &str| t.iter().any(|(_, x)| x == s);
    let contains = |s: &str| t.iter().any(|(_, x)| x.contains(s));
    // Human names and units, not raw keys.
    assert!(has("gas velocity v (m/s)"), "{t:?}");
    assert!(!contains("velocity_m_s"), "{t:?}");
    // The title says what was held fixed, from the cases run (N from --set, T in °C).
    assert!(
        contains("Nₚᵢ = 3000") && contains("T = 20 °C") && contains("dₚᵢ = 5 μm"),
        "{t:?}"
    );
    // ... what made its cases: the model, the detection and the overrides.
    assert!(contains("langevin motion, trajectory detection"), "{t:?}");
    assert!(
        contains("set = [particles.count=400,")
            && contains("collision.hamaker_j=1e-30 --set particles.count=3000")
            && contains("from the command line"),
        "{t:?}"
    );
    // A log x axis over 0.15-3 m/s has labelled ticks at 0.2, 0.5, 1 and 2.
    for tick in ["0.2", "0.5", "1", "2"] {
        assert!(has(tick), "x tick {tick}: {t:?}");
    }
    // The legend sits right of every tick label of its panel.
    let legend_x = t.iter().find(|(_, s)| s == "f_c, collisions").unwrap().0;
    let tick_x = t
        .iter()
        .filter(|(_, s)| s == "2")
        .map(|(x, _)| *x)
        .fold(f64::INFINITY, f64::min);
    assert!(
        legend_x > tick_x,
        "legend at {legend_x}, tick 2 at {tick_x}"
    );
    // The caption says what the error bars are (the pooled 95 % intervals),
    // that points have few collisions, and marks zeros and laminar points.
    assert!(contains("error bars (capped): 95 %"), "{t:?}");
    assert!(contains("exact Poisson of the total count"), "{t:?}");
    assert!(contains("points with fewer than 30 collisions"), "{t:?}");
    assert!(contains("▽ on the bottom axis: a value of 0"), "{t:?}");
    assert!(contains("laminar"), "{t:?}");
    // Size as asked: two panels of 5 x 4 inches at 80 dpi.
    assert_eq!(png_size(&fig("freq.png")).0, 800);
    assert!(png_size(&fig("freq.png")).1 > 320);

    // Five size distributions: small multiples, one panel per velocity.
    let t = svg_texts(&fig("sizes.svg"));
    for v in [
        "v = 0.15 m/s",
        "v = 0.5 m/s",
        "v = 1 m/s",
        "v = 2 m/s",
        "v = 3 m/s",
    ] {
        assert_eq!(t.iter().filter(|(_, s)| s == v).count(), 1, "{v}: {t:?}");
    }
    assert!(
        t.iter()
            .any(|(_, s)| s.starts_with("Grey area: v = 0.15 m/s")),
        "{t:?}"
    );
}

#[test]
fn log_axes_have_every_decade_and_labelled_minor_ticks_when_short() {
    use sootpath::study::plot::{log_ticks, Axis};
    let (major, _) = log_ticks(-12.3, -6.2);
    let decades: Vec<f64> = major.iter().filter(|t| t.fract() == 0.0).cloned().collect();
    assert_eq!(decades, [-12.0, -11.0, -10.0, -9.0, -8.0, -7.0]);
    assert_eq!(major.len(), 6, "{major:?}");
    // 1.5 decades: 2 and 5 are labelled too.
    let (major, minor) = log_ticks(0.1, 1.6);
    let values: Vec<i64> = major
        .iter()
        .map(|t| 10f64.powf(*t).round() as i64)
        .collect();
    assert_eq!(values, [2, 5, 10, 20], "{major:?}");
    assert!(!minor.is_empty());
    // Under one decade: every multiple.
    let (major, _) = log_ticks(2.0f64.log10(), 9.5f64.log10());
    assert_eq!(major.len(), 8);
    let a = Axis::new(-13.2, -11.8, true);
    assert_eq!(a.label(-13.0 + 2f64.log10()), "2×10⁻¹³");
    assert_eq!(a.label(-12.0), "10⁻¹²");
    // A linear axis of large numbers: each tick in its own power of ten,
    // so 1e5 reads 10⁵ (not 10×10⁴).
    let a = Axis::new(1e4, 1e5, false);
    assert_eq!(a.label(2e4), "2×10⁴");
    assert_eq!(a.label(1e5), "10⁵");
    assert_eq!(sootpath::study::plot::superscript("-0.613"), "⁻⁰·⁶¹³");
}

#[test]
fn the_fit_is_drawn_only_where_a_share_can_be() {
    // f_a/f_c = 0.005 Stk^-0.67 passes 1 at Stk = 3.7e-4.
    let pts = sootpath::study::plot::fit_curve(0.005, -0.67, 1e-4, 3e-2);
    assert!(pts.iter().all(|p| p.1 > 0.0 && p.1 <= 1.0));
    let x1 = 0.005f64.powf(1.0 / 0.67);
    assert!(
        (pts[0].0 - x1).abs() < 1e-12 * x1 && pts[0].1 == 1.0,
        "{:?}",
        pts[0]
    );
    assert!((pts.last().unwrap().0 - 3e-2).abs() < 1e-12);
}

#[test]
fn keys_are_shown_by_name_and_unit() {
    use sootpath::study::plot::{key_name, number};
    assert_eq!(key_name("gas.velocity_m_s").label(), "gas velocity v (m/s)");
    let t = key_name("gas.temperature_k");
    assert_eq!(t.label(), "gas temperature T (°C)");
    assert_eq!(t.value(&serde_json::json!(293.15)), "T = 20 °C");
    assert_eq!(
        key_name("particles.diameter_m").value(&serde_json::json!(5e-6)),
        "dₚᵢ = 5 μm"
    );
    // Keys without an entry are named from their last part and unit suffix.
    assert_eq!(
        key_name("motion.drift_speed_m_s").label(),
        "drift speed (m/s)"
    );
    assert_eq!(
        key_name("collision.detection").value(&serde_json::json!("paper")),
        "collision detection = paper"
    );
    for (v, s) in [
        (5e-4, "5e-4"),
        (0.05, "0.05"),
        (0.00152, "0.00152"),
        (2.0, "2"),
        (0.15, "0.15"),
        (50000.0, "50000"),
    ] {
        assert_eq!(number(v), s);
    }
}
