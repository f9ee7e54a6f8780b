//! Parameter sweeps (`sootpath sweep`): a sweep file names a base case and
//! the dotted case keys to vary, one at a time or as a full product, with
//! replicates whose seeds follow from a base seed. Every case is an ordinary
//! run written to its own run directory `DIR/runs/<name>/`; the tables
//! `results.csv` (one row per run) and `stats.csv` (mean, standard
//! deviation and error over replicates per parameter point, and the pooled
//! 95 % interval of every count and frequency) are rebuilt from those run
//! directories, so a sweep resumes where it stopped and can be spread over a
//! job array (`--index`) and collected afterwards (`--collect`).
//! With `target_relative_ci` and `max_replicates`, replicates are added per
//! point until its pooled f_c interval is that narrow ([`needed_cases`]):
//! such a sweep runs in rounds in one invocation, not as a job array.
//!
//! A sweep directory belongs to the sweep that made it: `DIR/sweep.json`
//! (the manifest) records the sweep file, the `--set` overrides, the
//! replicates, the base case's text and the resolved inputs of every case.
//! A later invocation with another sweep file is refused, and a finished case
//! whose recorded inputs (its summary.json `case`) differ from what the sweep
//! resolves to now is refused by name, or rerun with `--force`.

use crate::input::config::Case;
use crate::physics::uncertainty::{
    count_for_relative_ci, dispersion, few_collisions_warning, overdispersed, poisson_ci95,
    widened_ci95, wilson_ci95,
};
use crate::run::{run, RunControl};
use serde::Deserialize;
use std::collections::{BTreeMap, HashSet};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepMode {
    /// The base case, then each listed value of each key with the others at the base.
    OneAtATime,
    /// Every combination of the listed values.
    Product,
}

/// What a figure shows (see `plot`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FigureKind {
    /// f_c, f_a, f_fc (per m^3 per s) and f_a/f_c against the key `x`.
    Frequencies,
    /// The final size distribution, one series per value of the key `x`.
    SizeDistribution,
    /// f_a/f_c against the paper's Stokes number (eq. 12) over all runs, with a fitted power law.
    Stokes,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureSpec {
    /// File stem in DIR/figures/ (`<name>.svg`, `<name>.png`): letters, digits, `-`, `_`, `.`.
    pub name: String,
    pub kind: FigureKind,
    /// Title above the plot; the values the figure holds fixed (from the cases
    /// actually run) are appended to it.
    #[serde(default)]
    pub title: String,
    /// The varied key on the x axis (frequencies) or that makes the series (size_distribution).
    #[serde(default)]
    pub x: Option<String>,
    /// Axis (or legend) label of `x`, with its unit (default: the key's human name).
    #[serde(default)]
    pub x_label: String,
    /// Shown value = raw value * x_scale + x_offset (e.g. 1e6 for m -> um,
    /// -273.15 for K -> C); default: that of the key's human name.
    #[serde(default)]
    pub x_scale: Option<f64>,
    #[serde(default)]
    pub x_offset: Option<f64>,
    /// Logarithmic x axis.
    #[serde(default)]
    pub log_x: bool,
    /// Another varied key whose values split the data into series (product sweeps).
    #[serde(default)]
    pub series: Option<String>,
    /// Size of one panel, inches (a figure of several panels is wider).
    #[serde(default = "default_width_in")]
    pub width_in: f64,
    #[serde(default = "default_height_in")]
    pub height_in: f64,
    /// Resolution of the PNG, dots per inch (text scales with it).
    #[serde(default = "default_dpi")]
    pub dpi: f64,
}

fn default_width_in() -> f64 {
    8.0
}
fn default_height_in() -> f64 {
    5.5
}
fn default_dpi() -> f64 {
    120.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The base case file, relative to the sweep file.
    pub base: PathBuf,
    /// Free-form name of the sweep.
    #[serde(default)]
    pub name: String,
    #[serde(default = "default_mode")]
    pub mode: SweepMode,
    /// Runs per parameter point; replicate r has seed base_seed + r.
    #[serde(default = "one")]
    pub replicates: u32,
    /// Adaptive replicates: each parameter point gets more replicates (after
    /// its first `replicates`) until the 95 % interval of its pooled f_c has a
    /// half-width of at most this fraction of f_c (a ratio, e.g. 0.03 for
    /// +-3 %), or until `max_replicates`.
    #[serde(default)]
    pub target_relative_ci: Option<f64>,
    /// The most replicates per point with `target_relative_ci` (a count of runs).
    #[serde(default)]
    pub max_replicates: Option<u32>,
    /// First seed; default: the base case's run.seed.
    #[serde(default)]
    pub base_seed: Option<u64>,
    /// Run cases concurrently (threads shared out between them).
    #[serde(default = "yes")]
    pub parallel: bool,
    /// Overrides (`KEY=VALUE`) applied to every case before the varied keys.
    #[serde(default)]
    pub set: Vec<String>,
    /// Dotted case key -> list of values.
    #[serde(default)]
    pub vary: toml::Table,
    /// Varied key -> (other key -> list of values, one per value of the varied key):
    /// keys that move together with a varied one.
    #[serde(default)]
    pub linked: BTreeMap<String, toml::Table>,
    #[serde(default, rename = "figure")]
    pub figures: Vec<FigureSpec>,
}

fn default_mode() -> SweepMode {
    SweepMode::OneAtATime
}
fn one() -> u32 {
    1
}
fn yes() -> bool {
    true
}

/// One run of a sweep.
#[derive(Debug, Clone)]
pub struct SweepCase {
    pub index: usize,
    /// Directory name under DIR/runs/: `<point>_r<replicate>`.
    pub name: String,
    /// The parameter point: `base` or `key=value+key=value`.
    pub point: String,
    pub replicate: u32,
    pub seed: u64,
    /// The overrides that turn the base case into this one (seed included).
    pub overrides: Vec<String>,
    /// The value of every varied and linked key in this case (resolved, so
    /// the base point has the base values), as JSON.
    pub values: Vec<serde_json::Value>,
    pub case: Case,
}

/// A loaded, expanded sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub path: PathBuf,
    pub spec: SweepSpec,
    pub base_path: PathBuf,
    /// Varied keys, then linked keys.
    pub keys: Vec<String>,
    /// Number of varied keys at the front of `keys`.
    pub varied: usize,
    /// The base case's value of every key.
    pub base_values: Vec<serde_json::Value>,
    /// The command line's `--set` overrides, applied to every case after the
    /// file's `set` (the figures name both).
    pub extra_set: Vec<String>,
    pub cases: Vec<SweepCase>,
}

/// The value at a dotted path of a JSON tree.
pub fn json_at<'a>(v: &'a serde_json::Value, dotted: &str) -> Option<&'a serde_json::Value> {
    dotted.split('.').try_fold(v, |node, part| node.get(part))
}

fn same_value(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// A value as it appears in a case name: short numbers, bare strings.
pub fn short_value(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => short_number(*f),
        other => other.to_string(),
    }
}

/// A number written briefly: `2e-6`, `0.15`, `50000`.
pub fn short_number(f: f64) -> String {
    if f != 0.0 && (f.abs() < 1e-3 || f.abs() >= 1e6) {
        format!("{f:e}")
    } else {
        format!("{f}")
    }
}

/// The case key of the seed.
const SEED_KEY: &str = "run.seed";

/// The key of a `KEY=VALUE` override.
fn override_key(o: &str) -> &str {
    o.split('=').next().unwrap_or("").trim()
}

/// A case's directory name: one path component whatever the values hold
/// (a string value such as a file path may contain `/` or `..`), short
/// enough for the temporary name beside it to stay within 255 bytes.
pub fn dir_name(raw: &str) -> String {
    let mut name: String = raw
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._=+-,".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if name.starts_with('.') {
        name.replace_range(0..1, "_");
    }
    const MAX: usize = 120;
    if name.len() > MAX {
        // FNV-1a of the full name keeps shortened names apart.
        let hash = raw.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        });
        name.truncate(MAX - 17);
        name = format!("{name}~{hash:016x}");
    }
    name
}

/// A JSON value for a table cell.
pub fn cell(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Null => String::new(),
        other => other.to_string(),
    }
}

impl Sweep {
    /// Reads a sweep file and expands it into cases; `extra_set` are
    /// overrides from the command line, applied to every case.
    pub fn load(path: &Path, extra_set: &[String]) -> Result<Sweep, String> {
        Sweep::load_with(path, extra_set, None)
    }

    /// As `load`, with the file's `replicates` replaced when `replicates` is given.
    pub fn load_with(
        path: &Path,
        extra_set: &[String],
        replicates: Option<u32>,
    ) -> Result<Sweep, String> {
        let origin = path.display().to_string();
        let text = fs::read_to_string(path)
            .map_err(|e| format!("{origin}: cannot read the sweep file: {e}"))?;
        let value: toml::Value = text
            .parse::<toml::Table>()
            .map(toml::Value::Table)
            .map_err(|e: toml::de::Error| {
                let line = e.span().map(|s| text[..s.start].lines().count().max(1));
                let at = line.map(|l| format!(" at line {l}")).unwrap_or_default();
                format!(
                    "{origin}: not valid TOML{at}: {}",
                    e.message().lines().collect::<Vec<_>>().join("; ")
                )
            })?;
        let spec: SweepSpec = serde_path_to_error::deserialize(value).map_err(|e| {
            let key = e.path().to_string();
            let msg = e.into_inner().message().to_string();
            if key == "." {
                format!("{origin}: {msg}")
            } else {
                format!("{origin}: key `{key}`: {msg}")
            }
        })?;
        let mut spec = spec;
        if let Some(r) = replicates {
            spec.replicates = r;
        }
        Sweep::expand(path, spec, extra_set)
    }

    fn expand(path: &Path, spec: SweepSpec, extra_set: &[String]) -> Result<Sweep, String> {
        let origin = path.display().to_string();
        let err = |key: &str, msg: String| format!("{origin}: key `{key}`: {msg}");
        if spec.replicates == 0 {
            return Err(err(
                "replicates",
                "value 0 is invalid: expected at least 1 run per parameter point".into(),
            ));
        }
        match (spec.target_relative_ci, spec.max_replicates) {
            (None, None) => {}
            (Some(t), _) if !(t > 0.0 && t < 1.0) => {
                return Err(err(
                    "target_relative_ci",
                    format!(
                        "value {t} is invalid: expected the relative half-width of the pooled f_c 95 % \
                         interval to reach, above 0 and below 1 (e.g. 0.03 for +-3 %)"
                    ),
                ))
            }
            (Some(_), None) => {
                return Err(err(
                    "target_relative_ci",
                    "needs `max_replicates`: the most runs per parameter point, so that a point \
                     whose collisions are rare cannot run without end"
                        .into(),
                ))
            }
            (None, Some(m)) => {
                return Err(err(
                    "max_replicates",
                    format!(
                        "value {m} applies only with `target_relative_ci`: expected that key too, or \
                         `replicates` alone for a fixed number of runs per point"
                    ),
                ))
            }
            (Some(_), Some(m)) if m < spec.replicates => {
                return Err(err(
                    "max_replicates",
                    format!(
                        "value {m} is invalid: expected at least `replicates` = {} (the runs every point \
                         starts with)",
                        spec.replicates
                    ),
                ))
            }
            (Some(_), Some(_)) => {}
        }
        let dir = path.parent().unwrap_or(Path::new(""));
        let base_path = dir.join(&spec.base);
        // Seeds follow the sweep's rules (base_seed + replicate, or a varied
        // run.seed); an override for every case would silently replace them.
        for (what, list) in [("key `set`", &spec.set), ("--set", &extra_set.to_vec())] {
            if let Some(o) = list.iter().find(|o| override_key(o) == SEED_KEY) {
                return Err(format!(
                    "{origin}: {what} `{o}`: run.seed cannot be set for a whole sweep: replicate r of every \
                     parameter point runs with seed base_seed + r; expected the sweep file's `base_seed` \
                     (default: the base case's run.seed), or run.seed in [vary] with replicates = 1"
                ));
            }
        }
        let mut fixed = spec.set.clone();
        fixed.extend_from_slice(extra_set);
        let base_case = Case::load(&base_path, &fixed)
            .map_err(|e| format!("{origin}: key `base` = {:?}: {e}", spec.base.display()))?;
        let base_json = serde_json::to_value(&base_case).map_err(|e| e.to_string())?;
        let base_seed = spec.base_seed.unwrap_or(base_case.run.seed);

        // The varied keys and their value lists.
        let mut dims: Vec<(String, Vec<toml::Value>)> = Vec::new();
        for (k, v) in &spec.vary {
            match v {
                toml::Value::Array(a) if !a.is_empty() => dims.push((k.clone(), a.clone())),
                other => {
                    return Err(err(
                        &format!("vary.{k}"),
                        format!("value {other} is invalid: expected a non-empty list of values"),
                    ))
                }
            }
        }
        if dims.is_empty() {
            return Err(format!(
                "{origin}: the sweep varies nothing: expected a [vary] table with at least one key and its list of values"
            ));
        }
        // Linked keys: (varied key index, key, values).
        let mut linked: Vec<(usize, String, Vec<toml::Value>)> = Vec::new();
        for (k, table) in &spec.linked {
            let Some(d) = dims.iter().position(|(name, _)| name == k) else {
                return Err(err(
                    &format!("linked.{k}"),
                    format!("`{k}` is not a key of [vary]: a linked table must be named after a varied key"),
                ));
            };
            for (lk, lv) in table {
                let n = dims[d].1.len();
                match lv {
                    toml::Value::Array(a) if a.len() == n => {
                        linked.push((d, lk.clone(), a.clone()))
                    }
                    other => {
                        return Err(err(
                            &format!("linked.{k}.{lk}"),
                            format!("value {other} is invalid: expected a list of {n} values, one per value of vary.{k}"),
                        ))
                    }
                }
            }
        }
        let mut keys: Vec<String> = dims.iter().map(|(k, _)| k.clone()).collect();
        keys.extend(linked.iter().map(|(_, k, _)| k.clone()));
        // A varied seed makes every value one replicate of its own.
        let seed_varied = keys.iter().any(|k| k == SEED_KEY);
        if seed_varied && spec.replicates > 1 {
            return Err(err(
                "replicates",
                format!(
                    "value {} is invalid with run.seed in [vary] or [linked]: each seed is one replicate; \
                     expected replicates = 1 (or base_seed with replicates and no varied run.seed)",
                    spec.replicates
                ),
            ));
        }
        if seed_varied && spec.target_relative_ci.is_some() {
            return Err(err(
                "target_relative_ci",
                "cannot be combined with run.seed in [vary] or [linked]: replicates are added with \
                 seeds base_seed + r"
                    .into(),
            ));
        }
        if seed_varied && spec.base_seed.is_some() {
            return Err(err(
                "base_seed",
                "cannot be combined with run.seed in [vary] or [linked]: the varied values are the seeds".into(),
            ));
        }
        let base_values: Vec<serde_json::Value> = keys
            .iter()
            .map(|k| {
                json_at(&base_json, k)
                    .cloned()
                    .unwrap_or(serde_json::Value::Null)
            })
            .collect();

        // Parameter points as lists of (dimension, value index).
        let points: Vec<Vec<(usize, usize)>> = match spec.mode {
            SweepMode::OneAtATime => {
                let mut pts = vec![Vec::new()];
                for (d, (_, values)) in dims.iter().enumerate() {
                    for i in 0..values.len() {
                        pts.push(vec![(d, i)]);
                    }
                }
                pts
            }
            SweepMode::Product => {
                let mut pts = vec![Vec::new()];
                for (d, (_, values)) in dims.iter().enumerate() {
                    pts = pts
                        .into_iter()
                        .flat_map(|p: Vec<(usize, usize)>| {
                            (0..values.len()).map(move |i| {
                                let mut q = p.clone();
                                q.push((d, i));
                                q
                            })
                        })
                        .collect();
                }
                pts
            }
        };
        let mut cases = Vec::new();
        let mut seen_points: HashSet<String> = HashSet::new();
        let mut seen_names: HashSet<String> = HashSet::new();
        for pt in points {
            // (key, value) pairs this point sets, varied then linked.
            let mut pairs: Vec<(String, toml::Value)> = Vec::new();
            let mut name_parts = Vec::new();
            for &(d, i) in &pt {
                let (k, values) = &dims[d];
                pairs.push((k.clone(), values[i].clone()));
                name_parts.push(format!("{k}={}", short_value(&values[i])));
                for (ld, lk, lv) in &linked {
                    if *ld == d {
                        pairs.push((lk.clone(), lv[i].clone()));
                    }
                }
            }
            let at_base = pairs.iter().all(|(k, v)| {
                let json = serde_json::to_value(v).unwrap_or(serde_json::Value::Null);
                json_at(&base_json, k).is_some_and(|b| same_value(b, &json))
            });
            let point = if spec.mode == SweepMode::OneAtATime && at_base {
                "base".to_string()
            } else {
                name_parts.join("+")
            };
            if !seen_points.insert(point.clone()) {
                continue;
            }
            // An adaptive sweep lists every replicate a point may get; which
            // of them run follows from the results (`needed_cases`).
            for r in 0..spec.max_replicates.unwrap_or(spec.replicates) {
                let mut overrides = fixed.clone();
                overrides.extend(pairs.iter().map(|(k, v)| format!("{k}={v}")));
                if !seed_varied {
                    let seed = base_seed.checked_add(r as u64).ok_or_else(|| {
                        err(
                            "base_seed",
                            format!("value {base_seed} + replicate {r} does not fit a 64-bit seed"),
                        )
                    })?;
                    overrides.push(format!("{SEED_KEY}={seed}"));
                }
                let index = cases.len();
                let mut name = dir_name(&format!("{point}_r{r}"));
                if !seen_names.insert(name.clone()) {
                    // Two points that differ only in characters a path cannot hold.
                    name = format!("{name}~{index}");
                    seen_names.insert(name.clone());
                }
                let case = Case::load(&base_path, &overrides)
                    .map_err(|e| format!("{origin}: case {index} `{name}`: {e}"))?;
                let seed = case.run.seed;
                let json = serde_json::to_value(&case).map_err(|e| e.to_string())?;
                let values = keys
                    .iter()
                    .map(|k| {
                        json_at(&json, k)
                            .cloned()
                            .unwrap_or(serde_json::Value::Null)
                    })
                    .collect();
                cases.push(SweepCase {
                    index,
                    name,
                    point: point.clone(),
                    replicate: r,
                    seed,
                    overrides: overrides[fixed.len()..].to_vec(),
                    values,
                    case,
                });
            }
        }
        let varied = dims.len();
        let sweep = Sweep {
            path: path.to_path_buf(),
            spec,
            base_path,
            keys,
            varied,
            base_values,
            extra_set: extra_set.to_vec(),
            cases,
        };
        sweep.check_figures()?;
        Ok(sweep)
    }

    fn check_figures(&self) -> Result<(), String> {
        let origin = self.path.display();
        let mut names = HashSet::new();
        for (n, f) in self.spec.figures.iter().enumerate() {
            let plain = !f.name.is_empty()
                && f.name.len() <= 100
                && !f.name.starts_with('.')
                && f.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
            if !plain {
                return Err(format!(
                    "{origin}: key `figure[{n}].name` = {:?}: expected a plain file name (letters, digits, \
                     `-`, `_`, `.`, not starting with `.`, at most 100 characters): figures are written as \
                     DIR/figures/<name>.svg and .png",
                    f.name
                ));
            }
            if !names.insert(f.name.as_str()) {
                return Err(format!(
                    "{origin}: key `figure[{n}].name` = {:?}: another figure has that name",
                    f.name
                ));
            }
            for (what, v, lo, hi) in [
                ("width_in", f.width_in, 1.0, 40.0),
                ("height_in", f.height_in, 1.0, 40.0),
                ("dpi", f.dpi, 30.0, 600.0),
            ] {
                if !(lo..=hi).contains(&v) {
                    return Err(format!(
                        "{origin}: key `figure[{n}].{what}`: value {v} is invalid: expected {lo} to {hi}"
                    ));
                }
            }
            let need_x = f.kind != FigureKind::Stokes;
            for (what, key) in [("x", &f.x), ("series", &f.series)] {
                match key {
                    Some(k) if !self.keys[..self.varied].contains(k) => {
                        return Err(format!(
                            "{origin}: key `figure[{n}].{what}`: `{k}` is not a key of [vary] (varied: {})",
                            self.keys[..self.varied].join(", ")
                        ))
                    }
                    None if what == "x" && need_x => {
                        return Err(format!(
                            "{origin}: key `figure[{n}].x`: required for kind {:?}: the varied key to plot against",
                            f.kind
                        ))
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }

    /// Whether replicates are added until a precision (`target_relative_ci`).
    pub fn adaptive(&self) -> bool {
        self.spec.target_relative_ci.is_some()
    }

    /// Position of a key in `keys`.
    pub fn key_index(&self, key: &str) -> Option<usize> {
        self.keys.iter().position(|k| k == key)
    }

    pub fn run_dir(out: &Path, case: &SweepCase) -> PathBuf {
        out.join("runs").join(&case.name)
    }

    fn error_file(out: &Path, case: &SweepCase) -> PathBuf {
        out.join("runs").join(format!("{}.error", case.name))
    }
}

/// How a sweep runs.
pub struct SweepControl<'a> {
    /// Threads in all; shared out between concurrent cases.
    pub threads: usize,
    /// Run only this case index (a job-array task).
    pub only: Option<usize>,
    pub interrupt: Option<&'a AtomicBool>,
    /// No progress bar and no line per case.
    pub quiet: bool,
    /// Take over a directory that another sweep (or nothing) wrote, and rerun
    /// finished cases whose inputs changed instead of refusing them.
    pub force: bool,
    /// Called as each case finishes, once its run directory (or error file) is written.
    pub on_case: Option<&'a (dyn Fn(&CaseReport) + Sync)>,
}

impl<'a> SweepControl<'a> {
    /// Every case, no interruption, a progress bar, nothing forced.
    pub fn new(threads: usize) -> SweepControl<'a> {
        SweepControl {
            threads,
            only: None,
            interrupt: None,
            quiet: false,
            force: false,
            on_case: None,
        }
    }
}

/// A case that has just finished.
pub struct CaseReport<'a> {
    pub case: &'a SweepCase,
    /// Its wall time in seconds, or its error.
    pub result: &'a Result<f64, String>,
    /// Cases finished so far in this invocation (this one included), of `total`.
    pub done: usize,
    pub total: usize,
}

/// What a sweep invocation did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SweepOutcome {
    pub ran: usize,
    pub skipped: usize,
    /// (case name, error message).
    pub failed: Vec<(String, String)>,
    pub interrupted: bool,
    /// Finished cases rerun because their inputs changed (with `force`).
    pub rerun_changed: Vec<String>,
    /// Cases at a time and threads per case.
    pub concurrent: usize,
    pub threads_per_case: usize,
}

/// The manifest of a sweep directory.
pub const MANIFEST: &str = "sweep.json";

impl Sweep {
    /// Refuses an `--index` outside the sweep.
    pub fn check_index(&self, only: Option<usize>) -> Result<(), String> {
        match only {
            Some(i) if i >= self.cases.len() => Err(format!(
                "--index {i}: the sweep {} has cases 0 to {} (see --list)",
                self.path.display(),
                self.cases.len().saturating_sub(1)
            )),
            _ => Ok(()),
        }
    }

    /// The manifest: what produced every case of this sweep.
    pub fn manifest(&self, extra_set: &[String]) -> Result<serde_json::Value, String> {
        let read = |p: &Path| {
            fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))
        };
        let base = self
            .cases
            .first()
            .map(|c| serde_json::to_value(&c.case).map_err(|e| e.to_string()))
            .transpose()?
            .unwrap_or(serde_json::Value::Null);
        let cases: Vec<serde_json::Value> = self
            .cases
            .iter()
            .map(|c| {
                let json = serde_json::to_value(&c.case).map_err(|e| e.to_string())?;
                // Each case is recorded by how its resolved inputs differ from case 0's.
                let differs: serde_json::Map<String, serde_json::Value> = differences(&base, &json)
                    .into_iter()
                    .map(|(k, _, now)| (k, now))
                    .collect();
                Ok(serde_json::json!({
                    "index": c.index,
                    "name": c.name,
                    "point": c.point,
                    "replicate": c.replicate,
                    "seed": c.seed,
                    "overrides": c.overrides,
                    "differs_from_case_0": differs,
                }))
            })
            .collect::<Result<_, String>>()?;
        Ok(serde_json::json!({
            "sweep_file": canonical(&self.path).display().to_string(),
            "sweep_text": read(&self.path)?,
            "set": extra_set,
            "replicates": self.spec.replicates,
            "target_relative_ci": self.spec.target_relative_ci,
            "max_replicates": self.spec.max_replicates,
            "base_file": canonical(&self.base_path).display().to_string(),
            "base_text": read(&self.base_path)?,
            "case_0_resolved": base,
            "sootpath_version": env!("CARGO_PKG_VERSION"),
            "cases": cases,
        }))
    }
}

fn canonical(p: &Path) -> PathBuf {
    fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Dotted keys whose values differ between two JSON trees: (key, before, now).
pub fn differences(
    before: &serde_json::Value,
    now: &serde_json::Value,
) -> Vec<(String, serde_json::Value, serde_json::Value)> {
    fn walk(
        prefix: &str,
        a: Option<&serde_json::Value>,
        b: Option<&serde_json::Value>,
        out: &mut Vec<(String, serde_json::Value, serde_json::Value)>,
    ) {
        use serde_json::Value;
        match (a, b) {
            (Some(Value::Object(x)), Some(Value::Object(y))) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&p, x.get(k), y.get(k), out);
                }
            }
            (Some(x), Some(y)) if same_value(x, y) => {}
            (x, y) => out.push((
                prefix.to_string(),
                x.cloned().unwrap_or(Value::Null),
                y.cloned().unwrap_or(Value::Null),
            )),
        }
    }
    let mut out = Vec::new();
    walk("", Some(before), Some(now), &mut out);
    out
}

/// Whether a directory holds anything but a manifest being written.
fn has_entries(dir: &Path) -> bool {
    fs::read_dir(dir).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            !e.file_name()
                .to_string_lossy()
                .starts_with(&format!(".{MANIFEST}.tmp-"))
        })
    })
}

/// Checks that `out` may hold this sweep before anything is written: absent,
/// empty, or made by the same sweep file (its manifest), unless `force`.
/// `existing`: the directory must already be a sweep directory (`--collect`).
pub fn check_dir(sweep: &Sweep, out: &Path, force: bool, existing: bool) -> Result<(), String> {
    let manifest = out.join(MANIFEST);
    if out.exists() && !out.is_dir() {
        return Err(format!(
            "--out {}: exists and is not a directory",
            out.display()
        ));
    }
    if existing && !manifest.is_file() && !out.join("runs").is_dir() {
        return Err(format!(
            "--out {}: not a sweep directory (no {MANIFEST} and no runs/): nothing to collect; \
             expected the --out of an earlier `sootpath sweep {}`",
            out.display(),
            sweep.path.display()
        ));
    }
    if force {
        return Ok(());
    }
    if manifest.is_file() {
        let text = fs::read_to_string(&manifest)
            .map_err(|e| format!("cannot read {}: {e}", manifest.display()))?;
        let m: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
            format!(
                "{}: not valid JSON ({e}): pass --force to take the directory over",
                manifest.display()
            )
        })?;
        let theirs = m["sweep_file"].as_str().unwrap_or("");
        let ours = canonical(&sweep.path).display().to_string();
        if theirs != ours {
            return Err(format!(
                "--out {}: holds the sweep {theirs} (see {}), not {ours}: its results.csv and figures \
                 belong to that sweep; choose another --out, or pass --force to take the directory over",
                out.display(),
                manifest.display()
            ));
        }
    } else if has_entries(out) {
        return Err(format!(
            "--out {}: exists, is not empty and has no {MANIFEST}: it was not made by this sweep \
             (an existing results.csv would be overwritten); choose another --out, or pass --force \
             to write the sweep into it",
            out.display()
        ));
    }
    Ok(())
}

/// Writes the manifest (atomically: several job-array tasks may start at once).
pub fn write_manifest(sweep: &Sweep, out: &Path, extra_set: &[String]) -> Result<(), String> {
    fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let path = out.join(MANIFEST);
    let mut text =
        serde_json::to_string_pretty(&sweep.manifest(extra_set)?).map_err(|e| e.to_string())?;
    text.push('\n');
    if fs::read_to_string(&path).is_ok_and(|old| old == text) {
        return Ok(());
    }
    crate::output::run_dir::write_file_atomically(&path, text.as_bytes())
}

/// How a finished case's recorded inputs differ from what the sweep resolves
/// to now: `None` when the same (or not finished), else a short account.
pub fn changed_inputs(case: &SweepCase, out: &Path) -> Result<Option<String>, String> {
    let summary = Sweep::run_dir(out, case).join("summary.json");
    let Ok(text) = fs::read_to_string(&summary) else {
        return Ok(None);
    };
    let s: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not valid JSON: {e}", summary.display()))?;
    let now = serde_json::to_value(&case.case).map_err(|e| e.to_string())?;
    let diffs = differences(&s["case"], &now);
    if diffs.is_empty() {
        return Ok(None);
    }
    let shown: Vec<String> = diffs
        .iter()
        .take(3)
        .map(|(k, a, b)| format!("{k}: {} -> {}", cell_or_absent(a), cell_or_absent(b)))
        .collect();
    let more = if diffs.len() > 3 {
        format!(", and {} more", diffs.len() - 3)
    } else {
        String::new()
    };
    Ok(Some(format!("{}{more}", shown.join(", "))))
}

fn cell_or_absent(v: &serde_json::Value) -> String {
    if v.is_null() {
        "(absent)".into()
    } else {
        v.to_string()
    }
}

/// A list of names for a message: the first few, then a count.
fn name_list(names: &[String]) -> String {
    let mut s = names.iter().take(6).cloned().collect::<Vec<_>>().join("; ");
    if names.len() > 6 {
        s.push_str(&format!("; and {} more", names.len() - 6));
    }
    s
}

/// Runs the cases of `sweep` that have no finished run directory under `out`,
/// at most `concurrent` at a time, each on a thread of its own with its own
/// pool of `threads_per_case` (so a case waiting for its pool never picks up
/// another case). A case's directory is written as soon as it finishes.
pub fn run_sweep(
    sweep: &Sweep,
    out: &Path,
    control: &SweepControl,
) -> Result<SweepOutcome, String> {
    run_sweep_with(sweep, out, control, &[])
}

/// As `run_sweep`; `extra_set` (the command line's `--set`) is recorded in the manifest.
pub fn run_sweep_with(
    sweep: &Sweep,
    out: &Path,
    control: &SweepControl,
    extra_set: &[String],
) -> Result<SweepOutcome, String> {
    // Everything that can be refused is refused before the disk is touched.
    sweep.check_index(control.only)?;
    check_dir(sweep, out, control.force, false)?;
    if !sweep.adaptive() {
        let selected: Vec<&SweepCase> = match control.only {
            Some(i) => vec![&sweep.cases[i]],
            None => sweep.cases.iter().collect(),
        };
        return run_cases(sweep, out, control, extra_set, selected);
    }
    if let Some(i) = control.only {
        return Err(format!(
            "--index {i}: the sweep {} adds replicates until target_relative_ci is reached, so which \
             cases run depends on the results of the earlier ones, which a job-array task cannot know; \
             run it without --index (threads are shared out between its cases), or use a fixed \
             `replicates` without target_relative_ci for a job array",
            sweep.path.display()
        ));
    }
    // Rounds: run what the finished cases ask for next, until nothing more is
    // asked for (or a case fails, or Ctrl-C).
    let mut total: Option<SweepOutcome> = None;
    loop {
        let rows = collect(sweep, out)?;
        let todo: Vec<&SweepCase> = rows
            .iter()
            .filter(|r| r.status != Status::Ok)
            .map(|r| &sweep.cases[r.case])
            .collect();
        if todo.is_empty() && total.is_some() {
            break;
        }
        let finished = rows.len() - todo.len();
        let o = run_cases(sweep, out, control, extra_set, todo)?;
        let last = o.ran == 0 || o.interrupted || !o.failed.is_empty();
        total = Some(match total {
            None => SweepOutcome {
                skipped: finished,
                ..o
            },
            Some(mut t) => {
                t.ran += o.ran;
                t.failed.extend(o.failed);
                t.interrupted |= o.interrupted;
                t.rerun_changed.extend(o.rerun_changed);
                t
            }
        });
        if last {
            break;
        }
    }
    Ok(total.unwrap_or_default())
}

/// Runs the `selected` cases that have no finished run directory (or whose
/// inputs changed, with `force`).
fn run_cases(
    sweep: &Sweep,
    out: &Path,
    control: &SweepControl,
    extra_set: &[String],
    selected: Vec<&SweepCase>,
) -> Result<SweepOutcome, String> {
    let mut changed = Vec::new();
    for c in &selected {
        if let Some(why) = changed_inputs(c, out)? {
            changed.push((c.name.clone(), why));
        }
    }
    if !changed.is_empty() && !control.force {
        let list: Vec<String> = changed.iter().map(|(n, w)| format!("{n} ({w})")).collect();
        return Err(format!(
            "{} finished case(s) in {} were run with other inputs than the sweep gives now: {}; \
             pass --force to rerun them, or choose another --out",
            changed.len(),
            out.join("runs").display(),
            name_list(&list)
        ));
    }
    write_manifest(sweep, out, extra_set)?;
    let runs = out.join("runs");
    fs::create_dir_all(&runs).map_err(|e| format!("cannot create {}: {e}", runs.display()))?;
    let changed_names: HashSet<&str> = changed.iter().map(|(n, _)| n.as_str()).collect();
    let (done, todo): (Vec<&SweepCase>, Vec<&SweepCase>) = selected.into_iter().partition(|c| {
        !changed_names.contains(c.name.as_str())
            && Sweep::run_dir(out, c).join("summary.json").is_file()
    });
    let threads = control.threads.max(1);
    let concurrent = if sweep.spec.parallel {
        threads.min(todo.len()).max(1)
    } else {
        1
    };
    let per_case = (threads / concurrent).max(1);
    let mut outcome = SweepOutcome {
        skipped: done.len(),
        rerun_changed: changed.into_iter().map(|(n, _)| n).collect(),
        concurrent,
        threads_per_case: per_case,
        ..Default::default()
    };
    if todo.is_empty() {
        return Ok(outcome);
    }
    let bar = if control.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        eprintln!(
            "{} cases to run ({} already finished{}), {concurrent} at a time with {per_case} thread(s) each",
            todo.len(),
            done.len(),
            if outcome.rerun_changed.is_empty() {
                String::new()
            } else {
                format!(", {} rerun for changed inputs", outcome.rerun_changed.len())
            }
        );
        let b = indicatif::ProgressBar::new(todo.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} cases, eta {eta} {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b.enable_steady_tick(std::time::Duration::from_secs(1));
        b
    };
    let stopped = || control.interrupt.is_some_and(|f| f.load(Ordering::Relaxed));
    let finished = AtomicUsize::new(0);
    // (case name, its wall time or error; None: interrupted).
    type Finished = (String, Option<Result<f64, String>>);
    let results: Mutex<Vec<Finished>> = Mutex::new(Vec::new());
    let job = |c: &&SweepCase| {
        let rc = RunControl {
            checkpoint: None,
            threads: per_case,
            progress: false,
            interrupt: control.interrupt,
        };
        // Two tasks may run the same case at once (a job array's requeued
        // task while the first still runs): the first to finish writes the
        // case's directory and the other keeps it, unless it is not a
        // finished run of these inputs.
        let replace = |dir: &Path| {
            !dir.join("summary.json").is_file() || !matches!(changed_inputs(c, out), Ok(None))
        };
        let mut kept = false;
        let result = run(&c.case, &rc).map_err(|e| e.to_string()).and_then(|r| {
            crate::output::run_dir::publish_run(&Sweep::run_dir(out, c), &r, &replace).map(|p| {
                kept = p == crate::output::run_dir::Published::Kept;
                r.wall_time_s
            })
        });
        if result.is_err() && stopped() {
            results
                .lock()
                .expect("no panics")
                .push((c.name.clone(), None));
            return;
        }
        let err_file = Sweep::error_file(out, c);
        match &result {
            Ok(_) => {
                let _ = fs::remove_file(&err_file);
            }
            Err(e) => {
                let _ = crate::output::run_dir::write_file_atomically(
                    &err_file,
                    format!("{e}\n").as_bytes(),
                );
            }
        }
        let n = finished.fetch_add(1, Ordering::SeqCst) + 1;
        if !control.quiet {
            bar.suspend(|| match &result {
                Ok(_) if kept => eprintln!(
                    "[{n}/{}] {}: ok, finished first by another process: its results are kept",
                    todo.len(),
                    c.name
                ),
                Ok(t) => eprintln!("[{n}/{}] {}: ok, {t:.2} s", todo.len(), c.name),
                Err(e) => eprintln!("[{n}/{}] {}: FAILED: {e}", todo.len(), c.name),
            });
            bar.inc(1);
        }
        if let Some(f) = control.on_case {
            f(&CaseReport {
                case: c,
                result: &result,
                done: n,
                total: todo.len(),
            });
        }
        results
            .lock()
            .expect("no panics")
            .push((c.name.clone(), Some(result)));
    };
    run_queue(&todo, concurrent, &stopped, &job);
    bar.finish_and_clear();
    for (name, r) in results.into_inner().expect("no panics") {
        match r {
            None => outcome.interrupted = true,
            Some(Ok(_)) => outcome.ran += 1,
            Some(Err(e)) => outcome.failed.push((name, e)),
        }
    }
    if stopped() && outcome.ran + outcome.failed.len() < todo.len() {
        outcome.interrupted = true;
    }
    Ok(outcome)
}

/// Runs `job` on every item, on `workers` threads of its own that each take
/// the next item when done with one, until the items run out or `stop` says
/// so. Each worker is a plain thread, not a rayon worker: a job that runs its
/// own rayon pool blocks its worker while it waits, instead of letting the
/// worker steal the next item (which nested pools do), so at most `workers`
/// jobs ever run at once.
pub fn run_queue<T: Sync>(
    items: &[T],
    workers: usize,
    stop: &(dyn Fn() -> bool + Sync),
    job: &(dyn Fn(&T) + Sync),
) {
    let next = AtomicUsize::new(0);
    let worker = || loop {
        if stop() {
            break;
        }
        let Some(item) = items.get(next.fetch_add(1, Ordering::SeqCst)) else {
            break;
        };
        job(item);
    };
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers.max(1)).map(|_| s.spawn(worker)).collect();
        for h in handles {
            if let Err(panic) = h.join() {
                // A panic in a job is a bug: let it surface as one.
                std::panic::resume_unwind(panic);
            }
        }
    });
}

/// Writes `--list`: every case's index, name and overrides (or case `only`).
pub fn write_list(sweep: &Sweep, only: Option<usize>, w: &mut dyn Write) -> std::io::Result<()> {
    writeln!(w, "{:>5}  {:<48}  overrides", "index", "name")?;
    let cases = match only {
        Some(i) => &sweep.cases[i..=i],
        None => &sweep.cases[..],
    };
    for c in cases {
        writeln!(
            w,
            "{:>5}  {:<48}  {}",
            c.index,
            c.name,
            c.overrides.join(" ")
        )?;
    }
    w.flush()
}

/// Where a case stands.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    Ok,
    Failed(String),
    Pending,
    /// Finished, but with other inputs than the sweep gives now (how they differ).
    Changed(String),
}

impl Status {
    pub fn name(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Failed(_) => "failed",
            Status::Pending => "pending",
            Status::Changed(_) => "changed",
        }
    }
}

/// The numbers of a finished run that go into the tables: (column, path in summary.json, scale).
pub const METRICS: &[(&str, &str, f64)] = &[
    ("collisions", "counts.collisions", 1.0),
    ("agglomerations", "counts.agglomerations", 1.0),
    ("friction_collisions", "counts.friction_collisions", 1.0),
    ("friction_sliding", "counts.friction_sliding", 1.0),
    ("friction_non_sliding", "counts.friction_non_sliding", 1.0),
    (
        "paper_rejected_contacts",
        "counts.paper_rejected_contacts",
        1.0,
    ),
    ("f_c_per_m3_s", "frequencies.f_c_per_m3_s", 1.0),
    ("f_a_per_m3_s", "frequencies.f_a_per_m3_s", 1.0),
    ("f_fc_per_m3_s", "frequencies.f_fc_per_m3_s", 1.0),
    ("f_a_over_f_c", "frequencies.f_a_over_f_c", 1.0),
    ("f_c_per_particle_s", "frequencies.f_c_per_particle_s", 1.0),
    ("stk_eq12", "stokes.paper_eq12", 1.0),
    ("st_eta", "stokes.kolmogorov", 1.0),
    ("st_l", "stokes.lagrangian", 1.0),
    ("k_m2_s2", "turbulence.k_m2_s2", 1.0),
    ("epsilon_m2_s3", "turbulence.epsilon_m2_s3", 1.0),
    ("reynolds_number", "turbulence.reynolds_number", 1.0),
    ("volume_fraction", "particles.volume_fraction_initial", 1.0),
    ("particles_initial", "particles.initial", 1.0),
    ("particles_final", "particles.final", 1.0),
    ("d_min_um", "particles.d_min_m", 1e6),
    ("d_max_um", "particles.d_max_m", 1e6),
    ("d_mean_um", "particles.d_mean_m", 1e6),
    ("untouched", "growth_paths.untouched", 1.0),
    ("grower", "growth_paths.grower", 1.0),
    ("absorbed", "growth_paths.absorbed", 1.0),
    (
        "largest_absorbed_total",
        "growth_paths.largest.absorbed_total",
        1.0,
    ),
    ("domain_edge_m", "case.domain.edge_m", 1.0),
    ("end_time_s", "run.end_time_s", 1.0),
    ("wall_time_s", "run.wall_time_s", 1.0),
];

/// How a metric of METRICS pools over a parameter point's runs into one
/// estimate with a 95 % interval (docs/model.md section 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pool {
    /// A count: the point's total, its exact Poisson interval, per run.
    Count,
    /// The count named, per box volume (domain_edge_m cubed) and simulated time.
    PerVolumeTime(&'static str),
    /// The count named, per initial particle and simulated time.
    PerParticleTime(&'static str),
    /// f_a/f_c: Wilson interval of the summed agglomerations over the summed collisions.
    Ratio(&'static str, &'static str),
}

/// How metric `name` pools, or None for a number that is not a count
/// (Stokes numbers, sizes, times: mean, spread and standard error only).
pub fn pooling(name: &str) -> Option<Pool> {
    Some(match name {
        "collisions"
        | "agglomerations"
        | "friction_collisions"
        | "friction_sliding"
        | "friction_non_sliding"
        | "paper_rejected_contacts" => Pool::Count,
        "f_c_per_m3_s" => Pool::PerVolumeTime("collisions"),
        "f_a_per_m3_s" => Pool::PerVolumeTime("agglomerations"),
        "f_fc_per_m3_s" => Pool::PerVolumeTime("friction_collisions"),
        "f_c_per_particle_s" => Pool::PerParticleTime("collisions"),
        "f_a_over_f_c" => Pool::Ratio("agglomerations", "collisions"),
        _ => return None,
    })
}

/// A pooled estimate and its 95 % interval [low, high].
pub type Pooled = (f64, [f64; 2]);

/// Counts over exposures (one per run: 1 for a count per run, volume times
/// time for a frequency) pooled: the total count over the total exposure,
/// with the exact Poisson interval of the total scaled the same way, widened
/// where the runs scatter more than Poisson counts would (a chi-square test
/// of their dispersion at 5 %; then quasi-Poisson, [`widened_ci95`]). Runs
/// without events count in full. None without runs.
pub fn pool_rate(counts: &[u64], exposures: &[f64]) -> Option<Pooled> {
    let exposure: f64 = exposures.iter().sum();
    if counts.is_empty() || exposure.is_nan() || exposure <= 0.0 {
        return None;
    }
    let total: u64 = counts.iter().sum();
    let [lo, hi] = poisson_ci95(total);
    let rate = total as f64 / exposure;
    let ci = [lo / exposure, hi / exposure];
    let phi = dispersion(counts, exposures);
    Some((rate, widened_ci95(rate, ci, phi, counts.len())))
}

/// A pooled estimate's 95 % half-width over its value (infinite where there
/// is none).
fn relative_half_width_of(pooled: Option<Pooled>) -> f64 {
    pooled.map_or(f64::INFINITY, |(v, [lo, hi])| (hi - lo) / (2.0 * v))
}

/// The exposures of `runs` for a frequency per box volume and simulated
/// time, m^3 s (1 each where a run does not say: counts per run).
fn volume_time(runs: &[&Row]) -> Vec<f64> {
    runs.iter()
        .map(|r| {
            let e = r.metric("domain_edge_m").powi(3) * r.metric("end_time_s");
            if e.is_finite() && e > 0.0 {
                e
            } else {
                1.0
            }
        })
        .collect()
}

/// A proportion pooled over runs: the summed successes over the summed
/// trials, with its Wilson interval; None when no run had a trial (f_a/f_c
/// of a point without collisions is undefined, not 0 or 1).
pub fn pool_ratio(k: &[u64], n: &[u64]) -> Option<Pooled> {
    let (k, n): (u64, u64) = (k.iter().sum(), n.iter().sum());
    wilson_ci95(k, n).map(|ci| (k as f64 / n as f64, ci))
}

/// A case and what its run directory says.
#[derive(Debug, Clone)]
pub struct Row {
    pub case: usize,
    pub status: Status,
    /// One value per METRICS entry (NaN where missing).
    pub metrics: Vec<f64>,
    pub laminar: bool,
}

impl Row {
    pub fn metric(&self, name: &str) -> f64 {
        METRICS
            .iter()
            .position(|m| m.0 == name)
            .map_or(f64::NAN, |i| self.metrics[i])
    }
}

/// Reads every case's run directory (or error file); a finished case whose
/// recorded inputs differ from the sweep's is `Changed`, its numbers left out.
/// An adaptive sweep's rows are those of the cases it asks for so far
/// ([`needed_cases`]): the replicates a point did not need are not pending.
pub fn collect(sweep: &Sweep, out: &Path) -> Result<Vec<Row>, String> {
    let rows = collect_all(sweep, out)?;
    if !sweep.adaptive() {
        return Ok(rows);
    }
    let needed = needed_cases(sweep, &rows);
    Ok(rows.into_iter().filter(|r| needed[r.case]).collect())
}

/// Which cases an adaptive sweep asks for, given `rows` (one per case, in
/// case order): of each point, its first `replicates`; then, while its
/// finished runs' pooled f_c interval ([`pool_rate`], widened where the
/// runs scatter more than Poisson counts) is wider than `target_relative_ci`,
/// or it has only one run, and it has fewer than `max_replicates`, as many
/// more as the collisions so far say reach the target (times the dispersion
/// where they scatter; at least one; twice as many without any collision),
/// in replicate order (seeds base_seed + r). Only finished runs
/// decide, and a run's results do not depend on threads, so the same runs
/// are asked for whatever the thread count or the order they finish in.
pub fn needed_cases(sweep: &Sweep, rows: &[Row]) -> Vec<bool> {
    let mut needed = vec![!sweep.adaptive(); sweep.cases.len()];
    let (Some(target), Some(max)) = (sweep.spec.target_relative_ci, sweep.spec.max_replicates)
    else {
        return needed;
    };
    let max = max as usize;
    let want = count_for_relative_ci(target);
    // Each point's cases, in replicate order (expansion keeps them together).
    let mut points: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for c in &sweep.cases {
        points.entry(c.point.as_str()).or_default().push(c.index);
    }
    for cases in points.values() {
        let mut n = (sweep.spec.replicates as usize).min(cases.len());
        loop {
            let first = &cases[..n];
            for &c in first {
                needed[c] = true;
            }
            if n >= max.min(cases.len()) || first.iter().any(|&c| rows[c].status != Status::Ok) {
                break;
            }
            let runs: Vec<&Row> = first.iter().map(|&c| &rows[c]).collect();
            let counts: Vec<u64> = runs
                .iter()
                .map(|r| r.metric("collisions"))
                .filter(|v| v.is_finite())
                .map(|v| v as u64)
                .collect();
            let total: u64 = counts.iter().sum();
            // The spread between seeds shows only with two runs or more: a
            // point is done with at least two, its f_c interval widened where
            // they scatter more than counting noise (field realisations).
            let exposures = volume_time(&runs);
            let phi = dispersion(&counts, &exposures).filter(|&p| overdispersed(p, n));
            let reached = relative_half_width_of(pool_rate(&counts, &exposures));
            if n >= 2 && reached <= target {
                break;
            }
            // As many runs as the collisions so far say reach the target,
            // phi times that where they scatter (and t's penalty shrinks).
            let more = if total == 0 {
                2 * n
            } else {
                (want as f64 * phi.unwrap_or(1.0) * n as f64 / total as f64).ceil() as usize
            };
            n = more.clamp(n + 1, max.min(cases.len()));
        }
    }
    needed
}

fn collect_all(sweep: &Sweep, out: &Path) -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    for c in &sweep.cases {
        let summary = Sweep::run_dir(out, c).join("summary.json");
        let changed = changed_inputs(c, out)?;
        let row = if let Some(why) = changed {
            Row {
                case: c.index,
                status: Status::Changed(why),
                metrics: vec![f64::NAN; METRICS.len()],
                laminar: false,
            }
        } else if summary.is_file() {
            let text = fs::read_to_string(&summary)
                .map_err(|e| format!("cannot read {}: {e}", summary.display()))?;
            let s: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not valid JSON: {e}", summary.display()))?;
            Row {
                case: c.index,
                status: Status::Ok,
                metrics: METRICS
                    .iter()
                    .map(|(_, p, scale)| {
                        json_at(&s, p).and_then(|v| v.as_f64()).unwrap_or(f64::NAN) * scale
                    })
                    .collect(),
                laminar: json_at(&s, "turbulence.laminar")
                    .and_then(|v| v.as_bool())
                    .unwrap_or(false),
            }
        } else {
            let err = Sweep::error_file(out, c);
            let status = match fs::read_to_string(&err) {
                Ok(e) => Status::Failed(e.trim().to_string()),
                Err(_) => Status::Pending,
            };
            Row {
                case: c.index,
                status,
                metrics: vec![f64::NAN; METRICS.len()],
                laminar: false,
            }
        };
        rows.push(row);
    }
    Ok(rows)
}

/// Mean and sample standard deviation (n - 1; NaN for fewer than two values).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::NAN);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, var.sqrt())
}

/// One metric over a point's finished runs.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricStats {
    /// Mean, sample standard deviation and standard error of the mean
    /// (std / sqrt(n)) over the runs where the number is defined.
    pub mean: f64,
    pub std: f64,
    pub stderr: f64,
    /// Runs that gave a value (f_a/f_c: those with a collision).
    pub n: usize,
    /// The pooled estimate and its 95 % interval over all finished runs, for
    /// counts and frequencies (see [`pooling`]); None for other numbers, and
    /// where undefined.
    pub pooled: Option<Pooled>,
    /// Pearson's dispersion of the counts about the pooled rate (1 for
    /// Poisson counts; [`dispersion`]), for counts and frequencies of two
    /// runs or more.
    pub dispersion: Option<f64>,
}

/// A parameter point's statistics over its finished replicates.
#[derive(Debug, Clone)]
pub struct PointStats {
    pub point: String,
    /// The first case of the point (for its input values).
    pub first_case: usize,
    pub ok: usize,
    pub failed: usize,
    pub pending: usize,
    pub laminar: bool,
    /// Per METRICS entry.
    pub metrics: Vec<MetricStats>,
    /// Collisions over all finished runs of the point.
    pub collisions_total: u64,
    /// Why the point's numbers are imprecise (fewer than 30 collisions in all), if they are.
    pub warning: Option<String>,
}

impl PointStats {
    /// (mean, std) of a metric over the replicates.
    pub fn metric(&self, name: &str) -> (f64, f64) {
        self.stats(name)
            .map_or((f64::NAN, f64::NAN), |m| (m.mean, m.std))
    }

    pub fn stats(&self, name: &str) -> Option<&MetricStats> {
        METRICS
            .iter()
            .position(|m| m.0 == name)
            .map(|i| &self.metrics[i])
    }

    /// The pooled estimate of a count or frequency and its 95 % interval.
    pub fn pooled(&self, name: &str) -> Option<Pooled> {
        self.stats(name).and_then(|m| m.pooled)
    }
}

/// The statistics of every metric over `runs` (finished runs of one point).
pub fn metric_stats(runs: &[&Row]) -> Vec<MetricStats> {
    let column = |name: &str| -> Vec<f64> {
        let i = METRICS.iter().position(|m| m.0 == name).expect("a metric");
        runs.iter().map(|r| r.metrics[i]).collect()
    };
    // A count as read back from summary.json (a whole number; a missing one
    // leaves the pool undefined rather than counting as 0).
    let counts = |name: &str| -> Option<Vec<u64>> {
        column(name)
            .into_iter()
            .map(|v| (v.is_finite() && v >= 0.0).then_some(v as u64))
            .collect()
    };
    let times = column("end_time_s");
    let exposure =
        |per: &[f64]| -> Vec<f64> { per.iter().zip(&times).map(|(a, t)| a * t).collect() };
    let volumes: Vec<f64> = column("domain_edge_m").iter().map(|e| e.powi(3)).collect();
    let particles = column("particles_initial");
    (0..METRICS.len())
        .map(|m| {
            let v: Vec<f64> = runs
                .iter()
                .map(|r| r.metrics[m])
                .filter(|x| x.is_finite())
                .collect();
            let (mean, std) = mean_std(&v);
            let rate =
                |c: &str, e: Vec<f64>| counts(c).map(|c| (pool_rate(&c, &e), dispersion(&c, &e)));
            let (pooled, dispersion) = match pooling(METRICS[m].0) {
                None => None,
                Some(Pool::Count) => rate(METRICS[m].0, vec![1.0; runs.len()]),
                Some(Pool::PerVolumeTime(c)) => rate(c, exposure(&volumes)),
                Some(Pool::PerParticleTime(c)) => rate(c, exposure(&particles)),
                Some(Pool::Ratio(k, n)) => match (counts(k), counts(n)) {
                    (Some(k), Some(n)) => Some((pool_ratio(&k, &n), None)),
                    _ => None,
                },
            }
            .unwrap_or((None, None));
            MetricStats {
                mean,
                std,
                stderr: std / (v.len() as f64).sqrt(),
                n: v.len(),
                pooled,
                dispersion,
            }
        })
        .collect()
}

/// For an adaptive sweep's point that has all its `max_replicates` runs
/// and still not the precision asked for: how far it got (`f_c`, its pooled
/// value and interval).
fn short_of_target(
    sweep: &Sweep,
    f_c: Option<Pooled>,
    collisions: u64,
    runs: usize,
) -> Option<String> {
    let (target, max) = (sweep.spec.target_relative_ci?, sweep.spec.max_replicates?);
    let reached = relative_half_width_of(f_c);
    (runs >= max as usize && reached > target).then(|| {
        format!(
            "max_replicates = {max} reached with f_c known to +-{:.1} % (95 %), not the +-{:.1} % of \
             target_relative_ci ({collisions} collisions; {} would do for Poisson counts, more where \
             the runs scatter: see f_c_per_m3_s_dispersion)",
            100.0 * reached,
            100.0 * target,
            count_for_relative_ci(target)
        )
    })
}

/// Groups rows by parameter point, in case order.
pub fn point_stats(sweep: &Sweep, rows: &[Row]) -> Vec<PointStats> {
    let mut order: Vec<String> = Vec::new();
    let mut groups: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
    for r in rows {
        let p = &sweep.cases[r.case].point;
        if !groups.contains_key(p) {
            order.push(p.clone());
        }
        groups.entry(p.clone()).or_default().push(r);
    }
    order
        .into_iter()
        .map(|p| {
            let g = &groups[&p];
            let ok: Vec<&Row> = g
                .iter()
                .copied()
                .filter(|r| r.status == Status::Ok)
                .collect();
            let collisions_total = ok
                .iter()
                .map(|r| r.metric("collisions"))
                .filter(|c| c.is_finite())
                .sum::<f64>() as u64;
            let metrics = metric_stats(&ok);
            PointStats {
                first_case: g[0].case,
                ok: ok.len(),
                failed: g
                    .iter()
                    .filter(|r| matches!(r.status, Status::Failed(_)))
                    .count(),
                // A case run with other inputs waits for its rerun like a pending one.
                pending: g
                    .iter()
                    .filter(|r| matches!(r.status, Status::Pending | Status::Changed(_)))
                    .count(),
                laminar: ok.iter().any(|r| r.laminar),
                warning: few_collisions_warning(collisions_total, ok.len())
                    .into_iter()
                    .chain(short_of_target(
                        sweep,
                        metrics[METRICS
                            .iter()
                            .position(|m| m.0 == "f_c_per_m3_s")
                            .expect("f_c")]
                        .pooled,
                        collisions_total,
                        ok.len(),
                    ))
                    .reduce(|a, b| format!("{a}; {b}")),
                metrics,
                collisions_total,
                point: p,
            }
        })
        .collect()
}

fn csv_err(path: &Path) -> impl Fn(csv::Error) -> String + '_ {
    move |e| format!("cannot write {}: {e}", path.display())
}

/// A number for a table cell; empty where it is undefined (f_a/f_c without
/// collisions, a spread of one run).
fn num_cell(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// Writes `results.csv` and `stats.csv` into `out`.
pub fn write_tables(sweep: &Sweep, rows: &[Row], out: &Path) -> Result<(), String> {
    let path = out.join("results.csv");
    let e = csv_err(&path);
    // Each table is formatted whole, then moved into place: a reader (or a
    // second collecting job) never sees half of one.
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = ["index", "name", "point", "replicate", "seed"]
        .map(String::from)
        .to_vec();
    header.extend(sweep.keys.iter().cloned());
    header.extend(["status", "laminar", "error"].map(String::from));
    header.extend(METRICS.iter().map(|m| m.0.to_string()));
    w.write_record(&header).map_err(&e)?;
    for r in rows {
        let c = &sweep.cases[r.case];
        let mut rec = vec![
            c.index.to_string(),
            c.name.clone(),
            c.point.clone(),
            c.replicate.to_string(),
            c.seed.to_string(),
        ];
        rec.extend(c.values.iter().map(cell));
        rec.push(r.status.name().into());
        rec.push(r.laminar.to_string());
        rec.push(match &r.status {
            Status::Failed(m) => m.replace('\n', " "),
            Status::Changed(m) => format!("run with other inputs: {m}"),
            _ => String::new(),
        });
        rec.extend(r.metrics.iter().map(|&v| num_cell(v)));
        w.write_record(&rec).map_err(&e)?;
    }
    write_table(&path, w)?;

    let path = out.join("stats.csv");
    let e = csv_err(&path);
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(sweep.keys.iter().cloned());
    header.extend(["runs_ok", "runs_failed", "runs_pending", "laminar"].map(String::from));
    for m in METRICS {
        for part in ["mean", "std", "stderr", "n"] {
            header.push(format!("{}_{part}", m.0));
        }
        match pooling(m.0) {
            Some(Pool::Ratio(..)) => {
                for part in ["pooled", "pooled_ci95_low", "pooled_ci95_high"] {
                    header.push(format!("{}_{part}", m.0));
                }
            }
            Some(_) => {
                for part in [
                    "pooled",
                    "pooled_ci95_low",
                    "pooled_ci95_high",
                    "dispersion",
                ] {
                    header.push(format!("{}_{part}", m.0));
                }
            }
            None => {}
        }
    }
    header.push("warning".into());
    w.write_record(&header).map_err(&e)?;
    for p in point_stats(sweep, rows) {
        let mut rec = vec![p.point.clone()];
        rec.extend(sweep.cases[p.first_case].values.iter().map(cell));
        rec.extend([
            p.ok.to_string(),
            p.failed.to_string(),
            p.pending.to_string(),
            p.laminar.to_string(),
        ]);
        for (m, st) in METRICS.iter().zip(&p.metrics) {
            rec.extend([
                num_cell(st.mean),
                num_cell(st.std),
                num_cell(st.stderr),
                st.n.to_string(),
            ]);
            if let Some(pool) = pooling(m.0) {
                let (v, [lo, hi]) = st.pooled.unwrap_or((f64::NAN, [f64::NAN; 2]));
                rec.extend([num_cell(v), num_cell(lo), num_cell(hi)]);
                if !matches!(pool, Pool::Ratio(..)) {
                    rec.push(num_cell(st.dispersion.unwrap_or(f64::NAN)));
                }
            }
        }
        rec.push(p.warning.clone().unwrap_or_default());
        w.write_record(&rec).map_err(&e)?;
    }
    write_table(&path, w)
}

fn write_table(path: &Path, w: csv::Writer<Vec<u8>>) -> Result<(), String> {
    let bytes = w
        .into_inner()
        .map_err(|x| format!("cannot write {}: {x}", path.display()))?;
    crate::output::run_dir::write_file_atomically(path, &bytes)
}
