//! Collision and agglomeration rates over time (docs/model.md section 7):
//! per output interval (the rate columns of `timeseries.csv`) and over an
//! initial and a late window of whole output intervals (`summary.json`'s
//! `rates`), each with the exact Poisson 95 % interval of its count. Rates
//! are events per box volume per simulated time (m^-3 s^-1), as f_c is.

use crate::input::config::MotionModel;
use crate::physics::uncertainty::{poisson_ci95, wilson_ci95};
use crate::run::{RunResult, Sample};
use serde::Serialize;
use serde_json::{json, Value};

/// The initial window is [0, tau_eta]: the rate of the initial state,
/// before the field has turned over.
pub const INITIAL_END_TAU_ETA: f64 = 1.0;
/// The late window is [5 tau_eta, end]: well after the pair distribution
/// has had time to respond to the removal of colliding pairs.
pub const LATE_START_TAU_ETA: f64 = 5.0;

/// Output times are sums of steps and carry round-off: a time within this
/// relative distance of a window bound counts as on it.
const TIME_SLACK: f64 = 1e-9;

/// A rate and the exact Poisson 95 % interval of the count it comes from,
/// m^-3 s^-1: `count` events in a volume-time of `volume_time` m^3 s.
pub fn rate(count: u64, volume_time: f64) -> (f64, [f64; 2]) {
    let [lo, hi] = poisson_ci95(count);
    (
        count as f64 / volume_time,
        [lo / volume_time, hi / volume_time],
    )
}

/// One row of `timeseries.csv`: the sample and the rates of its interval
/// (empty on the first row, which closes no interval).
#[derive(Serialize)]
pub struct TimeseriesRow {
    time_s: f64,
    particles: usize,
    collisions_total: u64,
    agglomerations_total: u64,
    friction_total: u64,
    collisions_interval: u64,
    agglomerations_interval: u64,
    friction_interval: u64,
    mean_diameter_m: f64,
    max_diameter_m: f64,
    particle_velocity_variance_m2_s2: f64,
    collision_rate_per_m3_s: Option<f64>,
    collision_rate_per_m3_s_ci95_low: Option<f64>,
    collision_rate_per_m3_s_ci95_high: Option<f64>,
    agglomeration_rate_per_m3_s: Option<f64>,
    agglomeration_rate_per_m3_s_ci95_low: Option<f64>,
    agglomeration_rate_per_m3_s_ci95_high: Option<f64>,
}

/// The rows of `timeseries.csv` for the samples of a run in a box of
/// `volume_m3`.
pub fn timeseries_rows(
    samples: &[Sample],
    volume_m3: f64,
) -> impl Iterator<Item = TimeseriesRow> + '_ {
    samples.iter().enumerate().map(move |(k, s)| {
        let span = k.checked_sub(1).map(|j| s.time_s - samples[j].time_s);
        let of = |n: u64| span.map(|dt| rate(n, volume_m3 * dt));
        let c = of(s.collisions_interval);
        let a = of(s.agglomerations_interval);
        TimeseriesRow {
            time_s: s.time_s,
            particles: s.particles,
            collisions_total: s.collisions_total,
            agglomerations_total: s.agglomerations_total,
            friction_total: s.friction_total,
            collisions_interval: s.collisions_interval,
            agglomerations_interval: s.agglomerations_interval,
            friction_interval: s.friction_interval,
            mean_diameter_m: s.mean_diameter_m,
            max_diameter_m: s.max_diameter_m,
            particle_velocity_variance_m2_s2: s.particle_velocity_variance_m2_s2,
            collision_rate_per_m3_s: c.map(|r| r.0),
            collision_rate_per_m3_s_ci95_low: c.map(|r| r.1[0]),
            collision_rate_per_m3_s_ci95_high: c.map(|r| r.1[1]),
            agglomeration_rate_per_m3_s: a.map(|r| r.0),
            agglomeration_rate_per_m3_s_ci95_low: a.map(|r| r.1[0]),
            agglomeration_rate_per_m3_s_ci95_high: a.map(|r| r.1[1]),
        }
    })
}

/// A window of whole output intervals: from sample `from` to sample `to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub from: usize,
    pub to: usize,
}

/// [0, t_k] with t_k the last output time at or before tau_eta; or why
/// there is none.
pub fn initial_window(samples: &[Sample], tau_eta_s: f64) -> Result<Window, String> {
    let bound = INITIAL_END_TAU_ETA * tau_eta_s;
    let end = samples.last().map_or(0.0, |s| s.time_s);
    if end < bound * (1.0 - TIME_SLACK) {
        return Err(format!(
            "no initial rate: the run ends at {end} s, before tau_eta = {tau_eta_s:.4e} s"
        ));
    }
    match (1..samples.len())
        .rev()
        .find(|&k| samples[k].time_s <= bound * (1.0 + TIME_SLACK))
    {
        Some(to) => Ok(Window { from: 0, to }),
        None => Err(format!(
            "no initial rate: the first output interval ends at {} s, after tau_eta = {tau_eta_s:.4e} s, so \
             no whole output interval fits in [0, tau_eta]: expected output.interval_s <= tau_eta",
            samples.get(1).map_or(end, |s| s.time_s)
        )),
    }
}

/// [t_j, end] with t_j the first output time at or after 5 tau_eta; or why
/// there is none.
pub fn late_window(samples: &[Sample], tau_eta_s: f64) -> Result<Window, String> {
    let bound = LATE_START_TAU_ETA * tau_eta_s;
    let last = samples.len().saturating_sub(1);
    match samples
        .iter()
        .position(|s| s.time_s >= bound * (1.0 - TIME_SLACK))
    {
        Some(from) if from < last => Ok(Window { from, to: last }),
        _ => Err(format!(
            "no late rate: the run ends at {} s, with no whole output interval after 5 tau_eta = {bound:.4e} s",
            samples.last().map_or(0.0, |s| s.time_s)
        )),
    }
}

/// The late collision rate over the initial one, with its 95 % interval:
/// given the n = n1 + n2 collisions of both windows (lengths t1, t2),
/// n2 is binomial with p = rho t2 / (t1 + rho t2), rho the ratio of the
/// rates; the Wilson interval of p mapped through rho = p t1 / ((1 - p) t2).
/// None without initial collisions (no ratio).
pub fn ratio_ci95(n1: u64, t1: f64, n2: u64, t2: f64) -> Option<(f64, [f64; 2])> {
    if n1 == 0 {
        return None;
    }
    let [lo, hi] = wilson_ci95(n2, n1 + n2)?;
    let rho = |p: f64| p * t1 / ((1.0 - p) * t2);
    Some((n2 as f64 * t1 / (n1 as f64 * t2), [rho(lo), rho(hi)]))
}

/// For a `langevin` run, what its rates are: kinetic theory's, and how far
/// above Saffman-Turner's that is for its initial state (docs/model.md
/// section 9); `None` for the other models.
pub fn langevin_note(r: &RunResult) -> Option<String> {
    if r.case.motion.model != MotionModel::Langevin {
        return None;
    }
    let th = &r.resolved.theory;
    Some(format!(
        "motion.model = \"langevin\" gives every particle its own fluid velocity, independent of its \
         neighbours', so its collision rates follow kinetic theory, here {} times Saffman-Turner's \
         (theory.kinetic_collisions over theory.saffman_turner_collisions); turbulence that moves \
         near neighbours together gives rates nearer Saffman-Turner's: see docs/model.md section 9 \
         and motion.model = \"correlated\"",
        significant(th.kinetic_collisions / th.saffman_turner_collisions, 2)
    ))
}

/// `x` rounded to `digits` significant figures.
pub fn significant(x: f64, digits: i32) -> f64 {
    if !(x.is_finite() && x != 0.0) {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// `summary.json`'s `rates`.
pub fn summary_rates(r: &RunResult) -> Value {
    let volume = r.case.domain.edge_m.powi(3);
    let tau = r.resolved.turbulence.kolmogorov_time_s;
    // The theory counts are for the run's nominal length, steps x dt.
    let theory_time = r.case.steps() as f64 * r.case.run.dt_s;
    let st = r.resolved.theory.saffman_turner_collisions / (volume * theory_time);
    let s = &r.samples;
    let mut notes = vec![
        format!(
            "rates per box volume per simulated time (m^-3 s^-1) over windows of whole output intervals: \
             initial [0, t] with t the last output time <= tau_eta, late [t, end] with t the first output \
             time >= {LATE_START_TAU_ETA} tau_eta; intervals are exact Poisson 95 % (Garwood)"
        ),
        "f_c_over_saffman_turner: against theory.saffman_turner_collisions as a rate, evaluated for the \
         initial state (sizes and number), in both windows; the late value therefore holds the growth of \
         (r_i + r_j)^3 and the fall in number as well as any change of the pair statistics"
            .to_string(),
    ];
    let mut out = serde_json::Map::new();
    out.insert("tau_eta_s".into(), json!(tau));
    out.insert("saffman_turner_f_c_per_m3_s".into(), json!(st));
    let mut windows = [None, None];
    for (k, (name, window)) in [
        ("initial", initial_window(s, tau)),
        ("late", late_window(s, tau)),
    ]
    .into_iter()
    .enumerate()
    {
        let mut put = |key: &str, v: Value| {
            out.insert(format!("{name}_{key}"), v);
        };
        match window {
            Ok(w) => {
                let (a, b) = (&s[w.from], &s[w.to]);
                let span = b.time_s - a.time_s;
                let nc = b.collisions_total - a.collisions_total;
                let na = b.agglomerations_total - a.agglomerations_total;
                let (fc, fc_ci) = rate(nc, volume * span);
                let (fa, fa_ci) = rate(na, volume * span);
                put("window_s", json!([a.time_s, b.time_s]));
                put("collisions", json!(nc));
                put("agglomerations", json!(na));
                put("f_c_per_m3_s", json!(fc));
                put("f_c_per_m3_s_ci95", json!(fc_ci));
                put("f_a_per_m3_s", json!(fa));
                put("f_a_per_m3_s_ci95", json!(fa_ci));
                put("f_c_over_saffman_turner", json!(fc / st));
                put(
                    "f_c_over_saffman_turner_ci95",
                    json!([fc_ci[0] / st, fc_ci[1] / st]),
                );
                windows[k] = Some((nc, span));
            }
            Err(note) => {
                for key in [
                    "window_s",
                    "collisions",
                    "agglomerations",
                    "f_c_per_m3_s",
                    "f_c_per_m3_s_ci95",
                    "f_a_per_m3_s",
                    "f_a_per_m3_s_ci95",
                    "f_c_over_saffman_turner",
                    "f_c_over_saffman_turner_ci95",
                ] {
                    put(key, Value::Null);
                }
                notes.push(note);
            }
        }
    }
    let ratio = match windows {
        [Some((n1, t1)), Some((n2, t2))] => {
            let r = ratio_ci95(n1, t1, n2, t2);
            if r.is_none() {
                notes.push("no late_over_initial: no collisions in the initial window".into());
            }
            r
        }
        _ => {
            notes.push("no late_over_initial: it needs both windows".into());
            None
        }
    };
    out.insert("late_over_initial".into(), json!(ratio.map(|r| r.0)));
    out.insert("late_over_initial_ci95".into(), json!(ratio.map(|r| r.1)));
    notes.push(
        "late_over_initial: late f_c over initial f_c; its interval is conditional on the two windows' \
         total count (the late count binomial), the Wilson interval of that proportion"
            .into(),
    );
    out.insert("notes".into(), json!(notes));
    Value::Object(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(times: &[f64]) -> Vec<Sample> {
        times
            .iter()
            .enumerate()
            .map(|(k, &t)| Sample {
                time_s: t,
                particles: 100 - k,
                collisions_total: 3 * k as u64,
                agglomerations_total: 2 * k as u64,
                friction_total: k as u64,
                collisions_interval: 3,
                agglomerations_interval: 2,
                friction_interval: 1,
                mean_diameter_m: 5e-6,
                max_diameter_m: 6e-6,
                particle_velocity_variance_m2_s2: 1e-2,
            })
            .collect()
    }

    #[test]
    fn windows_are_whole_output_intervals() {
        // Output every 0.7 of tau_eta = 1: initial [0, 0.7], late [5.6, end].
        let times: Vec<f64> = (0..=10).map(|k| 0.7 * k as f64).collect();
        let s = samples(&times);
        assert_eq!(initial_window(&s, 1.0), Ok(Window { from: 0, to: 1 }));
        assert_eq!(late_window(&s, 1.0), Ok(Window { from: 8, to: 10 }));
        // A bound met within round-off: tau_eta = 0.7 ends the initial window
        // at sample 1 and puts the late start at 3.5 = sample 5.
        let tau = 0.7 * (1.0 + 1e-12);
        assert_eq!(initial_window(&s, tau).unwrap().to, 1);
        assert_eq!(late_window(&s, tau).unwrap().from, 5);
    }

    #[test]
    fn a_run_too_short_for_a_window_has_none() {
        let s = samples(&[0.0, 0.25, 0.5, 0.75]);
        let e = initial_window(&s, 1.0).unwrap_err();
        assert!(e.contains("before tau_eta"), "{e}");
        assert!(late_window(&s, 1.0).unwrap_err().contains("5 tau_eta"));
        // Long enough, but the first output interval overshoots tau_eta.
        let s = samples(&[0.0, 1.5, 3.0]);
        let e = initial_window(&s, 1.0).unwrap_err();
        assert!(e.contains("output.interval_s"), "{e}");
        // The last output time is the first after 5 tau_eta: no interval follows it.
        let s = samples(&[0.0, 2.5, 5.0]);
        assert!(late_window(&s, 1.0).is_err());
    }

    #[test]
    fn rate_ratio_interval() {
        // Equal counts n = 400 in equal windows: ratio 1, interval about 1 +- 1.96 sqrt(2/n).
        let (r, [lo, hi]) = ratio_ci95(400, 1.0, 400, 1.0).unwrap();
        assert_eq!(r, 1.0);
        let half = 1.959_963_984_540_054 * (2.0f64 / 400.0).sqrt();
        assert!(
            lo < 1.0 && hi > 1.0 && (hi - lo - 2.0 * half).abs() < 0.01,
            "{lo} {hi}"
        );
        // Window lengths enter as rates: the late window 4 times as long.
        let (r, [lo, hi]) = ratio_ci95(100, 1.0, 400, 4.0).unwrap();
        assert!((r - 1.0).abs() < 1e-12 && lo < 1.0 && hi > 1.0);
        assert_eq!(ratio_ci95(0, 1.0, 5, 1.0), None);
    }
}
