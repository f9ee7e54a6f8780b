//! The `kernel` block of a ghost run (docs/dns.md section 8): against exact
//! answers where there are ones. Uniformly placed ghosts have g(R) = 1
//! whether they move (ballistic) or not (still); ballistic ghosts with
//! Maxwellian velocities meet at the kinetic-theory kernel
//! pi R^2 4 sigma / pi^1/2, counted and kinematic alike, with
//! <|w_r|> = 2 sigma / pi^1/2; two sizes give each size pair its own; the
//! block is the same for 1 and 3 threads; bad keys are refused by name.

mod common;

use common::{case, interrupted_and_resumed, run_case};
use serde_json::Value;
use sootpath::input::config::Case;
use std::f64::consts::PI;

const KINETIC_CASE: &str = "validation/kinetic-theory/case.toml";

/// Ballistic ghosts of 10 um, sigma = 0.1 m/s, Poisson placement, in a 2 mm box.
fn ballistic(extra: &[&str]) -> Case {
    let mut o = vec![
        "collision.ghost=true",
        "particles.placement=\"poisson\"",
        "domain.edge_m=2e-3",
        "run.end_time_s=2e-3",
        "kernel.shell_width_over_r=0.25",
    ];
    o.extend_from_slice(extra);
    case(KINETIC_CASE, &o)
}

fn kernel_of(c: &Case, threads: usize) -> Value {
    let r = run_case(c, threads);
    let s = sootpath::output::run_dir::summary(&r);
    s["kernel"].clone()
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("kernel.{key} missing in {v}"))
}

fn ci(v: &Value, key: &str) -> [f64; 2] {
    let a = v[format!("{key}_ci95")]
        .as_array()
        .unwrap_or_else(|| panic!("kernel.{key}_ci95 missing in {v}"));
    [a[0].as_f64().unwrap(), a[1].as_f64().unwrap()]
}

fn inside(v: &Value, key: &str, x: f64) {
    let [lo, hi] = ci(v, key);
    eprintln!(
        "kernel.{key} = {} [{lo:.5e}, {hi:.5e}], expected {x:.5e}",
        num(v, key)
    );
    assert!(lo <= x && x <= hi, "kernel.{key}: {x} outside [{lo}, {hi}]");
    // An interval that says something: narrower than the value itself.
    assert!(
        hi - lo < 0.5 * x.abs().max(num(v, key).abs()),
        "kernel.{key}: [{lo}, {hi}] too wide"
    );
}

/// Kinetic theory for like pairs of diameter d: pi d^2 <|w|>, <|w|> = 4 sigma / pi^1/2.
fn kinetic(d: f64, sigma: f64) -> f64 {
    PI * d * d * 4.0 * sigma / PI.sqrt()
}

#[test]
fn ballistic_ghosts_meet_at_kinetic_theory_with_g_one() {
    let k = kernel_of(&ballistic(&[]), 2);
    let sigma = 0.1;
    let want = kinetic(1e-5, sigma);
    assert_eq!(k["contact_distance_m"], 1e-5);
    assert!(num(&k, "contacts") > 2000.0, "{k}");
    inside(&k, "g_contact", 1.0);
    inside(&k, "gamma_m3_s", want);
    // The batch-means interval of the counted kernel holds it too.
    let [lo, hi] = ci(&k, "gamma_m3_s_batch");
    eprintln!("kernel.gamma_m3_s_batch_ci95 = [{lo:.5e}, {hi:.5e}]");
    assert!(lo <= want && want <= hi && hi - lo < 0.5 * want);
    inside(&k, "kinematic_gamma_m3_s", want);
    inside(&k, "mean_abs_radial_velocity_m_s", 2.0 * sigma / PI.sqrt());
    // Counted and kinematic agree with each other within their intervals.
    let (g, kin) = (ci(&k, "gamma_m3_s"), ci(&k, "kinematic_gamma_m3_s"));
    assert!(g[0] <= kin[1] && kin[0] <= g[1], "{g:?} vs {kin:?}");
    assert!((num(&k, "kinetic_theory_gamma_m3_s") / want - 1.0).abs() < 1e-12);
    // The case's own box: the rate is the run's collision frequency.
    let n = 20000.0 / 8e-9;
    let rate = 0.5 * n * n * num(&k, "gamma_m3_s");
    assert!((num(&k, "rate_at_case_density_per_m3_s") / rate - 1.0).abs() < 1e-12);
}

#[test]
fn still_ghosts_placed_uniformly_have_g_one() {
    // Frozen in place: every sample is the same configuration, so only the
    // groups of pairs see its noise (the time batches are all alike).
    let c = case(
        "cases/paper/baseline.toml",
        &[
            "motion.model=\"still\"",
            "particles.count=100000",
            "collision.ghost=true",
            "particles.placement=\"poisson\"",
            "run.end_time_s=1e-4",
            "kernel.shell_width_over_r=0.25",
        ],
    );
    let k = kernel_of(&c, 2);
    assert_eq!(num(&k, "contacts"), 0.0);
    inside(&k, "g_contact", 1.0);
    assert_eq!(num(&k, "kinematic_gamma_m3_s"), 0.0);
}

#[test]
fn two_sizes_give_each_size_pair_its_kernel() {
    let k = kernel_of(
        &ballistic(&[
            "particles.count=12000",
            "particles.second.count=8000",
            "particles.second.diameter_m=2e-5",
        ]),
        2,
    );
    let pairs = k["pairs"].as_array().expect("kernel.pairs");
    assert_eq!(pairs.len(), 3);
    let sigma = 0.1;
    let mut rate = 0.0;
    for p in pairs {
        let (d1, d2) = (num(p, "diameter_1_m"), num(p, "diameter_2_m"));
        let big_r = 0.5 * (d1 + d2);
        assert!((num(p, "contact_distance_m") - big_r).abs() < 1e-18);
        let want = PI * big_r * big_r * 4.0 * sigma / PI.sqrt();
        eprintln!("pair {d1:e} {d2:e}:");
        inside(p, "gamma_m3_s", want);
        inside(p, "kinematic_gamma_m3_s", want);
        inside(p, "g_contact", 1.0);
        let (n1, n2) = (num(p, "count_1"), num(p, "count_2"));
        let pair_count = if d1 == d2 {
            0.5 * n1 * (n1 - 1.0)
        } else {
            n1 * n2
        };
        assert_eq!(num(p, "pair_count"), pair_count);
        rate += num(p, "rate_at_case_density_per_m3_s");
    }
    assert_eq!(pairs[0]["diameter_1_m"], 1e-5);
    assert_eq!(pairs[1]["diameter_2_m"], 2e-5);
    assert_eq!(pairs[2]["diameter_1_m"], 2e-5);
    // Pooled: every contact, every pair, and the rate the sum of the pairs'.
    let contacts: f64 = pairs.iter().map(|p| num(p, "contacts")).sum();
    assert_eq!(num(&k, "contacts"), contacts);
    assert_eq!(num(&k, "pair_count"), 0.5 * 20000.0 * 19999.0);
    assert!((num(&k, "rate_at_case_density_per_m3_s") / rate - 1.0).abs() < 1e-12);
}

#[test]
fn the_block_is_the_same_for_one_and_three_threads() {
    // Langevin ghosts at the baseline, ballistic ghosts of two sizes, and
    // correlated ghosts of 20 um.
    let langevin = case(
        "cases/paper/baseline.toml",
        &[
            "collision.ghost=true",
            "particles.placement=\"poisson\"",
            "particles.count=20000",
            "run.end_time_s=1e-4",
            "kernel.sample_interval_s=2e-5",
        ],
    );
    let two = ballistic(&[
        "particles.second.count=3000",
        "particles.second.diameter_m=2e-5",
    ]);
    let correlated = case(
        "cases/paper/baseline.toml",
        &[
            "motion.model=\"correlated\"",
            "collision.ghost=true",
            "particles.placement=\"poisson\"",
            "particles.count=20000",
            "particles.diameter_m=2e-5",
            "run.dt_s=1e-4",
            "run.end_time_s=2e-3",
            "kernel.shell_width_over_r=0.25",
        ],
    );
    for c in [langevin, two, correlated] {
        let (one, three) = (kernel_of(&c, 1), kernel_of(&c, 3));
        assert!(num(&one, "shell_pairs_sampled") > 0.0, "{one}");
        assert_eq!(one, three);
    }
}

#[test]
fn a_window_counts_from_its_start() {
    let c = ballistic(&["kernel.start_time_s=1e-3", "kernel.sample_interval_s=2e-5"]);
    let r = run_case(&c, 2);
    let k = sootpath::output::run_dir::summary(&r)["kernel"].clone();
    let late = r.sim.events.iter().filter(|e| e.time >= 1e-3).count() as f64;
    assert!(late < r.sim.events.len() as f64);
    assert_eq!(num(&k, "contacts"), late);
    assert_eq!(num(&k, "samples"), 51.0);
    assert!((num(&k, "window_s") - 1e-3).abs() < 1e-15);
    inside(&k, "gamma_m3_s", kinetic(1e-5, 0.1));
}

#[test]
fn runs_that_are_not_ghost_runs_have_no_block() {
    let c = case(KINETIC_CASE, &["run.end_time_s=1e-4"]);
    let s = sootpath::output::run_dir::summary(&run_case(&c, 2));
    assert!(s.get("kernel").is_none(), "{}", s["kernel"]);
}

#[test]
fn bad_kernel_keys_are_refused_by_name() {
    let file = common::repo(KINETIC_CASE);
    let ghost = ["collision.ghost=true", "particles.placement=\"poisson\""];
    for (extra, key, value, expected) in [
        (
            vec!["kernel.shell_width_over_r=0.02"],
            "kernel",
            "(a table)",
            "collision.ghost = true",
        ),
        (
            [&ghost[..], &["kernel.shell_width_over_r=0"]].concat(),
            "kernel.shell_width_over_r",
            "0",
            "0 < dR/R <= 0.25",
        ),
        (
            [&ghost[..], &["kernel.shell_width_over_r=0.5"]].concat(),
            "kernel.shell_width_over_r",
            "0.5",
            "0 < dR/R <= 0.25",
        ),
        (
            [&ghost[..], &["kernel.sample_interval_s=1e-6"]].concat(),
            "kernel.sample_interval_s",
            "1e-6",
            "at least run.dt_s",
        ),
        (
            [&ghost[..], &["kernel.sample_interval_s=-1"]].concat(),
            "kernel.sample_interval_s",
            "-1",
            "0 (every step)",
        ),
        (
            [&ghost[..], &["kernel.sample_interval_s=8e-4"]].concat(),
            "kernel.sample_interval_s",
            "8e-4",
            "at least two samples",
        ),
        (
            [&ghost[..], &["kernel.start_time_s=1e-3"]].concat(),
            "kernel.start_time_s",
            "0.001",
            "two steps below run.end_time_s",
        ),
        (
            [&ghost[..], &["kernel.number_density_per_m3=-5"]].concat(),
            "kernel.number_density_per_m3",
            "-5",
            "positive finite number density",
        ),
        (
            [
                &ghost[..],
                &[
                    "collision.detection=\"stochastic\"",
                    "kernel.start_time_s=0",
                ],
            ]
            .concat(),
            "kernel",
            "(a table)",
            "\"trajectory\" detection only",
        ),
    ] {
        let o: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        let e = Case::load(&file, &o)
            .expect_err(&format!("{extra:?} accepted"))
            .to_string();
        eprintln!("{e}");
        assert!(e.contains("kinetic-theory/case.toml"), "{e}");
        assert!(e.contains(&format!("key `{key}`")), "{e}");
        assert!(e.contains(&format!("value {value} is invalid")), "{e}");
        assert!(e.contains(expected), "{e}");
    }
    // An unknown key is refused by its name too.
    let o = vec!["kernel.shell_width=0.1".to_string()];
    let e = Case::load(&file, &o).unwrap_err().to_string();
    assert!(
        e.contains("shell_width") && e.contains("unknown field"),
        "{e}"
    );
}

/// Ghost tracers in a 16^3 dns box: the block is there, the same for 1 and
/// 3 threads, and the same after a checkpoint and resume.
#[test]
fn a_dns_kernel_is_the_same_for_any_thread_count_and_after_a_resume() {
    let c = case(
        "cases/paper/baseline.toml",
        &[
            "motion.model=\"dns\"",
            "motion.dns.grid=16",
            "motion.dns.spin_up_eddy_times=0.5",
            "motion.tracer=true",
            "particles.count=5000",
            "particles.diameter_m=1e-4",
            "domain.edge_m=0.02",
            "particles.placement=\"poisson\"",
            "collision.ghost=true",
            "run.dt_s=1e-3",
            "run.end_time_s=0.02",
            "run.checkpoint_interval_s=4e-3",
            "kernel.shell_width_over_r=0.25",
            "kernel.start_time_s=5e-3",
        ],
    );
    let one = kernel_of(&c, 1);
    assert!(num(&one, "shell_pairs_sampled") > 0.0, "{one}");
    assert!(num(&one, "contacts") > 0.0, "{one}");
    assert_eq!(one, kernel_of(&c, 3));
    let (_, resumed) = interrupted_and_resumed(&c, 11);
    let k = sootpath::output::run_dir::summary(&resumed)["kernel"].clone();
    assert_eq!(k, one);
}

/// validation/dns/kernel-32.md: `correlated` falls behind dns above St 0.05,
/// so a case with inertia beyond it is warned about; tracers and the
/// paper's 5 um particles (St 0.008) are not.
#[test]
fn correlated_warns_where_inertia_takes_it_away_from_dns() {
    let warnings = |extra: &[&str]| {
        let mut o = vec!["motion.model=\"correlated\""];
        o.extend_from_slice(extra);
        sootpath::run::resolve(&case("cases/paper/baseline.toml", &o))
            .unwrap()
            .warnings
    };
    let inertia = |w: &[String]| w.iter().any(|s| s.contains("St = tau_p/tau_eta"));
    let heavy = warnings(&[
        "particles.diameter_m=1e-4",
        "particles.count=100",
        "domain.edge_m=2e-3",
        "particles.density_kg_m3=143",
    ]);
    assert!(inertia(&heavy), "{heavy:?}");
    assert!(
        heavy.iter().any(|s| s.contains("St = tau_p/tau_eta = 0.2")),
        "{heavy:?}"
    );
    assert!(!inertia(&warnings(&[])));
    assert!(!inertia(&warnings(&[
        "particles.diameter_m=1e-4",
        "particles.count=100",
        "domain.edge_m=2e-3",
        "motion.tracer=true"
    ])));
}

/// Ghost runs where a kernel per size pair has no meaning say why instead.
#[test]
fn ghost_runs_without_a_kernel_say_why() {
    let note = |extra: &[&str]| {
        let mut o = vec![
            "collision.ghost=true",
            "particles.placement=\"poisson\"",
            "domain.edge_m=2e-3",
            "run.end_time_s=1e-4",
        ];
        o.extend_from_slice(extra);
        let k = kernel_of(&case(KINETIC_CASE, &o), 2);
        assert!(k.get("gamma_m3_s").is_none(), "{k}");
        k["note"].as_str().unwrap().to_string()
    };
    let n = note(&["collision.detection=\"stochastic\""]);
    assert!(n.contains("trajectory detection only"), "{n}");
    let n = note(&["kernel.start_time_s=5e-5", "run.stop_at_collisions=1"]);
    assert!(n.contains("before its window began"), "{n}");
    let n = note(&[
        "particles.size_distribution=\"lognormal\"",
        "particles.geometric_std=1.3",
    ]);
    assert!(n.contains("distinct initial diameters"), "{n}");
}
