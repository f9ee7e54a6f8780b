//! The work of the `run`, `turbulence` and `sweep` commands as library
//! functions, without their printing: the command line (main.rs) and the
//! Python package (docs/python.md) both call these, so that a case run either
//! way gives the same files and a mistake the same message.

use crate::input::config::Case;
use crate::run::{Resolved, RunControl, RunResult};
use crate::study::sweep::{self, Row, Status, Sweep};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// The paper's baseline case, the case of `sootpath turbulence` without one.
pub const BASELINE: &str = include_str!("../cases/paper/baseline.toml");

/// Reads a case file with `KEY=VALUE` overrides, or the built-in baseline
/// without a file.
pub fn load_case(case: Option<&Path>, set: &[String]) -> Result<Case, String> {
    match case {
        Some(path) => Case::load(path, set),
        None => Case::from_toml_str(BASELINE, "built-in cases/paper/baseline.toml", set),
    }
    .map_err(|e| e.to_string())
}

/// `--threads`, or every core.
pub fn all_threads(threads: Option<usize>) -> Result<usize, String> {
    let t = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if t == 0 {
        return Err("--threads must be at least 1".into());
    }
    Ok(t)
}

/// Where the checkpoints of a run into `out` go: `out.checkpoint.json`.
pub fn checkpoint_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".checkpoint.json");
    out.with_file_name(name)
}

/// Runs `case` (read from `origin`, which names it in errors) for a run
/// directory `out`, refusing a bad `out` before the run is spent on it.
/// Nothing is written but checkpoints: [`finish_run`] writes the results.
pub fn run_case(
    case: &Case,
    origin: &str,
    out: &Path,
    threads: Option<usize>,
    force: bool,
    progress: bool,
    interrupt: Option<&AtomicBool>,
) -> Result<RunResult, String> {
    crate::output::run_dir::check_target(out, force)?;
    let threads = all_threads(threads)?;
    let checkpoint = checkpoint_path(out);
    let control = RunControl {
        threads,
        progress,
        interrupt,
        checkpoint: case.checkpoint_every().map(|_| checkpoint.as_path()),
    };
    crate::run::run(case, &control).map_err(|e| format!("{origin}: {e}"))
}

/// Writes the run directory, then removes the run's checkpoint.
pub fn finish_run(
    out: &Path,
    result: &RunResult,
    force: bool,
    checkpoint: &Path,
) -> Result<(), String> {
    crate::output::run_dir::write_run(out, result, force)?;
    // The results are whole: the checkpoint has served.
    if checkpoint.exists() {
        std::fs::remove_file(checkpoint).map_err(|e| {
            format!(
                "{}: cannot remove the checkpoint: {e}",
                checkpoint.display()
            )
        })?;
    }
    Ok(())
}

/// `sootpath turbulence --json`: the gas and turbulence a case resolves to.
pub fn turbulence_json(r: &Resolved) -> serde_json::Value {
    serde_json::json!({
        "gas": r.settings.gas, "turbulence": r.turbulence, "stokes": r.stokes,
        "theory": r.theory, "field": r.field, "dns": r.dns, "notes": r.notes, "warnings": r.warnings,
    })
}

/// A sweep's tables, written from its run directories.
pub struct SweepTables {
    pub rows: Vec<Row>,
    /// Points too imprecise to read (as in stats.csv's `warning` column).
    pub warnings: Vec<String>,
}

/// Collects the finished run directories of `sw` under `out` into
/// results.csv and stats.csv (the figures, drawn from `rows`, come after
/// the warnings are shown).
pub fn write_sweep_tables(sw: &Sweep, out: &Path) -> Result<SweepTables, String> {
    let rows = sweep::collect(sw, out)?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    sweep::write_tables(sw, &rows, out)?;
    let warnings = sweep::point_stats(sw, &rows)
        .into_iter()
        .filter_map(|p| p.warning.map(|w| format!("point {}: {w}", p.point)))
        .collect();
    Ok(SweepTables { rows, warnings })
}

impl SweepTables {
    /// Cases finished, failed, pending and run with other inputs.
    pub fn tally(&self) -> (usize, usize, usize, usize) {
        let count = |f: fn(&Status) -> bool| self.rows.iter().filter(|r| f(&r.status)).count();
        let ok = count(|s| *s == Status::Ok);
        let failed = count(|s| matches!(s, Status::Failed(_)));
        let changed = count(|s| matches!(s, Status::Changed(_)));
        (ok, failed, self.rows.len() - ok - failed - changed, changed)
    }

    /// The sweep's error, if any case was run with other inputs or failed
    /// (`failed_now`: cases that failed in this invocation).
    pub fn verdict(&self, sw: &Sweep, failed_now: &[(String, String)]) -> Result<(), String> {
        let names = |f: fn(&Status) -> bool| -> Vec<&str> {
            self.rows
                .iter()
                .filter(|r| f(&r.status))
                .map(|r| sw.cases[r.case].name.as_str())
                .collect()
        };
        let changed = names(|s| matches!(s, Status::Changed(_)));
        if !changed.is_empty() {
            return Err(format!(
                "{} finished case(s) were run with other inputs than the sweep gives now ({}): they are \
                 marked `changed` in results.csv; rerun the sweep with --force to rerun them",
                changed.len(),
                changed.join(", ")
            ));
        }
        let failed = names(|s| matches!(s, Status::Failed(_)));
        if !failed.is_empty() || !failed_now.is_empty() {
            return Err(format!(
                "{} case(s) failed ({}); their errors are in results.csv and runs/<name>.error; \
                 rerunning the sweep retries them",
                failed.len(),
                failed.join(", ")
            ));
        }
        Ok(())
    }
}
