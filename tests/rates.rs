//! Rates over time (docs/model.md section 7): the rate columns of
//! timeseries.csv, summary.json's `rates` windows, and `sootpath plot`.

mod common;
use common::read_csv;
use sootpath::physics::uncertainty::poisson_ci95;
use std::process::Command;

fn f(row: &std::collections::HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|e| panic!("{key} = {:?}: {e}", row[key]))
}

#[test]
fn interval_rates_sum_back_to_the_counts_with_poisson_intervals() {
    let case = common::merging_case(&[]);
    let r = common::run_case(&case, 2);
    let (_dir, out) = common::written(&r);
    let rows = read_csv(&out.join("timeseries.csv"));
    let volume = case.domain.edge_m.powi(3);
    // The first row closes no interval: no rate.
    for key in [
        "collision_rate_per_m3_s",
        "collision_rate_per_m3_s_ci95_low",
        "agglomeration_rate_per_m3_s_ci95_high",
    ] {
        assert_eq!(rows[0][key], "", "{key}");
    }
    let (mut collisions, mut agglomerations) = (0.0, 0.0);
    for w in rows.windows(2) {
        let span = f(&w[1], "time_s") - f(&w[0], "time_s");
        for (what, count, sum) in [
            ("collision", "collisions_interval", &mut collisions),
            (
                "agglomeration",
                "agglomerations_interval",
                &mut agglomerations,
            ),
        ] {
            let n: u64 = w[1][count].parse().unwrap();
            let key = format!("{what}_rate_per_m3_s");
            let events = f(&w[1], &key) * volume * span;
            assert!(
                (events - n as f64).abs() <= 1e-9 * (n as f64 + 1.0),
                "{key}: {events} against {n}"
            );
            *sum += events;
            let [lo, hi] = poisson_ci95(n);
            let low = f(&w[1], &format!("{key}_ci95_low")) * volume * span;
            let high = f(&w[1], &format!("{key}_ci95_high")) * volume * span;
            assert!(
                (low - lo).abs() <= 1e-9 * (lo + 1.0),
                "{key} low {low} against {lo}"
            );
            assert!(
                (high - hi).abs() <= 1e-9 * hi,
                "{key} high {high} against {hi}"
            );
        }
    }
    let c = r.sim.counts;
    assert!(c.collisions > 50 && c.agglomerations > 0 && c.agglomerations < c.collisions);
    assert!((collisions - c.collisions as f64).abs() < 1e-6 * c.collisions as f64);
    assert!((agglomerations - c.agglomerations as f64).abs() < 1e-6 * c.agglomerations as f64);

    // 5e-4 s is shorter than tau_eta (0.022 s): neither window, each with its note.
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rates = &s["rates"];
    for key in [
        "initial_f_c_per_m3_s",
        "initial_f_c_per_m3_s_ci95",
        "initial_window_s",
        "late_f_c_per_m3_s",
        "late_f_c_over_saffman_turner",
        "late_over_initial",
        "late_over_initial_ci95",
    ] {
        assert!(rates[key].is_null(), "{key} = {}", rates[key]);
    }
    let notes = rates["notes"].to_string();
    assert!(
        notes.contains("no initial rate: the run ends at"),
        "{notes}"
    );
    assert!(notes.contains("no late rate"), "{notes}");
}

#[test]
fn rate_windows_of_a_run_past_five_kolmogorov_times() {
    // Output every 7e-3 s, not a divisor of tau_eta = 0.02195 s nor of
    // 5 tau_eta = 0.1097 s: the windows are [0, 0.021] and [0.112, 0.12].
    let case = common::case(
        "cases/paper/baseline.toml",
        &[
            "particles.count=1000",
            "run.dt_s=5e-4",
            "run.end_time_s=0.12",
            "output.interval_s=7e-3",
            "output.write_events=false",
        ],
    );
    let r = common::run_case(&case, 2);
    let (_dir, out) = common::written(&r);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rates = &s["rates"];
    let tau = s["turbulence"]["kolmogorov_time_s"].as_f64().unwrap();
    assert_eq!(rates["tau_eta_s"].as_f64(), Some(tau));
    let rows = read_csv(&out.join("timeseries.csv"));
    let at = |t: f64| {
        rows.iter()
            .find(|row| (f(row, "time_s") - t).abs() < 1e-12)
            .unwrap_or_else(|| panic!("no output at {t}"))
    };
    let volume = case.domain.edge_m.powi(3);
    let st = rates["saffman_turner_f_c_per_m3_s"].as_f64().unwrap();
    let theory = s["theory"]["saffman_turner_collisions"].as_f64().unwrap();
    assert!((st - theory / (volume * 0.12)).abs() < 1e-9 * st);
    let mut counts = Vec::new();
    for (name, [a, b]) in [("initial", [0.0, 0.021]), ("late", [0.112, 0.12])] {
        let w = rates[format!("{name}_window_s")].as_array().unwrap();
        let (wa, wb) = (w[0].as_f64().unwrap(), w[1].as_f64().unwrap());
        assert!(
            (wa - a).abs() < 1e-12 && (wb - b).abs() < 1e-12,
            "{name}: {w:?}"
        );
        assert!(b <= tau || a >= 5.0 * tau);
        let n = at(b)["collisions_total"].parse::<u64>().unwrap()
            - at(a)["collisions_total"].parse::<u64>().unwrap();
        assert_eq!(rates[format!("{name}_collisions")].as_u64(), Some(n));
        let fc = rates[format!("{name}_f_c_per_m3_s")].as_f64().unwrap();
        assert!((fc - n as f64 / (volume * (b - a))).abs() < 1e-9 * fc);
        let ci = &rates[format!("{name}_f_c_per_m3_s_ci95")];
        let [lo, hi] = poisson_ci95(n);
        assert!((ci[1].as_f64().unwrap() - hi / (volume * (b - a))).abs() < 1e-9 * fc);
        assert!((ci[0].as_f64().unwrap() - lo / (volume * (b - a))).abs() < 1e-9 * fc);
        let ratio = rates[format!("{name}_f_c_over_saffman_turner")]
            .as_f64()
            .unwrap();
        assert!((ratio - fc / st).abs() < 1e-12 * ratio);
        counts.push((n, b - a));
    }
    let (n1, t1) = counts[0];
    let (n2, t2) = counts[1];
    assert!(n1 > 20 && n2 > 5, "{n1} {n2}");
    let ratio = rates["late_over_initial"].as_f64().unwrap();
    assert!((ratio - (n2 as f64 / t2) / (n1 as f64 / t1)).abs() < 1e-12 * ratio);
    let ci = rates["late_over_initial_ci95"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() < ratio && ratio < ci[1].as_f64().unwrap());
}

#[test]
fn plot_writes_the_figures_of_a_run_and_refuses_other_directories() {
    let case = common::merging_case(&["output.write_events=false"]);
    let r = common::run_case(&case, 2);
    let (dir, out) = common::written(&r);
    let plot = |dir: &std::path::Path| {
        Command::new(env!("CARGO_BIN_EXE_sootpath"))
            .arg("plot")
            .arg(dir)
            .output()
            .unwrap()
    };
    let o = plot(&out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["evolution", "size_distributions"] {
        let svg = std::fs::read_to_string(out.join(format!("figures/{name}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("</svg>") && svg.len() > 2_000);
        let png = std::fs::read(out.join(format!("figures/{name}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000);
    }
    let evolution = std::fs::read_to_string(out.join("figures/evolution.svg")).unwrap();
    assert!(evolution.contains("Poisson 95 %") && evolution.contains("N/N₀"));
    let sizes = std::fs::read_to_string(out.join("figures/size_distributions.svg")).unwrap();
    assert!(sizes.contains("t = 0 s") && sizes.contains("diameter d (μm)"));

    // A directory without a run's summary.json is refused, by name.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = plot(&empty);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("is not a run directory") && err.contains("summary.json"),
        "{err}"
    );
    assert!(!empty.join("figures").exists());
    // A summary.json that is not a run's: refused by the key it lacks.
    std::fs::write(empty.join("summary.json"), "{\"case\": {}}").unwrap();
    let o = plot(&empty);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no key `turbulence`"), "{err}");
}
