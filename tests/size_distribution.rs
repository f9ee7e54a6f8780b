//! Lognormal initial sizes (docs/model.md section 3): the drawn diameters
//! have the stated count median and geometric standard deviation, the size
//! outputs and theory numbers see them, and bad keys are named.

mod common;

use common::{case, run_case};
use sootpath::input::config::Case;

#[test]
fn lognormal_sizes_have_the_stated_median_and_geometric_std() {
    let (d50, sg): (f64, f64) = (4e-6, 1.5);
    let c = case(
        "cases/paper/baseline.toml",
        &[
            "particles.count=20000",
            "particles.diameter_m=4e-6",
            "particles.size_distribution=lognormal",
            "particles.geometric_std=1.5",
            "run.end_time_s=5e-6",
        ],
    );
    let r = run_case(&c, 2);
    let ln: Vec<f64> = r.initial_diameters.iter().map(|d| d.ln()).collect();
    let n = ln.len() as f64;
    let mean = ln.iter().sum::<f64>() / n;
    let sd = (ln.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // Standard errors of the mean and of the std of n normal draws.
    let (se_mean, se_sd) = (sg.ln() / n.sqrt(), sg.ln() / (2.0 * n).sqrt());
    assert!(
        (mean - d50.ln()).abs() < 4.0 * se_mean,
        "median {} vs {d50}",
        mean.exp()
    );
    assert!(
        (sd - sg.ln()).abs() < 4.0 * se_sd,
        "sigma_g {} vs {sg}",
        sd.exp()
    );
    // Volume is conserved and the distribution is wide at t = 0.
    let s = sootpath::output::run_dir::summary(&r);
    assert!(s["particles"]["volume_rel_error"].as_f64().unwrap().abs() < 1e-12);
    let expected_phi =
        20000.0 * std::f64::consts::PI / 6.0 * d50.powi(3) * (4.5 * sg.ln().powi(2)).exp() / 1e-9;
    let phi = s["particles"]["volume_fraction_initial"].as_f64().unwrap();
    assert!(
        (phi / expected_phi - 1.0).abs() < 0.05,
        "{phi} vs {expected_phi}"
    );
    assert!(r.snapshots[0].counts.iter().filter(|&&c| c > 0).count() > 40);
    // Polydispersity raises the kinetic-theory count: it grows with <(d1 + d2)^2>.
    let mono = sootpath::run::resolve(&case(
        "cases/paper/baseline.toml",
        &[
            "particles.count=20000",
            "particles.diameter_m=4e-6",
            "run.end_time_s=5e-6",
        ],
    ))
    .unwrap();
    let poly = sootpath::run::resolve(&c).unwrap();
    assert!(poly.theory.kinetic_collisions > 1.2 * mono.theory.kinetic_collisions);
}

#[test]
fn size_distribution_keys_are_checked() {
    let base = std::fs::read_to_string(common::repo("cases/paper/baseline.toml")).unwrap();
    let try_set = |set: &[&str]| {
        let o: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        Case::from_toml_str(&base, "baseline.toml", &o)
            .unwrap_err()
            .to_string()
    };
    let e = try_set(&["particles.size_distribution=lognormal"]);
    assert!(
        e.contains("particles.geometric_std") && e.contains("missing"),
        "{e}"
    );
    let e = try_set(&[
        "particles.size_distribution=lognormal",
        "particles.geometric_std=1.0",
    ]);
    assert!(
        e.contains("particles.geometric_std") && e.contains("1 < sigma_g"),
        "{e}"
    );
    let e = try_set(&["particles.geometric_std=1.4"]);
    assert!(e.contains("applies only"), "{e}");
    let e = try_set(&["particles.size_distribution=gamma"]);
    assert!(e.contains("size_distribution"), "{e}");
}

/// The bin edges and output times read back as the decimal multiples they
/// are (i * width, step * dt), in shortest form: the same edge has the same
/// text in every row, an upper edge is the next bin's lower edge, and a
/// time joins exactly across `size_distribution.csv` and `timeseries.csv`.
#[test]
fn size_edges_and_times_are_written_as_decimal_multiples() {
    let c = case(
        "cases/paper/baseline.toml",
        &[
            "particles.count=3000",
            "particles.size_distribution=lognormal",
            "particles.geometric_std=1.4",
            "run.dt_s=2.5e-6",
            "output.interval_s=7.5e-6",
            "run.end_time_s=4.5e-5",
            "output.size_bin_width_m=1e-7",
        ],
    );
    let r = run_case(&c, 2);
    let (_guard, dir) = common::written(&r);
    let sizes = common::read_csv(&dir.join("size_distribution.csv"));
    let series = common::read_csv(&dir.join("timeseries.csv"));
    // What a hand-typed decimal is: k tenths of a micrometre, k steps of dt.
    let tenths = |k: i64| format!("{:?}", k as f64 / 10.0);
    let mut edges_seen = 0;
    for (k, row) in sizes.iter().enumerate() {
        let lo: f64 = row["bin_lower_um"].parse().unwrap();
        let hi: f64 = row["bin_upper_um"].parse().unwrap();
        let i = (lo * 10.0).round() as i64;
        assert_eq!(row["bin_lower_um"], tenths(i), "row {k}");
        assert_eq!(row["bin_upper_um"], tenths(i + 1), "row {k}");
        assert!(hi > lo);
        if let Some(next) = sizes.get(k + 1).filter(|n| n["time_s"] == row["time_s"]) {
            assert_eq!(next["bin_lower_um"], row["bin_upper_um"], "row {k}");
        }
        edges_seen += 1;
    }
    assert!(edges_seen > 40, "only {edges_seen} rows");
    let mut times: Vec<String> = sizes.iter().map(|r| r["time_s"].clone()).collect();
    times.dedup();
    let series_times: Vec<String> = series.iter().map(|r| r["time_s"].clone()).collect();
    assert_eq!(times, series_times, "the two files' times join exactly");
    // Output times k * 7.5e-6 s: each the float nearest its decimal value,
    // written without noise digits (`0.0000225`, not `0.000022500000000000002`).
    let parsed: Vec<f64> = series_times.iter().map(|t| t.parse().unwrap()).collect();
    let expected: Vec<f64> = (0..=6)
        .map(|k| format!("{}e-7", 75 * k).parse().unwrap())
        .collect();
    assert_eq!(parsed, expected);
    assert!(
        series_times.iter().all(|t| t.len() <= 9),
        "{series_times:?}"
    );
}
