//! Uncertainty in sweeps (docs/model.md section 7): stats.csv pools every
//! count and frequency over a point's runs, runs without collisions
//! included, with its 95 % interval, standard error and run count; points
//! with few collisions are warned about.

mod common;
use common::read_csv;
use sootpath::physics::uncertainty::{poisson_ci95, wilson_ci95};
use sootpath::study::sweep::{self, pool_rate, pool_ratio, Sweep, SweepControl};
use std::path::Path;

fn write_sweep(dir: &Path, body: &str) -> std::path::PathBuf {
    let path = dir.join("sweep.toml");
    let base = common::repo("cases/paper/baseline.toml");
    std::fs::write(
        &path,
        format!("base = {:?}\n{body}", base.display().to_string()),
    )
    .unwrap();
    path
}

fn control(threads: usize) -> SweepControl<'static> {
    let mut c = SweepControl::new(threads);
    c.quiet = true;
    c
}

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
    sweep::run_sweep(&s, &out, &control(2)).unwrap();
    let rows = sweep::collect(&s, &out).unwrap();
    sweep::write_tables(&s, &rows, &out).unwrap();
    let results = read_csv(&out.join("results.csv"));
    let stats = read_csv(&out.join("stats.csv"));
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
        assert!(close(num(st, "collisions_pooled"), total as f64 / 4.0));
        let [lo, hi] = poisson_ci95(total);
        assert!(close(num(st, "collisions_pooled_ci95_low"), lo / 4.0));
        assert!(close(num(st, "collisions_pooled_ci95_high"), hi / 4.0));
        let exposure: f64 = runs
            .iter()
            .map(|r| num(r, "domain_edge_m").powi(3) * num(r, "end_time_s"))
            .sum();
        assert!(close(
            num(st, "f_c_per_m3_s_pooled_ci95_high"),
            hi / exposure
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
