//! The files of a run directory (docs/model.md section 7), written into a
//! temporary directory beside the target and swapped into place only when
//! complete, so a crash, a kill or Ctrl-C never leaves a half-written or
//! half-replaced result directory.

use crate::lineage::{Fate, Merge};
use crate::output::csv_text::{Record, TextRow};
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

/// Writes every output of `r` into `dir` atomically: into a temporary
/// directory beside it, then swapped into place by rename, so `dir` holds
/// either its old contents or all of the new ones, never a mix, whenever the
/// process dies (with `force`, the old contents are deleted only after the
/// swap). Temporary directories left by dead processes are removed first.
pub fn write_run(dir: &Path, r: &RunResult, force: bool) -> Result<(), String> {
    check_target(dir, force)?;
    let parent = parent_of(dir);
    fs::create_dir_all(&parent).map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    remove_stale_temps(&parent);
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
        .and_then(|_| swap_into_place(&tmp, dir, &parent));
    if written.is_err() {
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
/// by one rename. A full one is exchanged with `tmp` in one step where the
/// system can (Linux renameat2), and `tmp`, now holding the old contents, is
/// deleted; elsewhere the old one is first renamed aside (a kill between the
/// two renames leaves both complete directories, the old one under a
/// temporary name, and the target missing).
fn swap_into_place(tmp: &Path, dir: &Path, parent: &Path) -> Result<(), String> {
    let moved = |e: std::io::Error| format!("cannot move results into {}: {e}", dir.display());
    match fs::rename(tmp, dir) {
        Ok(()) => return Ok(()),
        Err(e) if !dir.is_dir() => return Err(moved(e)),
        Err(_) => {}
    }
    if exchange(tmp, dir).is_ok() {
        let _ = fs::remove_dir_all(tmp);
        return Ok(());
    }
    let old = parent.join(temp_name("old"));
    fs::rename(dir, &old).map_err(|e| format!("cannot replace {}: {e}", dir.display()))?;
    if let Err(e) = fs::rename(tmp, dir) {
        let _ = fs::rename(&old, dir);
        return Err(moved(e));
    }
    let _ = fs::remove_dir_all(&old);
    Ok(())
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
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!(
        "{TEMP_PREFIX}{}-{}-{n}.{kind}",
        host_tag(),
        std::process::id()
    )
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

/// Removes temporary directories in `parent` left by dead processes of this
/// host (killed during a write). Where liveness cannot be told (no /proc),
/// nothing is removed.
fn remove_stale_temps(parent: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    let mine = format!("{TEMP_PREFIX}{}-", host_tag());
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(&mine)) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = fs::remove_dir_all(entry.path());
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

fn size_rows(r: &RunResult) -> impl Iterator<Item = SizeRow> + '_ {
    r.snapshots.iter().flat_map(move |s| {
        s.counts.iter().enumerate().map(move |(k, &count)| {
            let lo = r.bin_origin_m + k as f64 * r.bin_width_m;
            SizeRow {
                time_s: s.time_s,
                bin_lower_um: lo * 1e6,
                bin_upper_um: (lo + r.bin_width_m) * 1e6,
                count,
            }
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
    /// wrapped into the box, m, and velocity relative to the mean flow, m/s.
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

/// The forces of the run and how the initial sizes respond to them: every
/// distinct initial diameter, or for a continuous population its 5th, 50th
/// and 95th percentiles.
fn forces_report(r: &RunResult) -> serde_json::Value {
    let gas = &r.resolved.settings.gas;
    let mut d = r.initial_diameters.clone();
    d.sort_by(f64::total_cmp);
    d.dedup();
    let (sizes, which) = if d.len() <= 16 {
        (d, "every distinct initial diameter")
    } else {
        let mut all = r.initial_diameters.clone();
        all.sort_by(f64::total_cmp);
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
    let t_end = sim.time;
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
    json!({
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
        },
        "dns": r.resolved.dns,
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
            "note": "per_m3_s: events per box volume per simulated time; per_particle_s: events per initial particle per simulated time; _ci95: the 95 % interval [low, high], exact Poisson of the count scaled as the frequency is (Wilson for f_a/f_c, null without collisions)",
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
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
