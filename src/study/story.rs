//! The growth story of one particle of a finished run (`sootpath story`): the
//! particles it absorbed, when, its diameter after each merge, its whole
//! lineage tree, and the three growth-path categories of the paper (Figs.
//! 10-11). Its trajectory and those of its constituents come from re-running
//! the resolved case of summary.json with an observer: runs are exactly
//! reproducible, so the re-run is checked against the recorded counts and
//! events and refused if it differs.

use crate::input::config::Case;
use crate::lineage::{Fate, History, Lineage, Merge};
use crate::output::run_dir::{EventRow, LineageRow};
use crate::periodic::{PeriodicBox, Vec3};
use crate::run::{run_observed, RunControl};
use crate::simulation::{CollisionEvent, Outcome, Simulation};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};

/// What a run directory holds that a story needs.
pub struct RunDir {
    pub dir: PathBuf,
    pub summary: serde_json::Value,
    pub case: Case,
    pub events: Vec<CollisionEvent>,
    pub initial_diameters: Vec<f64>,
    pub lineage: Lineage,
}

#[derive(Deserialize)]
struct ParticleCsv {
    id: u32,
    initial_diameter_m: f64,
    fate: String,
    absorbed_by: Option<u32>,
}

/// Reads every row of a CSV (a file without rows may lack even its header:
/// the run writer writes none then). The writer ends every row with a line
/// break, so a file without one at its end was cut short.
fn read_csv<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<Vec<T>, String> {
    let bytes = fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if bytes.last().is_some_and(|&b| b != b'\n') {
        return Err(format!(
            "{}: cut short: its last line is incomplete (no line break at the end)",
            path.display()
        ));
    }
    csv::Reader::from_reader(&bytes[..])
        .deserialize()
        .collect::<Result<Vec<T>, _>>()
        .map_err(|e| format!("{}: {e} (a cut or edited file?)", path.display()))
}

/// A whole number at a dotted path of summary.json, or an error naming it.
fn summary_u64(summary: &serde_json::Value, path: &Path, key: &str) -> Result<u64, String> {
    key.split('.')
        .try_fold(summary, |v, k| v.get(k))
        .and_then(|v| v.as_u64())
        .ok_or_else(|| {
            format!(
                "{}: no whole number at key `{key}`: the file is damaged or not from `sootpath run`",
                path.display()
            )
        })
}

/// Reads summary.json, events.csv and particles.csv of a run directory and
/// checks them against each other before anything is built from them: every
/// id in range and alive when it collides, every agglomeration naming one of
/// its pair as survivor, steps in order, diameters the ones the particles had,
/// and the totals of summary.json and the fates of particles.csv reproduced.
/// A damaged, cut, shuffled or edited directory is refused with the first
/// inconsistency, so no story is told that is not the run's.
pub fn load_run_dir(dir: &Path) -> Result<RunDir, String> {
    let summary_path = dir.join("summary.json");
    let text = fs::read_to_string(&summary_path).map_err(|e| {
        format!(
            "cannot read {}: {e} (expected a finished run directory written by `sootpath run` or `sootpath sweep`)",
            summary_path.display()
        )
    })?;
    let summary: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not valid JSON: {e}", summary_path.display()))?;
    let origin = format!("{} (key `case`)", summary_path.display());
    let mut case: Case = serde_json::from_value(summary["case"].clone())
        .map_err(|e| format!("{origin}: not a case this sootpath reads: {e}"))?;
    case.check(&origin).map_err(|e| e.to_string())?;
    if !dir.join("events.csv").is_file() {
        return Err(format!(
            "{}: no events.csv (the run had output.write_events = false): rerun the case with \
             --set output.write_events=true to tell its growth stories",
            dir.display()
        ));
    }
    let events_path = dir.join("events.csv");
    let particles_path = dir.join("particles.csv");
    let events: Vec<CollisionEvent> = read_csv::<EventRow>(&events_path)?
        .into_iter()
        .map(CollisionEvent::from)
        .collect();
    let mut particles = read_csv::<ParticleCsv>(&particles_path)?;
    particles.sort_by_key(|p| p.id);
    if let Some((i, p)) = particles
        .iter()
        .enumerate()
        .find(|(i, p)| p.id as usize != *i)
    {
        return Err(format!(
            "{}: expected one row for every id from 0 to N-1, but id {i} is {} (a cut or edited file?)",
            particles_path.display(),
            if (p.id as usize) < i { "repeated" } else { "missing" }
        ));
    }
    let n = particles.len();
    let initial = summary_u64(&summary, &summary_path, "particles.initial")?;
    if n as u64 != initial || n != case.particles.count() {
        return Err(format!(
            "{}: {n} particles, but {} says {initial} initial particles (case: {}): a cut or edited file?",
            particles_path.display(),
            summary_path.display(),
            case.particles.count()
        ));
    }
    if let Some(p) = particles
        .iter()
        .find(|p| !(p.initial_diameter_m.is_finite() && p.initial_diameter_m > 0.0))
    {
        return Err(format!(
            "{}: id {}: initial_diameter_m = {} is not a positive diameter",
            particles_path.display(),
            p.id,
            p.initial_diameter_m
        ));
    }
    let initial_diameters: Vec<f64> = particles.iter().map(|p| p.initial_diameter_m).collect();
    check_events(
        &events,
        &initial_diameters,
        &case,
        &summary,
        &summary_path,
        &events_path,
    )?;
    let lineage = Lineage::build(&initial_diameters, &events);
    for (p, h) in particles.iter().zip(&lineage.histories) {
        if p.fate != h.fate.name() || p.absorbed_by != h.absorbed_by {
            return Err(format!(
                "{}: id {} is {} (absorbed by {:?}) there, but events.csv makes it {} (absorbed by {:?}): \
                 the two files are not from the same run",
                particles_path.display(),
                p.id,
                p.fate,
                p.absorbed_by,
                h.fate.name(),
                h.absorbed_by
            ));
        }
    }
    Ok(RunDir {
        dir: dir.to_path_buf(),
        summary,
        case,
        events,
        initial_diameters,
        lineage,
    })
}

/// The event-by-event checks of [`load_run_dir`]: replays the events on the
/// particles' current diameters and alive flags (linear in rows + particles).
fn check_events(
    events: &[CollisionEvent],
    initial_diameters: &[f64],
    case: &Case,
    summary: &serde_json::Value,
    summary_path: &Path,
    events_path: &Path,
) -> Result<(), String> {
    let n = initial_diameters.len();
    let steps = summary_u64(summary, summary_path, "run.steps")?;
    let row_err = |k: usize, what: String| {
        // Row k of the data is line k + 2 of the file (after the header).
        format!(
            "{}: line {}: {what} (a damaged, shuffled or edited file?)",
            events_path.display(),
            k + 2
        )
    };
    let mut diameter = initial_diameters.to_vec();
    let mut alive = vec![true; n];
    let mut last_step = 0u64;
    let (mut agglomerations, mut friction, mut ghosts) = (0u64, 0u64, 0u64);
    // Diameters are written with round-trip precision; allow only rounding.
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
    for (k, e) in events.iter().enumerate() {
        for id in [e.id1, e.id2] {
            if id as usize >= n {
                return Err(row_err(
                    k,
                    format!(
                        "particle id {id} does not exist (the run has ids 0 to {})",
                        n - 1
                    ),
                ));
            }
        }
        if e.id1 == e.id2 {
            return Err(row_err(
                k,
                format!("particle {} collides with itself", e.id1),
            ));
        }
        if e.step < last_step || e.step >= steps {
            return Err(row_err(
                k,
                format!(
                    "step {} is {} (expected steps in order, from 0 to {})",
                    e.step,
                    if e.step < last_step {
                        format!("before the previous row's step {last_step}")
                    } else {
                        format!("beyond the run's {steps} steps")
                    },
                    steps - 1
                ),
            ));
        }
        last_step = e.step;
        if !(e.time.is_finite()
            && e.time >= 0.0
            && e.time <= case.run.end_time_s * (1.0 + 1e-9) + case.run.dt_s)
        {
            return Err(row_err(
                k,
                format!("time_s = {} is outside the run", e.time),
            ));
        }
        if let Some(id) = [e.id1, e.id2].into_iter().find(|&id| !alive[id as usize]) {
            return Err(row_err(
                k,
                format!("particle {id} collides after it was absorbed"),
            ));
        }
        for (id, d) in [(e.id1, e.d1), (e.id2, e.d2)] {
            if !same(d, diameter[id as usize]) {
                return Err(row_err(
                    k,
                    format!(
                        "particle {id} has diameter {d:e} m, but {:e} m after the rows before",
                        diameter[id as usize]
                    ),
                ));
            }
        }
        match (e.outcome, e.survivor) {
            (Outcome::Agglomeration, Some(s)) if s == e.id1 || s == e.id2 => {
                let absorbed = if s == e.id1 { e.id2 } else { e.id1 };
                if !(e.diameter_after.is_finite() && e.diameter_after > 0.0) {
                    return Err(row_err(
                        k,
                        "agglomeration without a positive diameter_after_m".into(),
                    ));
                }
                alive[absorbed as usize] = false;
                diameter[s as usize] = e.diameter_after;
                agglomerations += 1;
            }
            (Outcome::Agglomeration, Some(s)) => {
                return Err(row_err(
                    k,
                    format!(
                        "agglomeration of {} and {} names survivor {s}, neither of them",
                        e.id1, e.id2
                    ),
                ))
            }
            (Outcome::Agglomeration, None) => {
                return Err(row_err(k, "agglomeration without a survivor_id".into()))
            }
            (_, Some(s)) => {
                return Err(row_err(
                    k,
                    format!(
                        "{} names a survivor ({s}); only agglomerations do",
                        e.outcome.name()
                    ),
                ))
            }
            (Outcome::Ghost, None) => ghosts += 1,
            (_, None) => friction += 1,
        }
    }
    for (key, found) in [
        ("counts.collisions", events.len() as u64),
        ("counts.agglomerations", agglomerations),
        ("counts.friction_collisions", friction),
        ("counts.ghost_contacts", ghosts),
    ] {
        let recorded = summary_u64(summary, summary_path, key)?;
        if recorded != found {
            return Err(format!(
                "{}: {found} rows for `{key}` = {recorded} in {}: the file is cut, padded or from another run",
                events_path.display(),
                summary_path.display()
            ));
        }
    }
    Ok(())
}

/// One particle's growth story.
#[derive(Debug, Clone)]
pub struct Story {
    pub history: History,
    /// Every merge of its tree: (depth, parent id, merge), depth-first in time order.
    pub tree: Vec<(usize, u32, Merge)>,
    /// The particle and every initial particle in its tree.
    pub members: Vec<u32>,
    /// Initial particles each direct absorption brought with it (itself included).
    pub brought: Vec<usize>,
    pub untouched: usize,
    pub grower: usize,
    pub absorbed: usize,
    pub end_time_s: f64,
}

/// The story of `particle`, or of the largest survivor.
pub fn story(run: &RunDir, particle: Option<u32>) -> Result<Story, String> {
    let l = &run.lineage;
    let h = match particle {
        Some(id) => l.histories.get(id as usize).ok_or_else(|| {
            format!(
                "--particle {id}: the run has ids 0 to {}",
                l.histories.len().saturating_sub(1)
            )
        })?,
        None => l.largest(),
    };
    let tree = l.tree(h.id);
    let mut members = vec![h.id];
    members.extend(tree.iter().map(|(_, _, m)| m.absorbed_id));
    let brought = h
        .merges
        .iter()
        .map(|m| 1 + l.histories[m.absorbed_id as usize].absorbed_total)
        .collect();
    Ok(Story {
        history: h.clone(),
        tree,
        members,
        brought,
        untouched: l.count(Fate::Untouched),
        grower: l.count(Fate::Grower),
        absorbed: l.count(Fate::Absorbed),
        end_time_s: run.summary["run"]["end_time_s"]
            .as_f64()
            .unwrap_or(run.case.run.end_time_s),
    })
}

impl Story {
    /// The story as text, in the paper's words where it can.
    pub fn text(&self) -> String {
        let h = &self.history;
        let um = |d: f64| d * 1e6;
        let mut s = String::new();
        let ids: Vec<String> = h.merges.iter().map(|m| m.absorbed_id.to_string()).collect();
        s.push_str(&format!(
            "Particle {} ({:.3} um at t = 0) is {}.\n",
            h.id,
            um(h.initial_diameter_m),
            match h.fate {
                Fate::Untouched => "untouched: it never agglomerated".to_string(),
                Fate::Grower => "a grower: it survived, having absorbed others".to_string(),
                Fate::Absorbed => format!(
                    "absorbed: particle {} took it in at {:.4e} s",
                    h.absorbed_by.unwrap_or(0),
                    h.absorbed_at_s.unwrap_or(f64::NAN)
                ),
            }
        ));
        if let Some(last) = h.merges.last() {
            s.push_str(&format!(
                "It agglomerated {} times, with particles {}, and reached {:.3} um at {:.4e} s \
                 ({} initial particles in all besides itself){}.\n",
                h.merges.len(),
                ids.join(", "),
                um(last.diameter_after_m),
                last.time_s,
                h.absorbed_total,
                if h.fate == Fate::Absorbed {
                    String::new()
                } else {
                    format!(
                        "; no agglomeration after that until the end ({:.4e} s)",
                        self.end_time_s
                    )
                }
            ));
            s.push_str("\n  #   time (s)      absorbed id  its d (um)  brought  d after (um)\n");
            for (k, m) in h.merges.iter().enumerate() {
                s.push_str(&format!(
                    "  {:<3} {:<13.5e} {:<12} {:<11.3} {:<8} {:.3}\n",
                    k + 1,
                    m.time_s,
                    m.absorbed_id,
                    um(m.absorbed_diameter_m),
                    self.brought[k],
                    um(m.diameter_after_m)
                ));
            }
            if self.tree.len() > h.merges.len() {
                s.push_str("\nLineage tree (indent = depth; a child's own absorptions before it was taken in):\n");
            } else {
                s.push_str(
                    "\nLineage tree (every absorbed particle was a single initial particle):\n",
                );
            }
            for (depth, parent, m) in &self.tree {
                s.push_str(&format!(
                    "  {}{} <- {} at {:.4e} s ({:.3} um -> {:.3} um)\n",
                    "  ".repeat(depth - 1),
                    parent,
                    m.absorbed_id,
                    m.time_s,
                    um(m.absorbed_diameter_m),
                    um(m.diameter_after_m)
                ));
            }
        }
        let n = (self.untouched + self.grower + self.absorbed) as f64;
        s.push_str(&format!(
            "\nGrowth paths of all {} initial particles (the paper's three types):\n  \
             1. untouched (never agglomerated):             {:>8} ({:.2} %)\n  \
             2. growers (absorbed smaller ones, survived):  {:>8} ({:.2} %)\n  \
             3. absorbed (taken in by a larger particle):   {:>8} ({:.2} %)\n",
            n as usize,
            self.untouched,
            100.0 * self.untouched as f64 / n,
            self.grower,
            100.0 * self.grower as f64 / n,
            self.absorbed,
            100.0 * self.absorbed as f64 / n,
        ));
        s
    }
}

#[derive(Serialize)]
struct MergeRow {
    order: usize,
    time_s: f64,
    absorbed_id: u32,
    absorbed_diameter_m: f64,
    initial_particles_brought: usize,
    diameter_after_m: f64,
}

#[derive(Serialize)]
struct PathRow {
    category: &'static str,
    count: usize,
    meaning: &'static str,
}

#[derive(Serialize)]
struct TrajectoryRow {
    id: u32,
    role: &'static str,
    step: u64,
    time_s: f64,
    x_m: f64,
    y_m: f64,
    z_m: f64,
    diameter_m: f64,
}

fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), String> {
    let err = |e: csv::Error| format!("cannot write {}: {e}", path.display());
    let mut w = csv::Writer::from_path(path).map_err(err)?;
    for r in rows {
        w.serialize(r).map_err(err)?;
    }
    w.flush()
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn with_suffix(prefix: &Path, suffix: &str) -> PathBuf {
    let mut s = prefix.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Writes `<prefix>_story.csv`, `<prefix>_lineage.csv` and `<prefix>_growth_paths.csv`.
pub fn write_story(story: &Story, prefix: &Path) -> Result<Vec<PathBuf>, String> {
    if let Some(parent) = prefix.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent)
            .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    }
    let h = &story.history;
    let merges: Vec<MergeRow> = h
        .merges
        .iter()
        .enumerate()
        .map(|(k, m)| MergeRow {
            order: k + 1,
            time_s: m.time_s,
            absorbed_id: m.absorbed_id,
            absorbed_diameter_m: m.absorbed_diameter_m,
            initial_particles_brought: story.brought[k],
            diameter_after_m: m.diameter_after_m,
        })
        .collect();
    let tree: Vec<LineageRow> = story
        .tree
        .iter()
        .map(|(depth, parent, m)| LineageRow::new(story.history.id, *depth, *parent, m))
        .collect();
    let paths = [
        PathRow {
            category: "untouched",
            count: story.untouched,
            meaning: "never agglomerated with any particle",
        },
        PathRow {
            category: "grower",
            count: story.grower,
            meaning: "agglomerated with smaller particles and survived, larger",
        },
        PathRow {
            category: "absorbed",
            count: story.absorbed,
            meaning: "agglomerated by a larger particle at some moment",
        },
    ];
    let files = [
        with_suffix(prefix, "_story.csv"),
        with_suffix(prefix, "_lineage.csv"),
        with_suffix(prefix, "_growth_paths.csv"),
    ];
    write_csv(&files[0], &merges)?;
    write_csv(&files[1], &tree)?;
    write_csv(&files[2], &paths)?;
    Ok(files.to_vec())
}

/// Positions of a set of ids after every step, unwrapped across the periodic
/// faces (each step's move is far below half the box, so the minimum image of
/// successive wrapped positions is the true move).
pub struct Tracker {
    bx: PeriodicBox,
    slot: HashMap<u32, usize>,
    last: Vec<Option<Vec3>>,
    unwrapped: Vec<Vec3>,
    /// Per id: (step, time, unwrapped position, diameter).
    pub points: Vec<Vec<(u64, f64, Vec3, f64)>>,
}

impl Tracker {
    pub fn new(ids: &[u32], bx: PeriodicBox) -> Tracker {
        Tracker {
            bx,
            slot: ids.iter().enumerate().map(|(k, &id)| (id, k)).collect(),
            last: vec![None; ids.len()],
            unwrapped: vec![Vec3::zeros(); ids.len()],
            points: vec![Vec::new(); ids.len()],
        }
    }

    pub fn observe(&mut self, sim: &Simulation) {
        let p = &sim.particles;
        for (i, id) in p.id.iter().enumerate() {
            if let Some(&k) = self.slot.get(id) {
                let x = p.pos[i];
                self.unwrapped[k] = match self.last[k] {
                    None => x,
                    Some(prev) => self.unwrapped[k] + self.bx.min_image(&prev, &x),
                };
                self.last[k] = Some(x);
                self.points[k].push((sim.step, sim.time, self.unwrapped[k], p.diameter[i]));
            }
        }
    }
}

/// The trajectories of a story's members from a re-run of the recorded case.
pub struct Trajectories {
    pub ids: Vec<u32>,
    pub points: Vec<Vec<(u64, f64, Vec3, f64)>>,
}

/// Re-runs the case of `run` recording the members' positions; refuses a
/// re-run that does not reproduce the recorded counts and events.
pub fn trace(run: &RunDir, story: &Story, threads: usize) -> Result<Trajectories, String> {
    let mut case = run.case.clone();
    // Snapshots do not change the physics; the re-run needs none.
    case.output.vtk_interval_s = 0.0;
    let ids = story.members.clone();
    let bx = PeriodicBox::new(case.domain.edge_m);
    let mut tracker = Tracker::new(&ids, bx);
    let control = RunControl {
        checkpoint: None,
        threads,
        progress: false,
        interrupt: None,
    };
    let r = run_observed(&case, &control, &mut |sim| tracker.observe(sim)).map_err(|e| {
        format!(
            "re-running the case of {}: {e}",
            run.dir.join("summary.json").display()
        )
    })?;
    let c = &r.sim.counts;
    let rec = &run.summary["counts"];
    let recorded = |k: &str| rec[k].as_u64().unwrap_or(u64::MAX);
    let mut diffs = Vec::new();
    for (k, v) in [
        ("collisions", c.collisions),
        ("agglomerations", c.agglomerations),
        ("friction_collisions", c.friction_collisions),
    ] {
        if recorded(k) != v {
            diffs.push(format!("{k}: recorded {}, re-run {v}", recorded(k)));
        }
    }
    if r.sim.events.len() != run.events.len() {
        diffs.push(format!(
            "events: recorded {}, re-run {}",
            run.events.len(),
            r.sim.events.len()
        ));
    }
    // The same contact, whichever of the pair is listed first.
    let key = |e: &CollisionEvent| (e.step, e.id1.min(e.id2), e.id1.max(e.id2), e.outcome);
    let first_diff = r
        .sim
        .events
        .iter()
        .zip(&run.events)
        .position(|(a, b)| key(a) != key(b));
    if let Some(k) = first_diff {
        let (a, b) = (&run.events[k], &r.sim.events[k]);
        diffs.push(format!(
            "event {k}: recorded ids {}-{} {} at step {}, re-run ids {}-{} {} at step {}",
            a.id1,
            a.id2,
            a.outcome.name(),
            a.step,
            b.id1,
            b.id2,
            b.outcome.name(),
            b.step
        ));
    }
    if !diffs.is_empty() {
        return Err(format!(
            "the re-run of the case in {} does not reproduce the recorded run ({}): trajectories from it would \
             not be this run's; was the run written by another sootpath version (it says {}, this is {})?",
            run.dir.join("summary.json").display(),
            diffs.join("; "),
            run.summary["run"]["version"],
            env!("CARGO_PKG_VERSION")
        ));
    }
    let mut points = tracker.points;
    align_images(story, &ids, &mut points, bx.edge);
    Ok(Trajectories { ids, points })
}

/// Shifts each absorbed member's trajectory by whole box edges so that it
/// ends beside its absorber (they met across a periodic face perhaps), parents
/// before children, so the tree is drawn in one piece.
fn align_images(story: &Story, ids: &[u32], points: &mut [Vec<(u64, f64, Vec3, f64)>], edge: f64) {
    let slot: HashMap<u32, usize> = ids.iter().enumerate().map(|(k, &id)| (id, k)).collect();
    for (_, parent, m) in &story.tree {
        let (Some(&pk), Some(&ck)) = (slot.get(parent), slot.get(&m.absorbed_id)) else {
            continue;
        };
        let Some(&(step, _, cx, _)) = points[ck].last() else {
            continue;
        };
        let Some(&(_, _, px, _)) = points[pk].iter().find(|q| q.0 == step) else {
            continue;
        };
        let shift = (px - cx).map(|d| (d / edge).round() * edge);
        if shift != Vec3::zeros() {
            for q in &mut points[ck] {
                q.2 += shift;
            }
        }
    }
}

/// Writes `<prefix>_trajectories.csv` and `<prefix>_trajectories.vtp` (polylines).
pub fn write_trajectories(
    story: &Story,
    t: &Trajectories,
    prefix: &Path,
) -> Result<Vec<PathBuf>, String> {
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    for (id, pts) in t.ids.iter().zip(&t.points) {
        let role = if *id == story.history.id {
            "tracked"
        } else {
            "constituent"
        };
        for &(step, time, x, d) in pts {
            rows.push(TrajectoryRow {
                id: *id,
                role,
                step,
                time_s: time,
                x_m: x.x,
                y_m: x.y,
                z_m: x.z,
                diameter_m: d,
            });
        }
        lines.push(crate::output::vtk::Polyline {
            id: *id,
            points: pts
                .iter()
                .map(|&(_, time, x, d)| (time, [x.x, x.y, x.z], d))
                .collect(),
        });
    }
    let csv = with_suffix(prefix, "_trajectories.csv");
    let vtp = with_suffix(prefix, "_trajectories.vtp");
    write_csv(&csv, &rows)?;
    crate::output::vtk::write_polylines(&vtp, &lines)?;
    Ok(vec![csv, vtp])
}
