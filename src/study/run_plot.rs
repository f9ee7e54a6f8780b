//! `sootpath plot RUN_DIR`: figures of one finished run from its files, into
//! `RUN_DIR/figures/` (SVG and PNG, drawn by `plot`): how the population
//! evolves (N(t)/N0, the mean and largest diameter, the collision rate per
//! output interval with its Poisson interval) and the size distribution at
//! a few output times.

use crate::output::rates::rate;
use crate::study::plot::{number, render, small_multiples, Figure, Panel, Pt, Series, Style};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The columns of `timeseries.csv` the figures use (others are ignored).
#[derive(Deserialize)]
struct TimeRow {
    time_s: f64,
    particles: f64,
    collisions_interval: u64,
    agglomerations_interval: u64,
    mean_diameter_m: f64,
    max_diameter_m: f64,
}

/// A count column of `timeseries.csv`.
type CountColumn = fn(&TimeRow) -> u64;

/// One row of `size_distribution.csv`.
#[derive(Deserialize)]
struct SizeRow {
    time_s: f64,
    bin_lower_um: f64,
    bin_upper_um: f64,
    count: f64,
}

/// What the figures need of a run directory.
struct RunFiles {
    /// `summary.json`'s path, for messages.
    summary_path: PathBuf,
    summary: serde_json::Value,
    series: Vec<TimeRow>,
    sizes: Vec<SizeRow>,
}

/// Size distributions drawn: the first and last output times and this many
/// minus two between them, evenly spaced.
const SIZE_TIMES: usize = 4;

/// Rate points drawn at most: more output intervals are pooled, so that
/// the error bars stay apart.
const RATE_POINTS: usize = 40;

/// Panel size (inches) and resolution: three panels side by side fit a
/// landscape page at 120 dpi.
const PANEL_IN: (f64, f64) = (5.0, 4.2);
const DPI: f64 = 120.0;

fn read_csv<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Vec<T>, String> {
    let mut r =
        csv::Reader::from_path(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    r.deserialize()
        .collect::<Result<Vec<T>, _>>()
        .map_err(|e| format!("{}: {e}", path.display()))
}

fn load(dir: &Path) -> Result<RunFiles, String> {
    let summary_path = dir.join("summary.json");
    let text = std::fs::read_to_string(&summary_path).map_err(|e| {
        format!(
            "{} is not a run directory: cannot read {}: {e} (expected a directory written by \
             `sootpath run` or DIR/runs/<name> of a sweep)",
            dir.display(),
            summary_path.display()
        )
    })?;
    let summary: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not valid JSON: {e}", summary_path.display()))?;
    for key in ["case", "turbulence", "particles"] {
        if !summary[key].is_object() {
            return Err(format!(
                "{}: no key `{key}`: expected the summary.json of a sootpath run",
                summary_path.display()
            ));
        }
    }
    let series: Vec<TimeRow> = read_csv(&dir.join("timeseries.csv"))?;
    if series.len() < 2 {
        return Err(format!(
            "{}: {} rows, expected at least two output times",
            dir.join("timeseries.csv").display(),
            series.len()
        ));
    }
    let sizes = read_csv(&dir.join("size_distribution.csv"))?;
    Ok(RunFiles {
        summary_path,
        summary,
        series,
        sizes,
    })
}

/// A number of `summary.json` at `keys`, or an error naming the file and key.
fn num(f: &RunFiles, keys: &[&str]) -> Result<f64, String> {
    keys.iter()
        .fold(&f.summary, |v, k| &v[*k])
        .as_f64()
        .ok_or_else(|| {
            format!(
                "{}: key `{}` is missing or not a number: expected the summary.json of a sootpath run",
                f.summary_path.display(),
                keys.join(".")
            )
        })
}

fn line(label: &str, points: Vec<Pt>, k: usize) -> Series {
    Series {
        label: label.into(),
        points,
        style: Style::Line,
        colour: k,
        marker: k,
    }
}

/// "run <name>, seed S, <motion> motion": what identifies the run in a title.
fn run_name(s: &serde_json::Value) -> String {
    let case = &s["case"];
    format!(
        "{}, seed {}, {} motion",
        case["name"].as_str().unwrap_or("run"),
        case["run"]["seed"],
        case["motion"]["model"].as_str().unwrap_or("?")
    )
}

/// N(t)/N0, the mean and largest diameter, and the collision and
/// agglomeration rates per output interval, against time.
fn evolution(f: &RunFiles) -> Result<Figure, String> {
    let s = &f.summary;
    let edge = num(f, &["case", "domain", "edge_m"])?;
    let tau = num(f, &["turbulence", "kolmogorov_time_s"])?;
    let n0 = f.series[0].particles;
    let volume = edge.powi(3);
    let t = |r: &TimeRow| r.time_s;
    let mut number_panel = Panel::new("number of particles", "time t (s)", "N/N₀ (-)");
    number_panel.series.push(line(
        "",
        f.series
            .iter()
            .map(|r| Pt::new(t(r), r.particles / n0, f64::NAN))
            .collect(),
        0,
    ));
    let mut diameter = Panel::new("diameter", "time t (s)", "diameter (μm)");
    for (k, (label, d)) in [
        (
            "mean",
            (|r: &TimeRow| r.mean_diameter_m) as fn(&TimeRow) -> f64,
        ),
        ("largest", |r: &TimeRow| r.max_diameter_m),
    ]
    .into_iter()
    .enumerate()
    {
        let pts = f
            .series
            .iter()
            .map(|r| Pt::new(t(r), d(r) * 1e6, f64::NAN))
            .collect();
        diameter.series.push(line(label, pts, k));
    }
    let mut rates = Panel::new("rate per output interval", "time t (s)", "rate (m⁻³ s⁻¹)");
    rates.y_from_zero = true;
    // At most RATE_POINTS error bars: consecutive output intervals are pooled
    // (their counts add, the interval is that of the sum).
    let intervals = f.series.len() - 1;
    let pool = intervals.div_ceil(RATE_POINTS);
    let all_merge = f
        .series
        .iter()
        .all(|r| r.agglomerations_interval == r.collisions_interval);
    let kinds: &[(&str, CountColumn)] = if all_merge {
        &[("collisions (all merged)", |r| r.collisions_interval)]
    } else {
        &[
            ("collisions", |r| r.collisions_interval),
            ("agglomerations", |r| r.agglomerations_interval),
        ]
    };
    for (k, (label, n)) in kinds.iter().enumerate() {
        let pts = (0..intervals)
            .step_by(pool)
            .map(|from| {
                let to = (from + pool).min(intervals);
                let (a, b) = (&f.series[from], &f.series[to]);
                let count = f.series[from + 1..=to].iter().map(n).sum();
                let (value, band) = rate(count, volume * (b.time_s - a.time_s));
                // Drawn at the middle of the time its count belongs to.
                Pt::pooled(0.5 * (a.time_s + b.time_s), Some((value, band)))
            })
            .collect();
        rates.series.push(Series {
            marker: 2 * k,
            ..line(label, pts, k)
        });
    }
    let mut caption = vec![format!(
        "Error bars: exact (Garwood) Poisson 95 % intervals of the count in each {}, as a rate per box \
         volume ({} m³) and time, drawn at its middle. N and the diameters are the run's own values \
         (one realisation, no interval). N₀ = {n0}; Kolmogorov time τ = {} s.",
        if pool == 1 {
            "output interval".to_string()
        } else {
            format!("group of {pool} output intervals")
        },
        number(volume),
        number(tau)
    )];
    if let Some(st) = s["rates"]["saffman_turner_f_c_per_m3_s"].as_f64() {
        let ends = [f.series[0].time_s, f.series[f.series.len() - 1].time_s];
        rates.series.push(Series {
            label: "Saffman-Turner".into(),
            points: ends.iter().map(|&x| Pt::new(x, st, f64::NAN)).collect(),
            style: Style::Dashed,
            colour: 6,
            marker: 0,
        });
        caption.push(
            "Dashed: the Saffman-Turner collision rate of the initial state (summary.json rates.saffman_turner_f_c_per_m3_s)."
                .into(),
        );
    }
    Ok(Figure {
        title: format!("Population against time: {}", run_name(s)),
        panels: vec![number_panel, diameter, rates],
        columns: 3,
        caption,
        panel_in: PANEL_IN,
        dpi: DPI,
    })
}

/// The size distribution at up to `SIZE_TIMES` output times, as steps.
fn size_distributions(f: &RunFiles) -> Result<Figure, String> {
    let s = &f.summary;
    let tau = num(f, &["turbulence", "kolmogorov_time_s"])?;
    // Rows grouped by output time, in time order (the file is written so).
    let mut times: Vec<f64> = Vec::new();
    let mut bins: BTreeMap<usize, Vec<&SizeRow>> = BTreeMap::new();
    for r in &f.sizes {
        if times.last() != Some(&r.time_s) {
            times.push(r.time_s);
        }
        bins.entry(times.len() - 1).or_default().push(r);
    }
    if times.is_empty() {
        return Err(format!(
            "{}: no rows, expected the size distribution of every output time",
            f.summary_path
                .with_file_name("size_distribution.csv")
                .display()
        ));
    }
    let last = times.len() - 1;
    let mut chosen: Vec<usize> = (0..SIZE_TIMES)
        .map(|k| (k * last + (SIZE_TIMES - 1) / 2) / (SIZE_TIMES - 1))
        .collect();
    chosen.dedup();
    let width = f.sizes[0].bin_upper_um - f.sizes[0].bin_lower_um;
    let x_label = "diameter d (μm)";
    let y_label = format!("particles per {} μm bin", number(width));
    let series: Vec<Series> = chosen
        .iter()
        .enumerate()
        .map(|(k, &i)| Series {
            label: format!(
                "t = {} s ({} Kolmogorov times)",
                number(times[i]),
                number((times[i] / tau * 100.0).round() / 100.0)
            ),
            points: bins[&i]
                .iter()
                .filter(|r| r.count > 0.0)
                .map(|r| Pt::new(0.5 * (r.bin_lower_um + r.bin_upper_um), r.count, f64::NAN))
                .collect(),
            style: Style::Steps(width),
            colour: k,
            marker: k,
        })
        .collect();
    // Small multiples on shared axes, as the sweep's size figures: overlaid,
    // the later distributions would hide the earlier ones.
    let panels = small_multiples(&series, x_label, &y_label);
    Ok(Figure {
        title: format!("Size distributions: {}", run_name(s)),
        panels,
        columns: 2,
        caption: vec![
            "Steps: the run's own counts per bin (one realisation, no interval); empty bins are left out."
                .into(),
            format!(
                "Grey area: {} (the first panel), for comparison.",
                series[0].label
            ),
        ],
        panel_in: (5.5, 3.8),
        dpi: DPI,
    })
}

/// Draws the figures of the run directory `dir` into `dir/figures/`:
/// `evolution` and `size_distributions`, SVG and PNG each.
pub fn plot_run_dir(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let files = load(dir)?;
    let figures = [
        ("evolution", evolution(&files)?),
        ("size_distributions", size_distributions(&files)?),
    ];
    let out = dir.join("figures");
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut written = Vec::new();
    for (name, fig) in &figures {
        written.extend(render(&out.join(name), fig)?);
    }
    Ok(written)
}
