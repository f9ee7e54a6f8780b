//! A sweep as a Slurm job array (`sootpath sweep SWEEP --out DIR --slurm`,
//! docs/cluster.md): one array task per case that has not finished
//! (`--index $SLURM_ARRAY_TASK_ID`), then a collecting job that runs once
//! every task has ended, however it ended (`afterany`), and names the cases
//! still missing. The batch scripts are written into `DIR/slurm/` to be read
//! and resubmitted; the task logs go to `DIR/slurm/logs/`. Submitting again
//! submits only the cases that are neither finished nor still queued or
//! running in an earlier array of the same directory, so a case killed by
//! the scheduler is rerun and no finished case runs twice.

use crate::study::sweep::{self, Status, Sweep};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

/// What the array and the collecting job ask of Slurm.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// `--partition` (default: the cluster's default partition).
    pub partition: Option<String>,
    /// `--time` of each task and of the collecting job.
    pub time: Option<String>,
    /// `--mem` of each task.
    pub mem: Option<String>,
    /// `--cpus-per-task`, also each task's `--threads`.
    pub cpus_per_task: usize,
    /// At most this many tasks at once (`--array=...%N`).
    pub throttle: Option<usize>,
    /// Write the scripts only; submit nothing.
    pub dry_run: bool,
}

/// The sweep's own command-line settings that every task must repeat.
#[derive(Debug, Clone)]
pub struct SweepArgs {
    /// The sootpath binary the tasks run (on a shared file system).
    pub exe: PathBuf,
    pub set: Vec<String>,
    pub replicates: Option<u32>,
    pub force: bool,
}

/// What `submit` did.
#[derive(Debug, Clone)]
pub struct Submission {
    /// Case indices of the array (empty: nothing left to run).
    pub indices: Vec<usize>,
    /// Cases left out because an earlier array of this directory still has them queued or running.
    pub in_flight: Vec<usize>,
    pub array_script: PathBuf,
    pub collect_script: PathBuf,
    /// Job ids (None in a dry run or with nothing to run).
    pub array_job: Option<String>,
    pub collect_job: Option<String>,
}

/// The directory of the scripts, logs and job record in a sweep directory.
pub fn slurm_dir(out: &Path) -> PathBuf {
    out.join("slurm")
}

/// The record of submitted jobs: one line per submission,
/// `<array job id>\t<collect job id>\t<array spec>`.
const JOBS: &str = "jobs.tsv";

/// Checks the options, writes the scripts for the unfinished cases of
/// `sweep` into `out/slurm/` and, unless a dry run, submits them.
pub fn submit(
    sw: &Sweep,
    out: &Path,
    opts: &SlurmOptions,
    args: &SweepArgs,
) -> Result<Submission, String> {
    check_options(opts)?;
    if sw.adaptive() {
        return Err(format!(
            "--slurm: the sweep {} adds replicates until target_relative_ci is reached, so which \
             cases run depends on the results of earlier ones, which a job array cannot know in \
             advance; run it without --slurm, or use a fixed `replicates` for a job array",
            sw.path.display()
        ));
    }
    sweep::check_dir(sw, out, args.force, false)?;
    let rows = sweep::collect(sw, out)?;
    let changed: Vec<String> = rows
        .iter()
        .filter(|r| matches!(r.status, Status::Changed(_)))
        .map(|r| sw.cases[r.case].name.clone())
        .collect();
    if !changed.is_empty() && !args.force {
        return Err(format!(
            "--slurm: {} finished case(s) in {} were run with other inputs than the sweep gives \
             now ({}); pass --force to rerun them, or choose another --out",
            changed.len(),
            out.join("runs").display(),
            changed.join(", ")
        ));
    }
    let unfinished: Vec<usize> = rows
        .iter()
        .filter(|r| r.status != Status::Ok)
        .map(|r| r.case)
        .collect();
    sweep::write_manifest(sw, out, &args.set)?;
    let out = fs::canonicalize(out).map_err(|e| format!("--out {}: {e}", out.display()))?;
    let dir = slurm_dir(&out);
    let logs = dir.join("logs");
    fs::create_dir_all(&logs).map_err(|e| format!("cannot create {}: {e}", logs.display()))?;
    check_sbatch_path(&logs)?;
    let in_flight = if opts.dry_run {
        Vec::new()
    } else {
        queued_cases(&dir)?
    };
    let indices: Vec<usize> = unfinished
        .into_iter()
        .filter(|i| !in_flight.contains(i))
        .collect();
    let mut s = Submission {
        indices,
        in_flight,
        array_script: dir.join("array.sh"),
        collect_script: dir.join("collect.sh"),
        array_job: None,
        collect_job: None,
    };
    if s.indices.is_empty() {
        return Ok(s);
    }
    let sweep_file = fs::canonicalize(&sw.path).unwrap_or_else(|_| sw.path.clone());
    let spec = array_spec(&s.indices, opts.throttle);
    let (array, collect) = scripts(&sweep_file, &out, &spec, opts, args);
    crate::output::run_dir::write_file_atomically(&s.array_script, array.as_bytes())?;
    crate::output::run_dir::write_file_atomically(&s.collect_script, collect.as_bytes())?;
    if opts.dry_run {
        return Ok(s);
    }
    let array_job = sbatch(&[], &s.array_script)?;
    let dependency = format!("--dependency=afterany:{array_job}");
    let collect_job = sbatch(&[&dependency], &s.collect_script).map_err(|e| {
        format!(
            "the array job {array_job} was submitted, but the collecting job was not: {e}; \
             submit it by hand: sbatch {dependency} {}",
            s.collect_script.display()
        )
    })?;
    let record = dir.join(JOBS);
    let mut jobs = fs::read_to_string(&record).unwrap_or_default();
    jobs.push_str(&format!("{array_job}\t{collect_job}\t{spec}\n"));
    crate::output::run_dir::write_file_atomically(&record, jobs.as_bytes())?;
    s.array_job = Some(array_job);
    s.collect_job = Some(collect_job);
    Ok(s)
}

/// Refuses options Slurm would refuse (or misread), naming the option, the
/// value and the form expected.
fn check_options(o: &SlurmOptions) -> Result<(), String> {
    if let Some(t) = &o.time {
        if !is_slurm_time(t) {
            return Err(format!(
                "--time `{t}`: expected a Slurm time limit: MINUTES, MINUTES:SECONDS, \
                 HOURS:MINUTES:SECONDS, DAYS-HOURS, DAYS-HOURS:MINUTES or \
                 DAYS-HOURS:MINUTES:SECONDS (e.g. 30 or 2:00:00)"
            ));
        }
    }
    if let Some(m) = &o.mem {
        let digits = m.trim_end_matches(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't']);
        let suffix = m.len() - digits.len();
        if digits.is_empty() || suffix > 1 || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(format!(
                "--mem `{m}`: expected a memory size per task: a whole number with an optional \
                 unit K, M, G or T (megabytes without one), e.g. 2G or 500M"
            ));
        }
    }
    if let Some(p) = &o.partition {
        let ok = |b: u8| b.is_ascii_alphanumeric() || b"_-.,".contains(&b);
        if p.is_empty() || !p.bytes().all(ok) {
            return Err(format!(
                "--partition `{p}`: expected a partition name (letters, digits, `_`, `-`, `.`; \
                 several separated by commas), as `sinfo` lists them"
            ));
        }
    }
    if o.cpus_per_task == 0 {
        return Err("--cpus-per-task: expected at least 1".into());
    }
    if o.throttle == Some(0) {
        return Err("--throttle: expected at least 1 task at a time".into());
    }
    Ok(())
}

/// Slurm's time formats: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S, all whole numbers.
fn is_slurm_time(t: &str) -> bool {
    let number = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    if !parts.iter().all(|p| number(p)) {
        return false;
    }
    match days {
        Some(d) => number(d) && parts.len() <= 3,
        None => parts.len() <= 3,
    }
}

/// `#SBATCH` lines are split at white space: the log path must have none.
fn check_sbatch_path(p: &Path) -> Result<(), String> {
    let text = p.to_string_lossy();
    if text
        .chars()
        .any(|c| c.is_whitespace() || c == '"' || c == '\'')
    {
        return Err(format!(
            "--slurm: the path {} has a space or a quote, which a batch script's #SBATCH \
             --output line cannot carry; choose an --out whose absolute path has none",
            p.display()
        ));
    }
    Ok(())
}

/// The `--array` value: the indices as ranges (`0-3,7,9-10`), then `%N`.
pub fn array_spec(indices: &[usize], throttle: Option<usize>) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    while k < indices.len() {
        let start = indices[k];
        let mut end = start;
        while k + 1 < indices.len() && indices[k + 1] == end + 1 {
            k += 1;
            end = indices[k];
        }
        parts.push(if end == start {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        k += 1;
    }
    let mut spec = parts.join(",");
    if let Some(n) = throttle {
        spec.push_str(&format!("%{n}"));
    }
    spec
}

/// A word for a POSIX shell: single-quoted unless plainly safe.
fn shell_word(s: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "/._-=+:,@%".contains(c);
    if !s.is_empty() && s.chars().all(plain) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The array script and the collecting script.
fn scripts(
    sweep_file: &Path,
    out: &Path,
    spec: &str,
    o: &SlurmOptions,
    a: &SweepArgs,
) -> (String, String) {
    let stem = sweep_file
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    let job_name: String = stem
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let mut sweep_args = vec![
        shell_word(&a.exe.to_string_lossy()),
        "sweep".into(),
        shell_word(&sweep_file.to_string_lossy()),
        "--out".into(),
        shell_word(&out.to_string_lossy()),
    ];
    for s in &a.set {
        sweep_args.push(format!("--set {}", shell_word(s)));
    }
    if let Some(r) = a.replicates {
        sweep_args.push(format!("--replicates {r}"));
    }
    if a.force {
        sweep_args.push("--force".into());
    }
    let command = sweep_args.join(" ");
    // The collecting job reads summaries and draws figures: one CPU and
    // the cluster's default memory do.
    let resources = |cpus: usize, mem: bool| {
        let mut lines = vec![format!("#SBATCH --cpus-per-task={cpus}")];
        if let Some(p) = &o.partition {
            lines.push(format!("#SBATCH --partition={p}"));
        }
        if let Some(t) = &o.time {
            lines.push(format!("#SBATCH --time={t}"));
        }
        if let (Some(m), true) = (&o.mem, mem) {
            lines.push(format!("#SBATCH --mem={m}"));
        }
        lines.join("\n")
    };
    let logs = slurm_dir(out).join("logs");
    let array = format!(
        "#!/bin/bash\n\
         # One task of this job array per case of the sweep\n\
         #   {sweep}\n\
         # that had not finished when it was submitted (cases {spec}; `--list` names them).\n\
         # Each task runs its case into {runs}/<name>/, which appears whole or not at\n\
         # all; a task whose case another task has finished keeps that one's results.\n\
         # Written and submitted by `sootpath sweep ... --slurm`; running that again\n\
         # submits only the cases still missing.\n\
         #SBATCH --job-name=sootpath-{job_name}\n\
         #SBATCH --array={spec}\n\
         {res}\n\
         #SBATCH --output={logs}/case-%a-job-%A.out\n\
         set -eu\n\
         exec {command} --index \"$SLURM_ARRAY_TASK_ID\" --threads {threads}\n",
        sweep = sweep_file.display(),
        runs = out.join("runs").display(),
        res = resources(o.cpus_per_task, true),
        logs = logs.display(),
        threads = o.cpus_per_task,
    );
    let collect = format!(
        "#!/bin/bash\n\
         # Collects the sweep {sweep}\n\
         # into results.csv, stats.csv and figures/ of {out} once every task of its\n\
         # array job has ended, however it ended (submitted with\n\
         # --dependency=afterany:<array job id>); the log names the cases still\n\
         # missing and the command that submits only those.\n\
         #SBATCH --job-name=sootpath-{job_name}-collect\n\
         {res}\n\
         #SBATCH --output={logs}/collect-job-%j.out\n\
         set -eu\n\
         exec {command} --collect\n",
        sweep = sweep_file.display(),
        out = out.display(),
        res = resources(1, false),
        logs = logs.display(),
    );
    (array, collect)
}

/// Submits `script` with `sbatch --parsable`, returning the job id.
fn sbatch(extra: &[&str], script: &Path) -> Result<String, String> {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .output()
        .map_err(|e| {
            format!("cannot run sbatch: {e}; --slurm needs Slurm's sbatch on PATH (or --dry-run)")
        })?;
    let stdout = String::from_utf8_lossy(&o.stdout);
    // `--parsable` prints `<id>` or `<id>;<cluster>`.
    let id = stdout.trim().split(';').next().unwrap_or("").to_string();
    if !o.status.success() || id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!(
            "sbatch {} failed ({}): {}{}",
            script.display(),
            o.status,
            String::from_utf8_lossy(&o.stderr).trim(),
            stdout.trim()
        ));
    }
    Ok(id)
}

/// Cases of the arrays this directory submitted before (its job record)
/// that Slurm still has queued or running.
fn queued_cases(dir: &Path) -> Result<Vec<usize>, String> {
    let Ok(jobs) = fs::read_to_string(dir.join(JOBS)) else {
        return Ok(Vec::new());
    };
    let ours: Vec<&str> = jobs.lines().filter_map(|l| l.split('\t').next()).collect();
    if ours.is_empty() {
        return Ok(Vec::new());
    }
    // One line per array element (-r), `<array job id> <task id>`, of this
    // user's jobs; finished ones are no longer listed.
    let o = Command::new("squeue")
        .args(["--me", "-h", "-r", "-o", "%F %K"])
        .output()
        .map_err(|e| format!("cannot run squeue: {e}; --slurm needs Slurm on PATH"))?;
    if !o.status.success() {
        return Err(format!(
            "squeue failed ({}): {}; it tells which cases an earlier array still runs",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    let mut cases: Vec<usize> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| {
            let (job, task) = l.trim().split_once(' ')?;
            if !ours.contains(&job) {
                return None;
            }
            task.trim().parse().ok()
        })
        .collect();
    cases.sort_unstable();
    cases.dedup();
    Ok(cases)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs_are_ranges_with_the_throttle() {
        assert_eq!(array_spec(&[0, 1, 2, 3, 4, 5], Some(2)), "0-5%2");
        assert_eq!(array_spec(&[0, 2, 3, 4, 7, 9, 10], None), "0,2-4,7,9-10");
        assert_eq!(array_spec(&[5], Some(1)), "5%1");
    }

    #[test]
    fn slurm_times_are_recognised() {
        for ok in ["30", "30:00", "2:00:00", "1-0", "1-12:00", "2-00:30:00"] {
            assert!(is_slurm_time(ok), "{ok}");
        }
        for bad in ["", "2h", "1:2:3:4", "-5", "1-", "1-2:3:4:5", "a:b", "1.5"] {
            assert!(!is_slurm_time(bad), "{bad}");
        }
    }

    #[test]
    fn shell_words_survive_quotes_and_spaces() {
        assert_eq!(shell_word("/a/b.toml"), "/a/b.toml");
        assert_eq!(shell_word("name=\"a b\""), "'name=\"a b\"'");
        assert_eq!(shell_word("it's"), "'it'\\''s'");
        assert_eq!(shell_word(""), "''");
    }
}
