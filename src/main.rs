//! The `sootpath` command line. Errors are printed as one paragraph and the
//! process exits with status 2 (as ripgrep's `main() -> ExitCode` does).

use clap::{Parser, Subcommand};
use sootpath::commands::{all_threads, checkpoint_path};
use sootpath::input::config::Case;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, OnceLock};

/// Particle-by-particle collision, agglomeration and growth of soot-like
/// micro-particles (2-9 um) in a periodic box of turbulent gas (Ju, Bian & Wei 2020).
#[derive(Parser)]
#[command(name = "sootpath", version = sootpath::VERSION, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one case and write its results into a directory.
    #[command(override_usage = "sootpath run <CASE> --out <DIR> [OPTIONS]\n       \
                                sootpath run --resume <DIR> [--threads N] [--force] [--quiet]")]
    Run {
        /// The case file (TOML; see cases/paper/baseline.toml). Required, unless --resume.
        #[arg(required_unless_present = "resume")]
        case: Option<PathBuf>,
        /// Output directory; required, unless --resume. Refused if it exists and is not
        /// empty, unless --force. With run.checkpoint_interval_s > 0, checkpoints go to
        /// DIR.checkpoint.json.
        #[arg(long, value_name = "DIR", required_unless_present = "resume")]
        out: Option<PathBuf>,
        /// Continue the interrupted run of output directory DIR from its last
        /// checkpoint (DIR.checkpoint.json) to the results an uninterrupted run gives.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["case", "out", "set", "seed"])]
        resume: Option<PathBuf>,
        /// Override any case key by its dotted path, e.g. --set particles.count=10000.
        /// May be given many times; values are TOML; a bare word or path (paper, pipe.vtm) is
        /// taken as a string, anything else that is not TOML is refused (quote strings: 'name="a b"').
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Seed of every random stream (overrides run.seed).
        #[arg(long)]
        seed: Option<u64>,
        /// Worker threads; results do not depend on it (default: all cores).
        #[arg(long, value_parser = threads_arg, allow_hyphen_values = true)]
        threads: Option<usize>,
        /// Replace a non-empty output directory.
        #[arg(long)]
        force: bool,
        /// No progress bar and no info notes: only warnings, errors and the final line.
        #[arg(long)]
        quiet: bool,
    },
    /// Print the gas and turbulence a case resolves to (k, epsilon, u', Kolmogorov
    /// scales, T_L, Re) and the Stokes numbers of its particle size, without running it.
    Turbulence {
        /// The case file; without one, the paper's baseline case.
        case: Option<PathBuf>,
        /// Override any case key, e.g. --set turbulence.source=openfoam --set turbulence.file=pipe.vtm
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Run a parameter sweep: every case into DIR/runs/<name>/, then DIR/results.csv,
    /// DIR/stats.csv and the sweep's figures in DIR/figures/. Rerunning resumes: cases
    /// whose run directory has a summary.json are skipped.
    Sweep {
        /// The sweep file (TOML; see cases/paper/*.toml).
        sweep: PathBuf,
        /// Output directory of the sweep.
        #[arg(long)]
        out: PathBuf,
        /// Threads in all, shared out between concurrent cases (default: all cores).
        #[arg(long, value_parser = threads_arg, allow_hyphen_values = true, conflicts_with = "slurm")]
        threads: Option<usize>,
        /// Print every case's index, name and overrides, and run nothing.
        #[arg(long)]
        list: bool,
        /// Run the sweep as a Slurm job array: write DIR/slurm/array.sh (one task per
        /// unfinished case) and DIR/slurm/collect.sh (after every task has ended), submit
        /// them with sbatch and print the job ids. Again later: submits only the cases
        /// still missing (docs/cluster.md).
        #[arg(long, conflicts_with_all = ["list", "index", "collect"])]
        slurm: bool,
        /// With --slurm: the partition of the jobs.
        #[arg(long, requires = "slurm")]
        partition: Option<String>,
        /// With --slurm: the time limit of each task, e.g. 30 (minutes) or 2:00:00.
        #[arg(long, requires = "slurm")]
        time: Option<String>,
        /// With --slurm: the memory of each task, e.g. 2G.
        #[arg(long, requires = "slurm")]
        mem: Option<String>,
        /// With --slurm: CPUs of each task, and its threads.
        #[arg(long, requires = "slurm", default_value_t = 1, value_parser = threads_arg, allow_hyphen_values = true)]
        cpus_per_task: usize,
        /// With --slurm: at most N tasks at once (the array's %N).
        #[arg(long, value_name = "N", requires = "slurm")]
        throttle: Option<usize>,
        /// With --slurm: write the batch scripts and print how to submit them; submit nothing.
        #[arg(long, requires = "slurm")]
        dry_run: bool,
        /// Run only case I (e.g. a Slurm job-array task: --index $SLURM_ARRAY_TASK_ID);
        /// the tables are left to a later --collect.
        #[arg(long, value_name = "I", conflicts_with = "collect")]
        index: Option<usize>,
        /// Run nothing: rebuild the tables and figures from the finished run directories.
        #[arg(long)]
        collect: bool,
        /// Override a case key in every case (before the varied keys), e.g.
        /// --set collision.detection=paper.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Replace the sweep file's `replicates` (runs per parameter point).
        #[arg(long, value_name = "R")]
        replicates: Option<u32>,
        /// Only errors and the final line.
        #[arg(long)]
        quiet: bool,
        /// Write into a directory another sweep (or nothing) made, and rerun finished
        /// cases whose inputs changed (otherwise refused, by name).
        #[arg(long)]
        force: bool,
    },
    /// The growth story of the largest (or a given) particle of a finished run directory:
    /// whom it absorbed and when, its diameter after each merge, its lineage tree and the
    /// three growth-path counts; and, from an exact re-run of the recorded case, the
    /// trajectories of it and its constituents (CSV and VTK polylines).
    Story {
        /// A finished run directory (from `sootpath run` or DIR/runs/<name> of a sweep).
        dir: PathBuf,
        /// The particle id (default: the largest survivor).
        #[arg(long)]
        particle: Option<u32>,
        /// Prefix of the files written (default: DIR/story_<id>): <prefix>_story.csv,
        /// _lineage.csv, _growth_paths.csv, the figure _story.svg and _story.png, and
        /// from the re-run _trajectories.csv and _trajectories.vtp.
        #[arg(long, value_name = "FILE_PREFIX")]
        out: Option<PathBuf>,
        /// Threads of the re-run (results do not depend on it; default: all cores).
        #[arg(long, value_parser = threads_arg, allow_hyphen_values = true)]
        threads: Option<usize>,
        /// Skip the re-run: no trajectories.
        #[arg(long)]
        no_trajectories: bool,
    },
    /// Figures of a finished run directory into DIR/figures/ (SVG and PNG): N(t)/N0, the
    /// mean and largest diameter and the collision rate per output interval (with its
    /// Poisson 95 % interval) against time, and the size distribution at four output times.
    Plot {
        /// A finished run directory (from `sootpath run` or DIR/runs/<name> of a sweep).
        dir: PathBuf,
    },
}

/// `--threads`: a whole number of at least 1 (clap would take `-1` for an option).
fn threads_arg(s: &str) -> Result<usize, String> {
    match s.trim().parse::<i64>() {
        Ok(n) if n >= 1 => Ok(n as usize),
        _ => Err(format!(
            "expected a whole number of worker threads, at least 1 (got `{s}`)"
        )),
    }
}

/// What became of standard output: 0 = fine, 1 = the reader went away (a
/// broken pipe, e.g. `sootpath story DIR | head -1`), 2 = another error.
static STDOUT_STATE: AtomicU8 = AtomicU8::new(0);
static STDOUT_ERROR: OnceLock<String> = OnceLock::new();

/// Writes to standard output. A broken pipe ends the output quietly, as Unix
/// tools do: later output is dropped, the work itself goes on (files are still
/// written) and the exit status is the work's. Any other write error is
/// reported when the command ends.
fn say_str(text: &str) {
    if STDOUT_STATE.load(Ordering::Relaxed) != 0 {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            STDOUT_STATE.store(1, Ordering::Relaxed);
        } else {
            let _ = STDOUT_ERROR.set(format!("cannot write to standard output: {e}"));
            STDOUT_STATE.store(2, Ordering::Relaxed);
        }
    }
}

/// `println!` through [`say_str`].
macro_rules! say {
    ($($t:tt)*) => {
        say_str(&format!("{}\n", format_args!($($t)*)))
    };
}

fn main() -> ExitCode {
    if let Err(e) = sootpath::cpu::check() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            case,
            out,
            resume,
            set,
            seed,
            threads,
            force,
            quiet,
        } => match (resume, case, out) {
            (Some(dir), _, _) => resume_run(&dir, threads, force, quiet),
            (None, Some(case), Some(out)) => run(&case, &out, set, seed, threads, force, quiet),
            _ => Err("expected a case file and --out DIR, or --resume DIR".into()),
        },
        Command::Turbulence { case, set, json } => turbulence(case.as_deref(), &set, json),
        Command::Sweep {
            sweep,
            out,
            slurm,
            partition,
            time,
            mem,
            cpus_per_task,
            throttle,
            dry_run,
            set,
            replicates,
            force,
            ..
        } if slurm => slurm_command(
            &sweep,
            &out,
            &sootpath::study::slurm::SlurmOptions {
                partition,
                time,
                mem,
                cpus_per_task,
                throttle,
                dry_run,
            },
            set,
            replicates,
            force,
        ),
        Command::Sweep {
            sweep,
            out,
            threads,
            list,
            index,
            collect,
            set,
            replicates,
            quiet,
            force,
            ..
        } => sweep_command(
            &sweep, &out, threads, list, index, collect, &set, replicates, quiet, force,
        ),
        Command::Story {
            dir,
            particle,
            out,
            threads,
            no_trajectories,
        } => story_command(&dir, particle, out, threads, no_trajectories),
        Command::Plot { dir } => plot_command(&dir),
    };
    let result = result.and_then(|()| match STDOUT_ERROR.get() {
        Some(e) => Err(e.clone()),
        None => Ok(()),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

fn load(case: Option<&Path>, set: &[String]) -> Result<Case, String> {
    sootpath::commands::load_case(case, set)
}

fn run(
    case_path: &Path,
    out: &Path,
    mut set: Vec<String>,
    seed: Option<u64>,
    threads: Option<usize>,
    force: bool,
    quiet: bool,
) -> Result<(), String> {
    if let Some(s) = seed {
        set.push(format!("run.seed={s}"));
    }
    let case = load(Some(case_path), &set)?;
    // Refuse a bad output directory and claim it before spending the run on
    // it (checked again under the claim, in run_case; the claim is held
    // until the results are in place).
    sootpath::output::run_dir::check_target(out, force)?;
    let _claim = sootpath::output::run_dir::lock_output(out)?;
    let interrupt = interrupt_flag();
    let progress =
        !quiet && (case.particles.count() as u64).saturating_mul(case.steps()) > 2_000_000;
    let origin = case_path.display().to_string();
    let result = sootpath::commands::run_case(
        &case,
        &origin,
        out,
        threads,
        force,
        progress,
        Some(&interrupt),
    )
    .map_err(|e| resume_hint(e, &interrupt, &checkpoint_path(out), out))?;
    finish_run(out, &result, force, quiet, &checkpoint_path(out))
}

/// An interrupted run's error, with the command that continues it where a
/// checkpoint was kept, or how to make the next one resumable.
fn resume_hint(message: String, interrupt: &AtomicBool, checkpoint: &Path, out: &Path) -> String {
    if !interrupt.load(Ordering::SeqCst) {
        return message;
    }
    if checkpoint.is_file() {
        format!(
            "{message}; continue it with `sootpath run --resume {}`",
            out.display()
        )
    } else {
        format!(
            "{message}; no checkpoint was kept (run.checkpoint_interval_s > 0 keeps one, so that \
             `sootpath run --resume {}` can continue)",
            out.display()
        )
    }
}

/// `sootpath run --resume DIR`: the run continues from DIR.checkpoint.json.
fn resume_run(dir: &Path, threads: Option<usize>, force: bool, quiet: bool) -> Result<(), String> {
    let checkpoint = checkpoint_path(dir);
    if !checkpoint.is_file() {
        return Err(format!(
            "{}: no checkpoint to resume: expected {} (written when run.checkpoint_interval_s > 0)",
            dir.display(),
            checkpoint.display()
        ));
    }
    sootpath::output::run_dir::check_target(dir, force)?;
    let _claim = sootpath::output::run_dir::lock_output(dir)?;
    sootpath::output::run_dir::check_target(dir, force)?;
    let threads = all_threads(threads)?;
    let saved = sootpath::run::Checkpoint::read(&checkpoint).map_err(|e| e.to_string())?;
    let interrupt = interrupt_flag();
    let case = saved.case.clone();
    let control = sootpath::run::RunControl {
        threads,
        progress: !quiet,
        interrupt: Some(&interrupt),
        checkpoint: case.checkpoint_every().map(|_| checkpoint.as_path()),
    };
    let result = sootpath::run::resume(saved, &control).map_err(|e| {
        resume_hint(
            format!("{}: {e}", checkpoint.display()),
            &interrupt,
            &checkpoint,
            dir,
        )
    })?;
    finish_run(dir, &result, force, quiet, &checkpoint)
}

/// Writes the run directory, then removes the run's checkpoint.
fn finish_run(
    out: &Path,
    result: &sootpath::run::RunResult,
    force: bool,
    quiet: bool,
    checkpoint: &Path,
) -> Result<(), String> {
    if !quiet {
        for n in &result.resolved.notes {
            eprintln!("info: {n}");
        }
    }
    for w in &result.resolved.warnings {
        eprintln!("warning: {w}");
    }
    sootpath::commands::finish_run(out, result, force, checkpoint)?;
    let s = sootpath::output::run_dir::summary(result);
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    // A count or frequency with its 95 % interval, as summary.json has them.
    let count = |k: &str| {
        let ci = &s["counts"][format!("{k}_ci95")];
        format!("{} [{:.1}, {:.1}]", s["counts"][k], f(&ci[0]), f(&ci[1]))
    };
    let ci = |k: &str, show: fn(f64) -> String| {
        let v = &s["frequencies"][format!("{k}_ci95")];
        format!("[{}, {}]", show(f(&v[0])), show(f(&v[1])))
    };
    let stopped = if s["run"]["stopped_by"] == "run.stop_at_collisions" {
        format!(
            " (stopped by run.stop_at_collisions at t = {:.4e} s)",
            f(&s["run"]["end_time_s"])
        )
    } else {
        String::new()
    };
    // The reminder of summary.json's motion.note, short: a langevin rate is
    // kinetic theory's, far above what correlated turbulence gives.
    let model = if s["motion"]["note"].is_string() {
        format!(
            "; langevin motion: rates of kinetic theory, {} x Saffman-Turner here (docs/model.md section 9)",
            sootpath::output::rates::significant(
                f(&s["theory"]["kinetic_collisions"]) / f(&s["theory"]["saffman_turner_collisions"]),
                2
            )
        )
    } else {
        String::new()
    };
    eprintln!(
        "{} steps{stopped}, {} collisions ({} agglomerations, {} friction); f_c = {:.4e} {} /m^3/s, \
         f_a/f_c {}; 95 % intervals in brackets; d in [{:.3}, {:.3}] um; {:.2} s; results in {}{model}",
        s["run"]["steps"],
        count("collisions"),
        count("agglomerations"),
        count("friction_collisions"),
        f(&s["frequencies"]["f_c_per_m3_s"]),
        ci("f_c_per_m3_s", |v| format!("{v:.3e}")),
        match s["frequencies"]["f_a_over_f_c"].as_f64() {
            Some(r) => format!("= {r:.4} {}", ci("f_a_over_f_c", |v| format!("{v:.3}"))),
            None => "undefined (no collision)".into(),
        },
        f(&s["particles"]["d_min_m"]) * 1e6,
        f(&s["particles"]["d_max_m"]) * 1e6,
        result.wall_time_s,
        out.display()
    );
    Ok(())
}

fn interrupt_flag() -> Arc<AtomicBool> {
    let interrupt = Arc::new(AtomicBool::new(false));
    let flag = interrupt.clone();
    // A second Ctrl-C while the first is honoured kills the process as usual.
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    interrupt
}

#[allow(clippy::too_many_arguments)]
fn sweep_command(
    path: &Path,
    out: &Path,
    threads: Option<usize>,
    list: bool,
    index: Option<usize>,
    collect: bool,
    set: &[String],
    replicates: Option<u32>,
    quiet: bool,
    force: bool,
) -> Result<(), String> {
    use sootpath::study::sweep;
    let sw = sweep::Sweep::load_with(path, set, replicates)?;
    sw.check_index(index)?;
    if list {
        return match sweep::write_list(&sw, index, &mut std::io::stdout().lock()) {
            // A closed pipe (`| head`) ends the listing, as Unix tools do.
            Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(format!("stdout: {e}")),
            _ => Ok(()),
        };
    }
    let mut failed_now = Vec::new();
    if collect {
        sweep::check_dir(&sw, out, force, true)?;
    } else {
        let interrupt = interrupt_flag();
        let mut control = sweep::SweepControl::new(all_threads(threads)?);
        control.only = index;
        control.interrupt = Some(&interrupt);
        control.quiet = quiet;
        control.force = force;
        let started = std::time::Instant::now();
        let o = sweep::run_sweep_with(&sw, out, &control, set)?;
        if !quiet {
            eprintln!(
                "ran {}, skipped {} already finished, {} failed; {:.1} s",
                o.ran,
                o.skipped,
                o.failed.len(),
                started.elapsed().as_secs_f64()
            );
        }
        if o.interrupted {
            return Err(format!(
                "interrupted: finished cases are kept in {}; rerun the same command to resume",
                out.join("runs").display()
            ));
        }
        failed_now = o.failed;
        if index.is_some() {
            return match failed_now.first() {
                Some((name, e)) => Err(format!("case {name} failed: {e}")),
                None => Ok(()),
            };
        }
    }
    let tables = sootpath::commands::write_sweep_tables(&sw, out)?;
    // Points too imprecise to read, as a run's warnings are shown.
    for w in &tables.warnings {
        eprintln!("warning: {w}");
    }
    let figures = sootpath::study::plot::draw_figures(&sw, &tables.rows, out)?;
    let (ok, failed, pending, changed) = tables.tally();
    if collect && ok < tables.rows.len() {
        // The collecting job of a job array says what the array left undone.
        let missing: Vec<String> = tables
            .rows
            .iter()
            .filter(|r| r.status != sweep::Status::Ok)
            .map(|r| {
                format!(
                    "{} ({}, {})",
                    r.case,
                    sw.cases[r.case].name,
                    r.status.name()
                )
            })
            .collect();
        eprintln!(
            "missing cases: {}; `sootpath sweep {} --out {} --slurm` submits only those",
            missing.join(", "),
            path.display(),
            out.display()
        );
    }
    // The final line, also under --quiet (the help promises it).
    eprintln!(
        "{ok} of {} cases finished, {failed} failed, {pending} pending, {changed} run with other inputs; \
         tables in {}, {} figure files in {}",
        tables.rows.len(),
        out.join("results.csv").display(),
        figures.len(),
        out.join("figures").display()
    );
    tables.verdict(&sw, &failed_now)
}

fn slurm_command(
    path: &Path,
    out: &Path,
    opts: &sootpath::study::slurm::SlurmOptions,
    set: Vec<String>,
    replicates: Option<u32>,
    force: bool,
) -> Result<(), String> {
    use sootpath::study::slurm;
    let sw = sootpath::study::sweep::Sweep::load_with(path, &set, replicates)?;
    let exe = std::env::current_exe()
        .map_err(|e| format!("cannot tell where this sootpath binary is: {e}"))?;
    let args = slurm::SweepArgs {
        exe,
        set,
        replicates,
        force,
    };
    let s = slurm::submit(&sw, out, opts, &args)?;
    let n = sw.cases.len();
    if !s.in_flight.is_empty() {
        say!(
            "{} case(s) are still queued or running in an earlier array of {} (indices {}): not submitted again",
            s.in_flight.len(),
            out.display(),
            slurm::array_spec(&s.in_flight, None)
        );
    }
    if s.indices.is_empty() {
        say!(
            "nothing to submit: {} of {n} cases have finished, the others are queued or running; \
             `sootpath sweep {} --out {} --collect` rebuilds the tables",
            n - s.in_flight.len(),
            path.display(),
            out.display()
        );
        return Ok(());
    }
    let cases = format!(
        "{} of {n} cases (indices {})",
        s.indices.len(),
        slurm::array_spec(&s.indices, None)
    );
    match (&s.array_job, &s.collect_job) {
        (Some(array), Some(collect)) => {
            say!("submitted array job {array}: {cases}, one task each");
            say!("submitted collect job {collect}: runs when every task has ended (afterany)");
            say!(
                "batch scripts: {} and {}",
                s.array_script.display(),
                s.collect_script.display()
            );
            say!("logs: {}", s.array_script.with_file_name("logs").display());
            say!("watch them: squeue -j {array},{collect}");
        }
        _ => {
            say!("wrote the batch scripts for {cases}; submit them with:");
            say!("  jid=$(sbatch --parsable {})", s.array_script.display());
            say!(
                "  sbatch --dependency=afterany:$jid {}",
                s.collect_script.display()
            );
        }
    }
    Ok(())
}

fn story_command(
    dir: &Path,
    particle: Option<u32>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    no_trajectories: bool,
) -> Result<(), String> {
    use sootpath::study::story;
    let run = story::load_run_dir(dir)?;
    let s = story::story(&run, particle)?;
    say_str(&s.text());
    // Everything is checked (the directory, then the re-run) before any file is written.
    let trajectories = if no_trajectories {
        None
    } else {
        Some(story::trace(&run, &s, all_threads(threads)?).map_err(|e| {
            format!(
                "{e}; the trajectories need an exact re-run of the recorded case: \
                     `--no-trajectories` writes the story and its figure without it"
            )
        })?)
    };
    let prefix = out.unwrap_or_else(|| dir.join(format!("story_{}", s.history.id)));
    let mut files = story::write_story(&s, &prefix)?;
    if let Some(t) = &trajectories {
        files.extend(story::write_trajectories(&s, t, &prefix)?);
        say!(
            "\nRe-run reproduced the recorded {} collisions and {} events exactly; trajectories of {} particles recorded.",
            run.summary["counts"]["collisions"],
            run.events.len(),
            t.ids.len()
        );
    }
    let size = sootpath::study::story_plot::PictureSize::default();
    files.extend(sootpath::study::story_plot::draw_story(
        &s,
        trajectories.as_ref(),
        &prefix,
        &size,
    )?);
    say!("\nWritten:");
    for f in files {
        say!("  {}", f.display());
    }
    Ok(())
}

fn plot_command(dir: &Path) -> Result<(), String> {
    let files = sootpath::study::run_plot::plot_run_dir(dir)?;
    say!("Written:");
    for f in files {
        say!("  {}", f.display());
    }
    Ok(())
}

/// The OpenFOAM sample of `sootpath turbulence`, one `key value` line per
/// entry (nested entries as `outer.inner`), instead of one raw JSON line.
fn openfoam_lines(v: &serde_json::Value, prefix: &str) {
    use serde_json::Value;
    let Value::Object(fields) = v else {
        return;
    };
    // Its warnings are the run's, printed as such below.
    for (k, v) in fields.iter().filter(|(k, _)| k.as_str() != "warnings") {
        let key = format!("{prefix}{k}");
        match v {
            // A value read from a file, with where it came from.
            Value::Object(o) if o.contains_key("value") && o.contains_key("source") => {
                say!(
                    "  {key:<26}{} (from {})",
                    plain(&o["value"]),
                    plain(&o["source"])
                )
            }
            Value::Object(_) => openfoam_lines(v, &format!("{key}.")),
            _ => say!("  {key:<26}{}", plain(v)),
        }
    }
}

/// A JSON value as text: strings without quotes, arrays as `[a, b, c]`.
fn plain(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(a) => {
            format!("[{}]", a.iter().map(plain).collect::<Vec<_>>().join(", "))
        }
        // Short numbers as they are (2, 357, 0.0412), long ones to 6 figures.
        serde_json::Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() && format!("{x}").len() > 8 => format!("{x:.5e}"),
            Some(x) => format!("{x}"),
            None => n.to_string(),
        },
        other => other.to_string(),
    }
}

fn turbulence(case: Option<&Path>, set: &[String], json: bool) -> Result<(), String> {
    let case_data = load(case, set)?;
    let origin = case.map_or("built-in baseline".into(), |p| p.display().to_string());
    let r = sootpath::run::resolve(&case_data).map_err(|e| format!("{origin}: {e}"))?;
    let (g, t, s) = (&r.settings.gas, &r.turbulence, &r.stokes);
    if json {
        let v = sootpath::commands::turbulence_json(&r);
        say!(
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    say!("source                      {}", t.source);
    if let Some(of) = &t.openfoam {
        say!("openfoam sample:");
        openfoam_lines(of, "");
    }
    say!("gas temperature             {:.2} K", g.temperature_k);
    say!("gas density                 {:.5} kg/m^3", g.density_kg_m3);
    say!(
        "kinematic viscosity nu      {:.5e} m^2/s",
        g.kinematic_viscosity_m2_s
    );
    say!(
        "pipe Reynolds number        {:.0}{}",
        t.reynolds_number,
        if t.laminar { " (laminar)" } else { "" }
    );
    say!("k                           {:.5e} m^2/s^2", t.k_m2_s2);
    say!(
        "epsilon                     {:.5e} m^2/s^3",
        t.epsilon_m2_s3
    );
    say!("u' = sqrt(2k/3)             {:.5e} m/s", t.u_rms_m_s);
    say!(
        "Kolmogorov length eta       {:.5e} m",
        t.kolmogorov_length_m
    );
    say!("Kolmogorov time tau_eta     {:.5e} s", t.kolmogorov_time_s);
    say!(
        "Kolmogorov velocity v_eta   {:.5e} m/s",
        t.kolmogorov_velocity_m_s
    );
    say!(
        "Lagrangian time T_L         {:.5e} s (c_T = {})",
        t.lagrangian_time_s,
        t.lagrangian_time_coefficient
    );
    say!("particle diameter           {:.3e} m", s.diameter_m);
    say!("relaxation time tau_p       {:.5e} s", s.relaxation_time_s);
    say!("Stk (paper eq. 12)          {:.5e}", s.paper_eq12);
    say!("St_eta = tau_p/tau_eta      {:.5e}", s.kolmogorov);
    say!("St_L = tau_p/T_L            {:.5e}", s.lagrangian);
    let th = &r.theory;
    say!(
        "expected collisions per run: kinetic theory {:.4e}, Saffman-Turner {:.4e} (g_0 = {:.4})",
        th.kinetic_collisions,
        th.saffman_turner_collisions,
        th.contact_g0
    );
    if let Some(f) = &r.field {
        say!(
            "correlated field            {} modes, <A_ij A_ij> nu/eps = {:.6}, rms |u_f| = {:.4e} m/s, rms |a_b| = {:.4e} m/s^2",
            f.modes, f.gradient_variance_ratio, f.rms_velocity_m_s, f.box_acceleration_rms_m_s2
        );
    }
    for n in &r.notes {
        say!("info: {n}");
    }
    for w in &r.warnings {
        say!("warning: {w}");
    }
    Ok(())
}
