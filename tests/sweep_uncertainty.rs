//! Uncertainty in sweeps (docs/model.md section 7): stats.csv pools every
//! count and frequency over a point's runs, runs without collisions
//! included, with its 95 % interval, standard error and run count; points
//! with few collisions are warned about.

mod common;
use common::{quiet_sweep as control, read_csv, sweep_tables, write_sweep};
use sootpath::physics::uncertainty::{poisson_ci95, widened_ci95, wilson_ci95};
use sootpath::study::sweep::{self, pool_rate, pool_ratio, Sweep};
use std::path::Path;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1e-300)
}

#[test]
fn pooling_by_hand() {
    // 0, 1 and 2 collisions in three runs of the same length: 3 in all,
    // 1 per run; the exact interval of 3 is [0.618672, 8.767273]
    // (chi-square quantiles, SciPy), per run a third of it.
    let (v, [lo, hi]) = pool_rate(&[0, 1, 2], &[1.0; 3]).unwrap();
    assert_eq!(v, 1.0);
    assert!(
        (lo - 0.206_224_04).abs() < 1e-6 && (hi - 2.922_424_36).abs() < 1e-6,
        "{lo} {hi}"
    );
    // Unequal exposures (a run stopped early): 2 + 4 events over 1 + 2, so 2 per
    // unit, interval of 6 over 3: [0.733965, 4.353158].
    let (v, [lo, hi]) = pool_rate(&[2, 4], &[1.0, 2.0]).unwrap();
    assert_eq!(v, 2.0);
    assert!(
        (lo - 0.733_964_75).abs() < 1e-6 && (hi - 4.353_158_01).abs() < 1e-6,
        "{lo} {hi}"
    );
    // Runs that scatter far more than counting noise (80-140 about 100: Pearson's
    // phi = 4200 / 100 / 6 = 7, beyond chi-square's 12.59 / 6 at 5 %): the
    // Poisson interval of the total is widened by 7^1/2 t_6 / z = 3.303 a side.
    let counts = [80, 120, 90, 110, 100, 60, 140];
    let (v, [lo, hi]) = pool_rate(&counts, &[1.0; 7]).unwrap();
    let [plo, phi] = poisson_ci95(700).map(|x| x / 7.0);
    let f = 7f64.sqrt() * 2.447 / 1.959_963_984_540_054;
    assert_eq!(v, 100.0);
    assert!(
        (lo - (100.0 - f * (100.0 - plo))).abs() < 1e-9
            && (hi - (100.0 + f * (phi - 100.0))).abs() < 1e-9,
        "{lo} {hi}"
    );
    assert!(lo < 80.0 && hi > 120.0, "{lo} {hi}");
    // No runs: nothing to pool.
    assert_eq!(pool_rate(&[], &[]), None);
    // f_a/f_c: 0 + 1 + 1 agglomerations of 0 + 1 + 2 collisions: 2/3, Wilson
    // [0.207660, 0.938508]; the run without collisions neither counts as 0 nor 1.
    let (p, [lo, hi]) = pool_ratio(&[0, 1, 1], &[0, 1, 2]).unwrap();
    assert!((p - 2.0 / 3.0).abs() < 1e-15);
    assert!(
        (lo - 0.207_659_60).abs() < 1e-6 && (hi - 0.938_508_06).abs() < 1e-6,
        "{lo} {hi}"
    );
    // No collision in any run: undefined.
    assert_eq!(pool_ratio(&[0, 0], &[0, 0]), None);
}

#[test]
fn stats_count_runs_without_collisions() {
    let dir = tempfile::tempdir().unwrap();
    // 10 steps: 200 particles never collide, 1500 collide in some runs only.
    let path = write_sweep(
        dir.path(),
        r#"set = ["run.end_time_s=5e-5", "output.interval_s=2.5e-5"]
mode = "product"
replicates = 4
[vary]
"particles.count" = [200, 1500]
[[figure]]
name = "freq"
kind = "frequencies"
x = "particles.count"
"#,
    );
    let s = Sweep::load(&path, &[]).unwrap();
    let out = dir.path().join("out");
    let (rows, results, stats) = sweep_tables(&s, &out);
    assert_eq!(stats.len(), 2);
    let num = |r: &std::collections::HashMap<String, String>, k: &str| -> f64 {
        r[k].parse().unwrap_or_else(|_| panic!("{k} = {:?}", r[k]))
    };
    for st in &stats {
        let runs: Vec<_> = results
            .iter()
            .filter(|r| r["point"] == st["point"])
            .collect();
        assert_eq!(runs.len(), 4);
        let coll: Vec<u64> = runs.iter().map(|r| num(r, "collisions") as u64).collect();
        let agg: Vec<u64> = runs
            .iter()
            .map(|r| num(r, "agglomerations") as u64)
            .collect();
        let total: u64 = coll.iter().sum();
        let with = coll.iter().filter(|&&c| c > 0).count();
        assert!(coll.contains(&0), "{}: {coll:?}", st["point"]);
        // Every run counts, those without collisions too.
        assert_eq!(st["runs_ok"], "4");
        assert_eq!(st["collisions_n"], "4");
        assert_eq!(st["f_c_per_m3_s_n"], "4");
        let mean = total as f64 / 4.0;
        assert!(close(num(st, "collisions_pooled"), mean));
        // The exact Poisson interval of the total, widened where the four
        // runs scatter more than Poisson counts (Pearson's dispersion).
        let phi = coll
            .iter()
            .map(|&c| (c as f64 - mean).powi(2) / mean)
            .sum::<f64>()
            / 3.0;
        if total > 0 {
            assert!(close(num(st, "collisions_dispersion"), phi));
            assert!(close(num(st, "f_c_per_m3_s_dispersion"), phi));
        } else {
            assert_eq!(st["collisions_dispersion"], "");
        }
        let [lo, hi] = poisson_ci95(total);
        let [lo, hi] = widened_ci95(mean, [lo / 4.0, hi / 4.0], (total > 0).then_some(phi), 4);
        assert!(close(num(st, "collisions_pooled_ci95_low"), lo));
        assert!(close(num(st, "collisions_pooled_ci95_high"), hi));
        let exposure: f64 = runs
            .iter()
            .map(|r| num(r, "domain_edge_m").powi(3) * num(r, "end_time_s"))
            .sum();
        assert!(close(
            num(st, "f_c_per_m3_s_pooled_ci95_high"),
            hi * 4.0 / exposure
        ));
        let (_, sd) = sweep::mean_std(&coll.iter().map(|&c| c as f64).collect::<Vec<_>>());
        assert!(close(num(st, "collisions_stderr"), sd / 2.0));
        // f_a/f_c: from the runs that had a collision, the pooled value over
        // all; empty where no run had one.
        assert_eq!(st["f_a_over_f_c_n"], with.to_string());
        match wilson_ci95(agg.iter().sum(), total) {
            None => {
                assert_eq!(st["point"], "particles.count=200");
                for k in [
                    "mean",
                    "std",
                    "stderr",
                    "pooled",
                    "pooled_ci95_low",
                    "pooled_ci95_high",
                ] {
                    assert_eq!(st[&format!("f_a_over_f_c_{k}")], "", "f_a_over_f_c_{k}");
                }
                assert!(
                    st["warning"].contains("no collision over 4 runs"),
                    "{}",
                    st["warning"]
                );
            }
            Some([lo, hi]) => {
                assert!(with > 0 && with < 4, "{coll:?}");
                assert!(close(num(st, "f_a_over_f_c_pooled_ci95_low"), lo));
                assert!(close(num(st, "f_a_over_f_c_pooled_ci95_high"), hi));
                assert!(
                    st["warning"].contains(&format!("only {total} collision")),
                    "{}",
                    st["warning"]
                );
            }
        }
        assert!(st["warning"].contains("more seeds"), "{}", st["warning"]);
    }
    // The figure says the points are pooled intervals and are imprecise.
    let plotted = sootpath::study::plot::draw_figures(&s, &rows, &out).unwrap();
    let svg = std::fs::read_to_string(
        plotted
            .iter()
            .find(|p| p.extension().unwrap() == "svg")
            .unwrap(),
    )
    .unwrap();
    assert!(svg.contains("exact Poisson of the total count"));
    assert!(svg.contains("2 points with fewer than 30 collisions"));
}

/// results.csv without its wall-time column (the one number a rerun changes).
fn results_without_wall_time(out: &Path) -> Vec<Vec<(String, String)>> {
    read_csv(&out.join("results.csv"))
        .into_iter()
        .map(|r| {
            let mut v: Vec<(String, String)> =
                r.into_iter().filter(|(k, _)| k != "wall_time_s").collect();
            v.sort();
            v
        })
        .collect()
}

#[test]
fn adaptive_replicates_reach_the_target_or_the_maximum() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(
        dir.path(),
        r#"set = ["run.end_time_s=5e-5", "output.interval_s=2.5e-5"]
replicates = 2
target_relative_ci = 0.2
max_replicates = 12
mode = "product"
[vary]
"particles.count" = [3000, 8000]
"#,
    );
    let s = Sweep::load(&path, &[]).unwrap();
    // Every replicate a point may get is a case, in replicate order.
    assert_eq!(s.cases.len(), 24);
    let out = dir.path().join("out");
    let o = sweep::run_sweep(&s, &out, &control(2)).unwrap();
    let rows = sweep::collect(&s, &out).unwrap();
    assert_eq!(o.ran, rows.len());
    assert!(rows.iter().all(|r| r.status == sweep::Status::Ok));
    sweep::write_tables(&s, &rows, &out).unwrap();
    let results = read_csv(&out.join("results.csv"));
    let stats = read_csv(&out.join("stats.csv"));
    // 20 % on f_c takes 102 collisions (the exact interval).
    assert_eq!(
        sootpath::physics::uncertainty::count_for_relative_ci(0.2),
        102
    );
    for st in &stats {
        let runs: Vec<_> = results
            .iter()
            .filter(|r| r["point"] == st["point"])
            .collect();
        let n = runs.len();
        assert_eq!(st["runs_ok"], n.to_string());
        // The first n seeds, base_seed + r.
        let seeds: Vec<u64> = runs.iter().map(|r| r["seed"].parse().unwrap()).collect();
        assert_eq!(seeds, (1..=n as u64).collect::<Vec<_>>());
        let coll: Vec<u64> = runs
            .iter()
            .map(|r| r["collisions"].parse::<f64>().unwrap() as u64)
            .collect();
        let total: u64 = coll.iter().sum();
        let first_two: u64 = coll[..2].iter().sum();
        // The first two runs were not enough: replicates were added.
        assert!(
            sootpath::physics::uncertainty::relative_half_width(first_two) > 0.2,
            "{}: {coll:?}",
            st["point"]
        );
        let [lo, hi] = poisson_ci95(total);
        let reached = (hi - lo) / (2.0 * total as f64);
        if n < 12 {
            assert!(reached <= 0.2, "{}: {n} runs, +-{reached}", st["point"]);
        } else {
            assert!(reached > 0.2, "{}: {coll:?}", st["point"]);
            assert!(
                st["warning"].contains("max_replicates = 12 reached"),
                "{}",
                st["warning"]
            );
        }
    }
    let sizes: Vec<usize> = stats
        .iter()
        .map(|st| st["runs_ok"].parse().unwrap())
        .collect();
    assert!(
        sizes.contains(&12) && sizes.iter().any(|&n| n < 12),
        "{sizes:?}"
    );
    // Rerun: nothing more to do.
    let again = sweep::run_sweep(&s, &out, &control(2)).unwrap();
    assert_eq!((again.ran, again.skipped), (0, rows.len()));
    // One thread, all cases one after the other: the same runs and results.
    let one = dir.path().join("one");
    let mut c = control(1);
    c.quiet = true;
    sweep::run_sweep(&s, &one, &c).unwrap();
    let rows1 = sweep::collect(&s, &one).unwrap();
    sweep::write_tables(&s, &rows1, &one).unwrap();
    assert_eq!(
        results_without_wall_time(&out),
        results_without_wall_time(&one)
    );
    // A job-array task cannot know which cases an adaptive sweep needs.
    let mut c = control(1);
    c.only = Some(0);
    let e = sweep::run_sweep(&s, &dir.path().join("array"), &c).unwrap_err();
    assert!(
        e.contains("--index 0") && e.contains("target_relative_ci"),
        "{e}"
    );
}

#[test]
fn adaptive_keys_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    for (body, expect) in [
        ("target_relative_ci = 0.03", "needs `max_replicates`"),
        (
            "max_replicates = 5",
            "applies only with `target_relative_ci`",
        ),
        (
            "target_relative_ci = 1.5\nmax_replicates = 5",
            "value 1.5 is invalid",
        ),
        (
            "target_relative_ci = 0\nmax_replicates = 5",
            "above 0 and below 1",
        ),
        (
            "replicates = 4\ntarget_relative_ci = 0.1\nmax_replicates = 3",
            "expected at least `replicates` = 4",
        ),
    ] {
        let path = write_sweep(
            dir.path(),
            &format!("{body}\n[vary]\n\"particles.count\" = [400]\n"),
        );
        let e = Sweep::load(&path, &[]).unwrap_err();
        assert!(
            e.contains("sweep.toml: key `") && e.contains(expect),
            "{body}: {e}"
        );
    }
}

#[test]
fn adaptive_rounds_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_sweep(
        dir.path(),
        "replicates = 2\ntarget_relative_ci = 0.2\nmax_replicates = 16\nmode = \"product\"\n\
         [vary]\n\"particles.count\" = [400, 500, 600, 700]\n",
    );
    let s = Sweep::load(&path, &[]).unwrap();
    assert_eq!(s.cases.len(), 64);
    let col = sweep::METRICS
        .iter()
        .position(|m| m.0 == "collisions")
        .unwrap();
    // Rows of finished runs with the given collisions per replicate (the
    // rest pending), point by point.
    let rows = |per_point: [&[u64]; 4]| -> Vec<sweep::Row> {
        s.cases
            .iter()
            .map(|c| {
                let done = per_point[c.index / 16].get(c.replicate as usize);
                let mut metrics = vec![f64::NAN; sweep::METRICS.len()];
                metrics[col] = done.map_or(f64::NAN, |&n| n as f64);
                sweep::Row {
                    case: c.index,
                    status: if done.is_some() {
                        sweep::Status::Ok
                    } else {
                        sweep::Status::Pending
                    },
                    metrics,
                    laminar: false,
                }
            })
            .collect()
    };
    let asked = |needed: &[bool]| -> Vec<usize> {
        (0..4)
            .map(|p| needed[16 * p..16 * (p + 1)].iter().filter(|&&b| b).count())
            .collect()
    };
    // Nothing run yet: the first two replicates of every point.
    assert_eq!(
        asked(&sweep::needed_cases(&s, &rows([&[], &[], &[], &[]]))),
        [2; 4]
    );
    // After the first round: 20 collisions -> 102 needed at 10 a run -> 11
    // runs; none -> twice as many; 120 -> +-18 %, done; 2 -> the maximum.
    let r = rows([&[10, 10], &[0, 0], &[60, 60], &[1, 1]]);
    assert_eq!(asked(&sweep::needed_cases(&s, &r)), [11, 4, 2, 16]);
    // A later round: the first point's 11 runs have 110 collisions, done.
    let r = rows([&[10; 11], &[0, 0, 3, 3], &[60, 60], &[1; 16]]);
    // The second point: 6 in 4 runs -> 102 * 4 / 6 = 68, at most 16.
    assert_eq!(asked(&sweep::needed_cases(&s, &r)), [11, 16, 2, 16]);
}
