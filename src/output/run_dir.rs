//! The files of a run directory (docs/model.md section 7), written into a
//! temporary directory beside the target and swapped into place only when
//! complete, so a crash, a kill or Ctrl-C never leaves a half-written or
//! half-replaced result directory.

use crate::input::config::MotionModel;
use crate::lineage::{Fate, Merge};
use crate::output::csv_text::{decimal_multiple, Record, TextRow};
use crate::physics::uncertainty::{poisson_ci95, wilson_ci95};
use crate::run::RunResult;
use crate::simulation::{CollisionEvent, Outcome};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Refuses, before a run is spent on it, an output path that cannot take
/// its results: one that names no directory of its own (`.`, `..`, `/`, a
/// path ending in `..`), the working directory or one above it when it would
/// be replaced, a file, a non-empty directory without `force`, and a place
/// where nothing can be created (probed in the nearest existing ancestor).
pub fn check_target(dir: &Path, force: bool) -> Result<(), String> {
    if dir.as_os_str().is_empty() || dir.file_name().is_none() {
        return Err(format!(
            "output directory `{}` names no directory of its own (it is `.`, `..`, `/` or ends in `..`): \
             replacing it would delete what is there; give a new directory's name",
            dir.display()
        ));
    }
    if let Ok(mut entries) = fs::read_dir(dir) {
        if entries.next().is_some() && !force {
            return Err(format!(
                "output directory {} exists and is not empty: choose another --out or pass --force to replace it",
                dir.display()
            ));
        }
        let here = std::env::current_dir().and_then(|d| d.canonicalize());
        if let (Ok(target), Ok(here)) = (dir.canonicalize(), here) {
            if here.starts_with(&target) {
                return Err(format!(
                    "output directory {} is the working directory or holds it: replacing it would delete \
                     the files you are working in; choose another --out",
                    dir.display()
                ));
            }
        }
    } else if dir.exists() {
        return Err(format!(
            "output path {} exists and is not a directory",
            dir.display()
        ));
    }
    // Can anything be created there? Probe the nearest existing ancestor.
    let parent = parent_of(dir);
    let mut base = parent.as_path();
    while !base.exists() {
        match base.parent() {
            Some(p) if !p.as_os_str().is_empty() => base = p,
            _ => {
                base = Path::new(".");
                break;
            }
        }
    }
    let probe = base.join(temp_name("probe"));
    fs::create_dir(&probe)
        .and_then(|_| fs::remove_dir(&probe))
        .map_err(|e| {
            format!(
                "cannot write the output directory {}: creating a directory in {} fails: {e}",
                dir.display(),
                base.display()
            )
        })
}

/// What became of a finished run's results at the moment they were to be
/// moved into place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Published {
    /// The run directory now holds them.
    Written,
    /// The directory had been filled by another writer meanwhile and was
    /// kept as it is (the caller chose not to replace it); these results
    /// were discarded.
    Kept,
}

/// An exclusive claim on an output directory, held by one `sootpath run`
/// from before its simulation starts until its results are in place, so a
/// second run into the same directory is refused at once instead of
/// computing for nothing and racing the first one's files. It is an
/// advisory lock (flock) on a small file beside the directory, removed
/// when released; a killed holder's lock is released by the system.
pub struct OutputLock {
    /// None where the file system has no locks (then the atomic move into
    /// place still keeps the first writer's results whole).
    held: Option<(fs::File, PathBuf)>,
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Removed while still locked: a process that opened it meanwhile
        // finds on locking that the name now means another file, and retries.
        if let Some((_, path)) = &self.held {
            let _ = fs::remove_file(path);
        }
    }
}

/// The lock file of output directory `dir`: `.sootpath-<hash of its name>.lock`
/// beside it (a hash, so a name of 255 bytes still has one).
fn lock_path(dir: &Path) -> PathBuf {
    use std::os::unix::ffi::OsStrExt;
    let name = dir.file_name().unwrap_or_default().as_bytes();
    let h = name.iter().fold(0xcbf29ce484222325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    });
    parent_of(dir).join(format!("{TEMP_PREFIX}{h:016x}.lock"))
}

/// Claims output directory `dir` for this process, or refuses, naming the
/// process that holds it.
pub fn lock_output(dir: &Path) -> Result<OutputLock, String> {
    use std::os::unix::fs::MetadataExt;
    let path = lock_path(dir);
    let parent = parent_of(dir);
    fs::create_dir_all(&parent).map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    loop {
        let mut file = fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| format!("cannot create the lock file {}: {e}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let holder = fs::read_to_string(&path).unwrap_or_default();
                let holder = holder.trim();
                return Err(format!(
                    "output directory {} is being written by another sootpath process{}: \
                     wait for it to finish, or choose another --out (lock file {})",
                    dir.display(),
                    if holder.is_empty() {
                        String::new()
                    } else {
                        format!(" ({holder})")
                    },
                    path.display()
                ));
            }
            Err(fs::TryLockError::Error(_)) => return Ok(OutputLock { held: None }),
        }
        let same = match (file.metadata(), fs::metadata(&path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        };
        if !same {
            continue;
        }
        let host = fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
        let _ = file
            .set_len(0)
            .and_then(|_| writeln!(file, "pid {} on {}", std::process::id(), host.trim()));
        return Ok(OutputLock {
            held: Some((file, path)),
        });
    }
}

/// Writes every output of `r` into `dir` atomically: into a temporary
/// directory beside it, then swapped into place by rename, so `dir` holds
/// either its old contents or all of the new ones, never a mix, whenever the
/// process dies (with `force`, the old contents are deleted only after the
/// swap). Temporary directories left by dead processes are removed first.
/// A directory that another process filled while this run ran is kept
/// unless `force`, and refused by name.
pub fn write_run(dir: &Path, r: &RunResult, force: bool) -> Result<(), String> {
    check_target(dir, force)?;
    match publish_run(dir, r, &|_| force)? {
        Published::Written => Ok(()),
        Published::Kept => Err(format!(
            "output directory {} was filled by another process while this run ran: its contents \
             are kept and this run's results were not written; choose another --out, or pass \
             --force to replace it",
            dir.display()
        )),
    }
}

/// Writes every output of `r` into a temporary directory beside `dir` and
/// moves it into place in one step: a rename where `dir` is absent or empty
/// (the first of several writers to get there wins: a rename never replaces
/// a non-empty directory), otherwise, if `replace(dir)` says so, an exchange
/// with the existing directory (see `swap_into_place`). Unchecked: callers
/// check the target first ([`check_target`]).
pub fn publish_run(
    dir: &Path,
    r: &RunResult,
    replace: &dyn Fn(&Path) -> bool,
) -> Result<Published, String> {
    let parent = parent_of(dir);
    fs::create_dir_all(&parent).map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    recover_temps(&parent);
    let tmp = parent.join(temp_name("tmp"));
    fs::create_dir(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    // The files are formatted on as many threads as the run used (its
    // `--threads`), not on rayon's global pool of every core.
    let written = rayon::ThreadPoolBuilder::new()
        .num_threads(r.threads)
        .build()
        .map_err(|e| {
            format!(
                "cannot start {} threads to write {}: {e}",
                r.threads,
                dir.display()
            )
        })
        .and_then(|pool| pool.install(|| write_all(&tmp, r)))
        .and_then(|_| swap_into_place(&tmp, dir, replace));
    if !matches!(written, Ok(Published::Written)) {
        let _ = fs::remove_dir_all(&tmp);
    }
    written
}

fn parent_of(dir: &Path) -> PathBuf {
    match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Moves the complete `tmp` to `dir`. An absent or empty `dir` is replaced
/// by one rename. A full one is kept unless `replace(dir)`; if replaced, it
/// is exchanged with `tmp` in one step where the file system can (Linux
/// renameat2; not NFS or Lustre), and `tmp`, now holding the old contents,
/// is renamed `.old` and deleted (so a process killed while deleting leaves
/// the new results in place and a part of the old ones under a name that
/// says so). Elsewhere the old one is first renamed aside: between the two
/// renames the name is absent, and a process killed there leaves the new
/// results complete under their temporary name, with a note of where they
/// belong, which the next write beside them moves into place
/// ([`recover_temps`]).
fn swap_into_place(
    tmp: &Path,
    dir: &Path,
    replace: &dyn Fn(&Path) -> bool,
) -> Result<Published, String> {
    let moved = |e: std::io::Error| format!("cannot move results into {}: {e}", dir.display());
    match fs::rename(tmp, dir) {
        Ok(()) => return Ok(Published::Written),
        Err(e) if !dir.is_dir() => return Err(moved(e)),
        Err(_) => {}
    }
    if !replace(dir) {
        return Ok(Published::Kept);
    }
    if exchange(tmp, dir).is_ok() {
        let old = parent_of(dir).join(temp_name("old"));
        let doomed = if fs::rename(tmp, &old).is_ok() {
            &old
        } else {
            tmp
        };
        let _ = fs::remove_dir_all(doomed);
        return Ok(Published::Written);
    }
    replace_by_two_renames(tmp, dir)?;
    Ok(Published::Written)
}

/// Replaces the full `dir` by `tmp` where the two cannot be exchanged: a
/// note beside `tmp` (its name with `.replaces` for `.tmp`) records the
/// target's name, the old directory is renamed aside, `tmp` renamed into
/// place, then the note and the old directory deleted. A failed second
/// rename puts the old one back.
fn replace_by_two_renames(tmp: &Path, dir: &Path) -> Result<(), String> {
    use std::os::unix::ffi::OsStrExt;
    let note = tmp.with_extension("replaces");
    let name = dir.file_name().unwrap_or_default();
    fs::write(&note, name.as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", note.display()))?;
    let old = parent_of(dir).join(temp_name("old"));
    let result = fs::rename(dir, &old)
        .map_err(|e| format!("cannot replace {}: {e}", dir.display()))
        .and_then(|_| {
            fs::rename(tmp, dir).map_err(|e| {
                let _ = fs::rename(&old, dir);
                format!("cannot move results into {}: {e}", dir.display())
            })
        });
    let _ = fs::remove_file(&note);
    let _ = fs::remove_dir_all(&old);
    result
}

/// Swaps two paths atomically (Linux `renameat2(RENAME_EXCHANGE)`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        CString::new(p.as_os_str().as_bytes())
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))
    };
    let (a, b) = (c(a)?, c(b)?);
    // SAFETY: both are valid NUL-terminated paths; the call only reads them.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::ErrorKind::Unsupported.into())
}

/// Prefix of every temporary directory this program makes beside an output
/// directory: `.sootpath-<host>-<pid>-<n>.<kind>`, short, so a target name
/// of up to 255 bytes still has a legal sibling.
const TEMP_PREFIX: &str = ".sootpath-";

/// A temporary name unique to this host, process and call.
fn temp_name(kind: &str) -> String {
    format!("{TEMP_PREFIX}{}.{kind}", unique_tag())
}

/// `<host>-<pid>-<n>`: unique to this host, process and call, for the
/// temporary files of writers that share a directory (job-array tasks on
/// several hosts have the same process ids).
pub(crate) fn unique_tag() -> String {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!("{}-{}-{n}", host_tag(), std::process::id())
}

/// Writes `bytes` to `path` as a whole or not at all: into a hidden file
/// beside it, then renamed over it, so a reader never sees it half written.
pub(crate) fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", unique_tag()));
    fs::write(&tmp, bytes)
        .and_then(|_| fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = fs::remove_file(&tmp);
            format!("cannot write {}: {e}", path.display())
        })
}

/// Eight hex digits of the host name, so that a process on another host
/// sharing the directory (a cluster's job array) is never taken for dead.
fn host_tag() -> String {
    let host = fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_default();
    // FNV-1a: stable across builds, unlike std's hasher.
    let h = host.trim().bytes().fold(0x811c9dc5u32, |h, b| {
        (h ^ b as u32).wrapping_mul(0x01000193)
    });
    format!("{h:08x}")
}

/// Cleans up after writers of this host that died in `parent` (killed
/// during a write): a replacement cut between its two renames (its
/// `.replaces` note names a target that is absent) is completed by moving
/// its new, complete directory into place; every other temporary directory
/// or note of a dead process is removed. Where liveness cannot be told (no
/// /proc), nothing is touched.
fn recover_temps(parent: &Path) {
    use std::os::unix::ffi::OsStrExt;
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    let mine = format!("{TEMP_PREFIX}{}-", host_tag());
    let mut dead: Vec<PathBuf> = entries
        .flatten()
        .filter(|entry| {
            let name = entry.file_name();
            let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(&mine)) else {
                return false;
            };
            rest.split('-')
                .next()
                .and_then(|p| p.parse::<u32>().ok())
                .is_some_and(|pid| {
                    pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists()
                })
        })
        .map(|entry| entry.path())
        .collect();
    // Notes first: they may move a temporary directory into place.
    dead.sort_by_key(|p| p.extension().is_none_or(|x| x != "replaces"));
    for path in dead {
        if path.extension().is_some_and(|x| x == "replaces") {
            let tmp = path.with_extension("tmp");
            if let Ok(name) = fs::read(&path) {
                let target = parent.join(std::ffi::OsStr::from_bytes(&name));
                if !name.is_empty() && !name.contains(&b'/') && !target.exists() && tmp.is_dir() {
                    let _ = fs::rename(&tmp, &target);
                }
            }
            let _ = fs::remove_file(&path);
        } else if path.is_dir() {
            let _ = fs::remove_dir_all(&path);
        }
    }
}

fn write_all(dir: &Path, r: &RunResult) -> Result<(), String> {
    // The two large files are written side by side with the rest: each
    // formats in parallel but writes its blocks from one thread.
    let events = || {
        if !r.case.output.write_events {
            return Ok(());
        }
        let events = &r.sim.events;
        write_csv_parallel(&dir.join("events.csv"), events.len(), |k| {
            EventRow::from(&events[k])
        })
    };
    let rest = || {
        write_json(&dir.join("summary.json"), &summary(r))?;
        let volume = r.case.domain.edge_m.powi(3);
        let timeseries = crate::output::rates::timeseries_rows(&r.samples, volume);
        write_csv(&dir.join("timeseries.csv"), timeseries)?;
        write_csv(&dir.join("size_distribution.csv"), size_rows(r))?;
        write_particles(&dir.join("particles.csv"), r)?;
        write_csv(&dir.join("lineage.csv"), lineage_rows(r))?;
        write_paraview(dir, r)
    };
    let (a, b) = rayon::join(events, rest);
    a.and(b)
}

/// `vtk/particles_<step>.vtp` per snapshot and `particles.pvd` listing them.
fn write_paraview(dir: &Path, r: &RunResult) -> Result<(), String> {
    if r.particle_snapshots.is_empty() {
        return Ok(());
    }
    let vtk_dir = dir.join("vtk");
    fs::create_dir(&vtk_dir).map_err(|e| format!("cannot create {}: {e}", vtk_dir.display()))?;
    let mut entries = Vec::new();
    for s in &r.particle_snapshots {
        let file = format!("particles_{:06}.vtp", s.step);
        crate::output::vtk::write_snapshot(&vtk_dir.join(&file), s)?;
        entries.push((s.time_s, format!("vtk/{file}")));
    }
    crate::output::vtk::write_pvd(&dir.join("particles.pvd"), &entries)
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), String> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| e.to_string())?;
    text.push('\n');
    fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Rows formatted in parallel before a block is written: memory stays bounded.
const CSV_BLOCK: usize = 1 << 16;
/// Rows per parallel task.
const CSV_PIECE: usize = 4096;

/// Writes the header and rows `0..count` (row k is `row(k)`), the text
/// formatted in parallel pieces and written in order, for the files that have
/// a row per particle or per collision.
fn write_csv_parallel<T: TextRow>(
    path: &Path,
    count: usize,
    row: impl Fn(usize) -> T + Sync,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
    let file = fs::File::create(path).map_err(|e| err(&e))?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "{}", T::HEADER).map_err(|e| err(&e))?;
    for block in (0..count).step_by(CSV_BLOCK) {
        let end = (block + CSV_BLOCK).min(count);
        let starts: Vec<usize> = (block..end).step_by(CSV_PIECE).collect();
        let pieces: Vec<Vec<u8>> = starts
            .par_iter()
            .map(|&from| {
                let mut text = Vec::new();
                for k in from..(from + CSV_PIECE).min(end) {
                    row(k).write(&mut text);
                }
                text
            })
            .collect();
        for piece in pieces {
            out.write_all(&piece).map_err(|e| err(&e))?;
        }
    }
    out.flush().map_err(|e| err(&e))
}

/// Writes `rows` as they come: a row is never held longer than its line, so
/// the output of ten million particles needs no copy of them in memory.
fn write_csv<T: Serialize>(path: &Path, rows: impl IntoIterator<Item = T>) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
    let file = fs::File::create(path).map_err(|e| err(&e))?;
    let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
    for row in rows {
        w.serialize(&row).map_err(|e| err(&e))?;
    }
    let mut inner = w.into_inner().map_err(|e| err(&e))?;
    inner.flush().map_err(|e| err(&e))
}

#[derive(Serialize)]
struct SizeRow {
    time_s: f64,
    bin_lower_um: f64,
    bin_upper_um: f64,
    count: u64,
}

/// The bins' edges are whole multiples of the width (the origin is one):
/// each is written as the decimal multiple, so the same edge reads the same
/// in every row and every run of that width.
fn size_rows(r: &RunResult) -> impl Iterator<Item = SizeRow> + '_ {
    let first = (r.bin_origin_m / r.bin_width_m).round() as u64;
    let edge = move |i: u64| decimal_multiple(i, r.bin_width_m, 6);
    r.snapshots.iter().flat_map(move |s| {
        s.counts
            .iter()
            .zip(first..)
            .map(move |(&count, i)| SizeRow {
                time_s: s.time_s,
                bin_lower_um: edge(i),
                bin_upper_um: edge(i + 1),
                count,
            })
    })
}

/// One row of `events.csv`, written by runs and read back by `story`.
#[derive(Deserialize)]
#[cfg_attr(test, derive(Serialize))]
pub struct EventRow {
    pub time_s: f64,
    pub step: u64,
    pub id1: u32,
    pub id2: u32,
    pub d1_m: f64,
    pub d2_m: f64,
    pub normal_velocity_m_s: f64,
    pub tangential_velocity_m_s: f64,
    pub critical_velocity_m_s: f64,
    pub outcome: Outcome,
    pub survivor_id: Option<u32>,
    pub diameter_after_m: Option<f64>,
}

impl TextRow for EventRow {
    const HEADER: &'static str = concat!(
        "time_s,step,id1,id2,d1_m,d2_m,",
        "normal_velocity_m_s,tangential_velocity_m_s,critical_velocity_m_s,",
        "outcome,survivor_id,diameter_after_m"
    );

    fn write(&self, out: &mut Vec<u8>) {
        Record::new(out)
            .float(self.time_s)
            .int(self.step)
            .int(self.id1)
            .int(self.id2)
            .float(self.d1_m)
            .float(self.d2_m)
            .float(self.normal_velocity_m_s)
            .float(self.tangential_velocity_m_s)
            .float(self.critical_velocity_m_s)
            .word(self.outcome.name())
            .opt_int(self.survivor_id)
            .opt_float(self.diameter_after_m)
            .end();
    }
}

impl From<&CollisionEvent> for EventRow {
    fn from(e: &CollisionEvent) -> Self {
        EventRow {
            time_s: e.time,
            step: e.step,
            id1: e.id1,
            id2: e.id2,
            d1_m: e.d1,
            d2_m: e.d2,
            normal_velocity_m_s: e.normal_velocity,
            tangential_velocity_m_s: e.tangential_velocity,
            critical_velocity_m_s: e.critical_velocity,
            outcome: e.outcome,
            survivor_id: e.survivor,
            diameter_after_m: e.survivor.map(|_| e.diameter_after),
        }
    }
}

impl From<EventRow> for CollisionEvent {
    fn from(e: EventRow) -> Self {
        CollisionEvent {
            time: e.time_s,
            step: e.step,
            id1: e.id1,
            id2: e.id2,
            d1: e.d1_m,
            d2: e.d2_m,
            normal_velocity: e.normal_velocity_m_s,
            tangential_velocity: e.tangential_velocity_m_s,
            critical_velocity: e.critical_velocity_m_s,
            outcome: e.outcome,
            survivor: e.survivor_id,
            diameter_after: e.diameter_after_m.unwrap_or(f64::NAN),
        }
    }
}

#[cfg_attr(test, derive(Serialize))]
struct ParticleRow {
    id: u32,
    initial_diameter_m: f64,
    final_diameter_m: f64,
    fate: &'static str,
    absorbed_by: Option<u32>,
    absorbed_at_s: Option<f64>,
    absorbed_direct: usize,
    absorbed_total: usize,
    root_id: u32,
    /// Final state of a survivor (empty for absorbed particles): position
    /// wrapped into the box, m, and velocity in the frame of the box, m/s
    /// (docs/model.md section 7).
    x_m: Option<f64>,
    y_m: Option<f64>,
    z_m: Option<f64>,
    vx_m_s: Option<f64>,
    vy_m_s: Option<f64>,
    vz_m_s: Option<f64>,
}

impl TextRow for ParticleRow {
    const HEADER: &'static str = concat!(
        "id,initial_diameter_m,final_diameter_m,fate,absorbed_by,absorbed_at_s,",
        "absorbed_direct,absorbed_total,root_id,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s"
    );

    fn write(&self, out: &mut Vec<u8>) {
        Record::new(out)
            .int(self.id)
            .float(self.initial_diameter_m)
            .float(self.final_diameter_m)
            .word(self.fate)
            .opt_int(self.absorbed_by)
            .opt_float(self.absorbed_at_s)
            .int(self.absorbed_direct)
            .int(self.absorbed_total)
            .int(self.root_id)
            .opt_float(self.x_m)
            .opt_float(self.y_m)
            .opt_float(self.z_m)
            .opt_float(self.vx_m_s)
            .opt_float(self.vy_m_s)
            .opt_float(self.vz_m_s)
            .end();
    }
}

/// `particles.csv`: every initial particle, by id.
fn write_particles(path: &Path, r: &RunResult) -> Result<(), String> {
    let p = &r.sim.particles;
    // Storage slot of each survivor's id (u32::MAX: absorbed).
    let mut at = vec![u32::MAX; r.lineage.histories.len()];
    for (k, &id) in p.id.iter().enumerate() {
        at[id as usize] = k as u32;
    }
    let histories = &r.lineage.histories;
    write_csv_parallel(path, histories.len(), |n| {
        let h = &histories[n];
        let slot = at[h.id as usize];
        let k = (slot != u32::MAX).then_some(slot as usize);
        let x = k.map(|k| p.pos[k]);
        let v = k.map(|k| p.vel[k]);
        ParticleRow {
            id: h.id,
            initial_diameter_m: h.initial_diameter_m,
            final_diameter_m: h.final_diameter_m,
            fate: h.fate.name(),
            absorbed_by: h.absorbed_by,
            absorbed_at_s: h.absorbed_at_s,
            absorbed_direct: h.merges.len(),
            absorbed_total: h.absorbed_total,
            root_id: h.root_id,
            x_m: x.map(|x| x.x),
            y_m: x.map(|x| x.y),
            z_m: x.map(|x| x.z),
            vx_m_s: v.map(|v| v.x),
            vy_m_s: v.map(|v| v.y),
            vz_m_s: v.map(|v| v.z),
        }
    })
}

/// One merge of a survivor's lineage tree, as a row of `lineage.csv`.
#[derive(Serialize)]
pub struct LineageRow {
    root_id: u32,
    depth: usize,
    parent_id: u32,
    child_id: u32,
    time_s: f64,
    child_diameter_m: f64,
    parent_diameter_after_m: f64,
}

impl LineageRow {
    /// The merge `m` at `depth` under `parent` in the tree of survivor `root`.
    pub fn new(root: u32, depth: usize, parent: u32, m: &Merge) -> Self {
        LineageRow {
            root_id: root,
            depth,
            parent_id: parent,
            child_id: m.absorbed_id,
            time_s: m.time_s,
            child_diameter_m: m.absorbed_diameter_m,
            parent_diameter_after_m: m.diameter_after_m,
        }
    }
}

/// The lineage tree of every survivor that absorbed anything.
fn lineage_rows(r: &RunResult) -> impl Iterator<Item = LineageRow> + '_ {
    r.lineage
        .histories
        .iter()
        .filter(|h| h.fate == Fate::Grower)
        .flat_map(|h| {
            r.lineage
                .tree(h.id)
                .into_iter()
                .map(move |(depth, parent, m)| LineageRow::new(h.id, depth, parent, &m))
        })
}

/// The counts, each with its exact Poisson 95 % interval beside it as
/// `<name>_ci95` = [low, high].
fn counts_with_intervals(c: &crate::events::Counts) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    if let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(c) {
        for (k, v) in fields {
            let ci = v.as_u64().map(poisson_ci95);
            out.insert(k.clone(), v);
            if let Some(ci) = ci {
                out.insert(format!("{k}_ci95"), json!(ci));
            }
        }
    }
    serde_json::Value::Object(out)
}

/// The Poisson 95 % interval of count `n`, scaled as its frequency is
/// (the frequency of one event), so that it is the frequency's interval.
fn scaled_ci95(n: u64, per_event: f64) -> [f64; 2] {
    poisson_ci95(n).map(|v| v * per_event)
}

/// What `summary.json` says of its frequencies and their intervals. Under
/// `correlated` the interval is that of one field realisation: seeds
/// scatter by more (validation/time-to-answer).
fn frequency_note(model: MotionModel) -> String {
    let mut note = "per_m3_s: events per box volume per simulated time; per_particle_s: events per initial \
                    particle per simulated time; _ci95: the 95 % interval [low, high], exact Poisson of the \
                    count scaled as the frequency is (Wilson for f_a/f_c, null without collisions)"
        .to_string();
    if model == MotionModel::Correlated {
        note.push_str(
            "; under correlated the interval is this field realisation's: the seeds' realisations differ \
             by more (at the baseline 4 % between seeds over 0.1 s, 6 % over 0.9 s), so pool seeds in a \
             sweep, whose intervals widen for that scatter",
        );
    }
    note
}

/// The forces of the run and how the initial sizes respond to them: every
/// distinct initial diameter, or for a continuous population its 5th, 50th
/// and 95th percentiles.
fn forces_report(r: &RunResult) -> serde_json::Value {
    let gas = &r.resolved.settings.gas;
    let mut all = r.initial_diameters.clone();
    all.sort_by(f64::total_cmp);
    let mut d = all.clone();
    d.dedup();
    let (sizes, which) = if d.len() <= 16 {
        (d, "every distinct initial diameter")
    } else {
        let at = |q: f64| all[((all.len() - 1) as f64 * q).round() as usize];
        (
            vec![at(0.05), at(0.5), at(0.95)],
            "the 5th, 50th and 95th percentiles of the initial diameters",
        )
    };
    let f = &r.case.forces;
    json!({
        "gravity_m_s2": f.gravity_m_s2,
        "brownian": f.brownian,
        "per_size": sizes.iter().map(|&d| crate::run::size_response(&r.case, gas, d)).collect::<Vec<_>>(),
        "note": format!(
            "per_size: {which}; settling_speed_m_s is the terminal speed under forces.gravity_m_s2 (0 without gravity), \
             diffusivity_m2_s the Stokes-Einstein k T C_c / (3 pi mu d) whether or not forces.brownian is on"
        ),
    })
}

/// `summary.json`: the resolved inputs and every headline result, units in the names.
pub fn summary(r: &RunResult) -> serde_json::Value {
    let sim = &r.sim;
    let c = &sim.counts;
    let volume = r.case.domain.edge_m.powi(3);
    // The end time as the time series writes its last row (step * dt in
    // decimal), so that the two agree to the bit.
    let t_end = decimal_multiple(sim.step, sim.settings.dt, 0);
    let per_volume_time = |n: u64| n as f64 / (volume * t_end);
    let n0 = r.initial_diameters.len();
    let per_particle_time = |n: u64| n as f64 / (n0 as f64 * t_end);
    let d = &sim.particles.diameter;
    let d_min = d.iter().cloned().fold(f64::INFINITY, f64::min);
    let d_max = d.iter().cloned().fold(0.0, f64::max);
    let final_sum_d3 = sim.particles.sum_d3();
    let (p1, ke1) = r.final_momentum_and_energy();
    let largest = r.lineage.largest();
    let gas = &r.resolved.settings.gas;
    let mut theory = json!({
        "kinetic_collisions": r.resolved.theory.kinetic_collisions,
        "saffman_turner_collisions": r.resolved.theory.saffman_turner_collisions,
        "contact_g0": r.resolved.theory.contact_g0,
        "note": "expected collisions over the run for its initial state: kinetic theory (independent velocities of std u', what langevin approaches) and Saffman-Turner (zero-inertia shear of the smallest eddies, what correlated approaches for small particles); a run's collisions should sit between them",
    });
    if let Some(k) = r.resolved.theory.kinetic_correlated_collisions {
        // Only with collision.partner_correlation = "sommerfeld" (docs/model.md section 5).
        theory["kinetic_correlated_collisions"] = json!(k);
    }
    let th = &r.resolved.theory;
    for (key, v) in [
        ("gravitational_collisions", th.gravitational_collisions),
        ("brownian_collisions", th.brownian_collisions),
        ("brownian_steady_collisions", th.brownian_steady_collisions),
    ] {
        if let Some(v) = v {
            // Only with the force on (docs/model.md section 10).
            theory[key] = json!(v);
        }
    }
    let mut out = json!({
        "case": r.case,
        "gas": {
            "temperature_k": gas.temperature_k,
            "pressure_pa": gas.pressure_pa,
            "density_kg_m3": gas.density_kg_m3,
            "dynamic_viscosity_pa_s": gas.dynamic_viscosity_pa_s,
            "kinematic_viscosity_m2_s": gas.kinematic_viscosity_m2_s,
            "mean_free_path_m": gas.mean_free_path_m,
        },
        "turbulence": r.resolved.turbulence,
        "stokes": r.resolved.stokes,
        "stokes_final": r.final_stokes(),
        "theory": theory,
        "motion": {
            "model": r.case.motion.model,
            "field": r.resolved.field,
            "note": crate::output::rates::langevin_note(r),
        },
        "dns": dns_report(r),
        "forces": forces_report(r),
        "counts": counts_with_intervals(c),
        "frequencies": {
            "f_c_per_m3_s": per_volume_time(c.collisions),
            "f_c_per_m3_s_ci95": scaled_ci95(c.collisions, per_volume_time(1)),
            "f_a_per_m3_s": per_volume_time(c.agglomerations),
            "f_a_per_m3_s_ci95": scaled_ci95(c.agglomerations, per_volume_time(1)),
            "f_fc_per_m3_s": per_volume_time(c.friction_collisions),
            "f_fc_per_m3_s_ci95": scaled_ci95(c.friction_collisions, per_volume_time(1)),
            "f_a_over_f_c": if c.collisions > 0 { c.agglomerations as f64 / c.collisions as f64 } else { f64::NAN },
            "f_a_over_f_c_ci95": wilson_ci95(c.agglomerations, c.collisions),
            "f_c_per_particle_s": per_particle_time(c.collisions),
            "f_c_per_particle_s_ci95": scaled_ci95(c.collisions, per_particle_time(1)),
            "f_a_per_particle_s": per_particle_time(c.agglomerations),
            "f_a_per_particle_s_ci95": scaled_ci95(c.agglomerations, per_particle_time(1)),
            "f_fc_per_particle_s": per_particle_time(c.friction_collisions),
            "f_fc_per_particle_s_ci95": scaled_ci95(c.friction_collisions, per_particle_time(1)),
            "note": frequency_note(r.case.motion.model),
        },
        "rates": crate::output::rates::summary_rates(r),
        "particles": {
            "initial": n0,
            "final": sim.particles.len(),
            "absorbed": r.lineage.count(Fate::Absorbed),
            "volume_fraction_initial": r.case.volume_fraction(),
            "d_min_m": d_min,
            "d_max_m": d_max,
            "d_mean_m": sim.mean_diameter(),
            "volume_initial_m3": std::f64::consts::PI / 6.0 * r.initial_sum_d3,
            "volume_final_m3": std::f64::consts::PI / 6.0 * final_sum_d3,
            "volume_rel_error": ((final_sum_d3 - r.initial_sum_d3) / r.initial_sum_d3).abs(),
        },
        "conservation": {
            "momentum_initial_kg_m_s": [r.initial_momentum.x, r.initial_momentum.y, r.initial_momentum.z],
            "momentum_final_kg_m_s": [p1.x, p1.y, p1.z],
            "kinetic_energy_initial_j": r.initial_kinetic_energy,
            "kinetic_energy_final_j": ke1,
            "note": "momentum and energy are conserved by collisions only; drag and the fluid velocity seen change them under langevin motion",
        },
        "growth_paths": {
            "untouched": r.lineage.count(Fate::Untouched),
            "grower": r.lineage.count(Fate::Grower),
            "absorbed": r.lineage.count(Fate::Absorbed),
            "largest": {
                "id": largest.id,
                "diameter_m": largest.final_diameter_m,
                "absorbed_ids": largest.merges.iter().map(|m| m.absorbed_id).collect::<Vec<_>>(),
                "absorbed_total": largest.absorbed_total,
                "completed_at_s": largest.merges.last().map(|m| m.time_s),
                "story": largest.merges,
            },
        },
        "warnings": r.resolved.warnings,
        "run": {
            "seed": r.case.run.seed,
            "threads": r.threads,
            "steps": sim.step,
            "end_time_s": t_end,
            "stopped_by": if r.case.run.stop_at_collisions.is_some_and(|n| c.collisions >= n) { "run.stop_at_collisions" } else { "run.end_time_s" },
            "wall_time_s": r.wall_time_s,
            "stage_wall_time_s": sim.stage_times,
            "version": env!("CARGO_PKG_VERSION"),
            "commit": crate::GIT_COMMIT,
            "command_line": r.command_line,
        },
    });
    // Ghost runs only (docs/dns.md section 8).
    if let Some(k) = crate::output::kernel::summary(r) {
        out["kernel"] = k;
    }
    out
}

/// The dns field as spun up, and under `run` its means over the run's
/// particle steps (what the particles saw; under the stochastic forcing not
/// the spin-up's).
fn dns_report(r: &RunResult) -> serde_json::Value {
    let Some(d) = &r.resolved.dns else {
        return serde_json::Value::Null;
    };
    let mut v = json!(d);
    if let crate::fluid::FluidModel::Dns(m) = &r.sim.fluid {
        v["run"] = json!(m.run_means());
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Names in `dir`, sorted.
    fn names(dir: &Path) -> Vec<String> {
        let mut n: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    }

    /// A directory `name` in `parent` holding `summary.json` = `text`.
    fn run_dir(parent: &Path, name: &str, text: &str) -> PathBuf {
        let d = parent.join(name);
        fs::create_dir(&d).unwrap();
        fs::write(d.join("summary.json"), text).unwrap();
        d
    }

    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    #[test]
    fn replacing_by_two_renames_leaves_the_new_contents_and_nothing_else() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = run_dir(tmp.path(), "run", "old");
        fs::write(dir.join("only-old.txt"), "").unwrap();
        let new = run_dir(tmp.path(), &temp_name("tmp"), "new");
        replace_by_two_renames(&new, &dir).unwrap();
        assert_eq!(fs::read_to_string(dir.join("summary.json")).unwrap(), "new");
        assert_eq!(names(&dir), ["summary.json"]);
        assert_eq!(names(tmp.path()), ["run"]);
    }

    /// A process killed between the two renames left the target absent, the
    /// old directory aside and the new one whole beside its note.
    #[test]
    fn a_replacement_cut_between_its_renames_is_completed_by_the_next_write() {
        let tmp = tempfile::tempdir().unwrap();
        let stem = |n: u32| format!("{TEMP_PREFIX}{}-{}-{n}", host_tag(), dead_pid());
        let (cut, other) = (stem(0), stem(1));
        run_dir(tmp.path(), &format!("{cut}.tmp"), "new");
        fs::write(tmp.path().join(format!("{cut}.replaces")), "run").unwrap();
        run_dir(tmp.path(), &format!("{cut}-9.old"), "old");
        // A killed write that had not reached its swap is only removed.
        run_dir(tmp.path(), &format!("{other}.tmp"), "half");
        recover_temps(tmp.path());
        assert_eq!(names(tmp.path()), ["run"]);
        let summary = tmp.path().join("run/summary.json");
        assert_eq!(fs::read_to_string(summary).unwrap(), "new");
    }

    /// Killed before its first rename, or after its second: the target is
    /// there, so the note moves nothing.
    #[test]
    fn a_dead_note_whose_target_exists_moves_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let stem = format!("{TEMP_PREFIX}{}-{}-0", host_tag(), dead_pid());
        run_dir(tmp.path(), "run", "old");
        run_dir(tmp.path(), &format!("{stem}.tmp"), "new");
        fs::write(tmp.path().join(format!("{stem}.replaces")), "run").unwrap();
        recover_temps(tmp.path());
        assert_eq!(names(tmp.path()), ["run"]);
        let summary = tmp.path().join("run/summary.json");
        assert_eq!(fs::read_to_string(summary).unwrap(), "old");
    }

    /// The csv crate's text of `rows`, header first.
    fn csv_text<T: Serialize>(rows: &[T]) -> Vec<u8> {
        let mut w = csv::Writer::from_writer(Vec::new());
        for r in rows {
            w.serialize(r).unwrap();
        }
        w.into_inner().unwrap()
    }

    fn text<T: TextRow>(rows: &[T]) -> Vec<u8> {
        let mut out = format!("{}\n", T::HEADER).into_bytes();
        for r in rows {
            r.write(&mut out);
        }
        out
    }

    /// Floats of every kind the files can hold: tiny, huge, negative zero,
    /// integral, not finite.
    const FLOATS: [f64; 10] = [
        5e-6,
        -1.2345678901234567e-7,
        0.0,
        -0.0,
        3.0,
        1e300,
        f64::MIN_POSITIVE,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];

    #[test]
    fn event_rows_are_the_text_csv_writes() {
        let outcomes = [
            Outcome::Agglomeration,
            Outcome::FrictionSliding,
            Outcome::FrictionNonSliding,
        ];
        let rows: Vec<EventRow> = (0..30)
            .map(|k| {
                let f = |o: usize| FLOATS[(k + o) % FLOATS.len()];
                EventRow {
                    time_s: f(0),
                    step: [0, 7, u64::MAX][k % 3],
                    id1: k as u32,
                    id2: u32::MAX - k as u32,
                    d1_m: f(1),
                    d2_m: f(2),
                    normal_velocity_m_s: f(3),
                    tangential_velocity_m_s: f(4),
                    critical_velocity_m_s: f(5),
                    outcome: outcomes[k % 3],
                    survivor_id: (k % 2 == 0).then_some(k as u32),
                    diameter_after_m: (k % 4 < 2).then_some(f(6)),
                }
            })
            .collect();
        assert_eq!(
            String::from_utf8(text(&rows)).unwrap(),
            String::from_utf8(csv_text(&rows)).unwrap()
        );
    }

    #[test]
    fn particle_rows_are_the_text_csv_writes() {
        let fates = [Fate::Untouched, Fate::Grower, Fate::Absorbed];
        let rows: Vec<ParticleRow> = (0..30)
            .map(|k| {
                let f = |o: usize| FLOATS[(k + o) % FLOATS.len()];
                let survivor = k % 3 != 2;
                let some = |o: usize| survivor.then_some(f(o));
                ParticleRow {
                    id: k as u32,
                    initial_diameter_m: f(0),
                    final_diameter_m: f(1),
                    fate: fates[k % 3].name(),
                    absorbed_by: (!survivor).then_some(u32::MAX),
                    absorbed_at_s: (!survivor).then_some(f(2)),
                    absorbed_direct: k,
                    absorbed_total: usize::MAX - k,
                    root_id: 3 * k as u32,
                    x_m: some(3),
                    y_m: some(4),
                    z_m: some(5),
                    vx_m_s: some(6),
                    vy_m_s: some(7),
                    vz_m_s: some(8),
                }
            })
            .collect();
        assert_eq!(
            String::from_utf8(text(&rows)).unwrap(),
            String::from_utf8(csv_text(&rows)).unwrap()
        );
    }
}
