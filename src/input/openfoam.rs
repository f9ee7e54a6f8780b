//! Reader for the VTK export of the OpenFOAM pipe case (docs/model.md section 2, source 3).
//!
//! The case (`cases/openfoam/`) is a fully developed pipe flow solved on a
//! 5-degree wedge around the **x axis** (y = z = 0); `foamToVTK` exports it as
//! a `.vtm` multiblock index pointing at `<case>_<iter>/internal.vtu` (cell
//! data: k, epsilon, U, ..., and the exact cell centres `C` and volumes `V`
//! written by the `writeCellCentres`/`writeCellVolumes` function objects).
//!
//! [`read_turbulence`] accepts the `.vtm` index, the `.vtu` itself, a legacy
//! `.vtk` export (`foamToVTK -legacy`, ascii or binary), the `.vtm.series`
//! index foamToVTK writes beside them (its entry of the largest time is read),
//! or a directory: an OpenFOAM case after foamToVTK, or one written by
//! `cases/openfoam/run.sh` (the case and its `result.json`); of a directory
//! the export of the latest time in its `VTK/` folder is read. It returns k
//! and epsilon either at the cell whose centre is nearest to a radial position
//! r/R, or as a volume-weighted average over all cells (which, for a slab of
//! uniform cross-section, is the cross-section average), and the bulk velocity
//! and temperature the export was solved at, where they can be known, so that
//! a run can say when they are not its own gas's.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use vtkio::model::{Attribute, CellType, DataSet, UnstructuredGridPiece};
use vtkio::Vtk;

/// Where to take k and epsilon from.
#[derive(Debug, Clone, PartialEq)]
pub enum SampleSpec {
    /// The cell whose centre is nearest to radius `r_over_r * R` (0 = axis, 1 = wall).
    Radial { r_over_r: f64 },
    /// Volume-weighted average over all cells of the export.
    Average,
}

/// A number with where it came from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sourced {
    pub value: f64,
    /// Where it came from, in words (a file and key, or how it was computed).
    pub source: String,
}

/// k and epsilon taken from an OpenFOAM export, with where they came from.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OpenFoamTurbulence {
    /// Path as given by the user.
    pub file: PathBuf,
    /// The export file chosen for it (the file itself when a file was given).
    pub export: PathBuf,
    /// How `export` was chosen, when `file` was a directory or a `.vtm.series`.
    pub selection: Option<String>,
    /// The `.vtu` or `.vtk` actually read.
    pub dataset: PathBuf,
    /// Time (SIMPLE iteration for a steady run) of the export, if known.
    pub time: Option<f64>,
    /// Human-readable description of the sample.
    pub sample: String,
    /// Cell index used for a point sample.
    pub cell: Option<usize>,
    /// That cell's centre, m.
    pub cell_centre_m: Option<[f64; 3]>,
    /// r/R of that cell's centre.
    pub cell_r_over_r: Option<f64>,
    /// Pipe radius from the mesh: largest distance of a mesh point from the x axis, m.
    pub pipe_radius_m: f64,
    /// Turbulent kinetic energy, m^2/s^2.
    pub k_m2_s2: f64,
    /// Dissipation rate, m^2/s^3.
    pub epsilon_m2_s3: f64,
    /// Bulk velocity the export was solved at, m/s: from the case's
    /// `result.json`, else sum U_x V / sum V over the exported cells.
    pub bulk_velocity_m_s: Option<Sourced>,
    /// Gas temperature the export was solved at, K: from the case's
    /// `result.json`, else the volume average of an exported `T` field.
    pub temperature_k: Option<Sourced>,
    /// Whether the solution converged, and where that was read (the case's
    /// `result.json` or the solver's log); `None` where neither is found.
    pub convergence: Option<String>,
    /// What makes the export's k and epsilon doubtful for the pipe the run
    /// assumes (flow not along the axis, a solver that did not converge, no
    /// way to tell), for the run's warnings.
    pub warnings: Vec<String>,
}

/// Everything that can go wrong reading an export. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum OpenFoamError {
    #[error("OpenFOAM export {path}: file does not exist")]
    Missing { path: PathBuf },
    #[error("OpenFOAM export {path}: cannot read it: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("OpenFOAM export {path}: not a usable .vtm index: {problem}")]
    BadIndex { path: PathBuf, problem: String },
    #[error("OpenFOAM export {path}: cannot parse the VTK data: {problem}")]
    Parse { path: PathBuf, problem: String },
    #[error(
        "OpenFOAM export {path}: unsupported file type (expected .vtm, .vtu, legacy .vtk, .vtm.series, \
         or a directory holding a VTK/ folder)"
    )]
    UnsupportedFile { path: PathBuf },
    #[error("OpenFOAM export {path}: {problem}")]
    NoExport { path: PathBuf, problem: String },
    #[error("OpenFOAM export {path}: not a usable .vtm.series index: {problem}")]
    BadSeries { path: PathBuf, problem: String },
    #[error(
        "OpenFOAM export {path}: holds {found}, not an unstructured grid; \
         give the internal mesh (.vtm index, internal.vtu or legacy .vtk), not a boundary patch"
    )]
    WrongKind { path: PathBuf, found: String },
    #[error("OpenFOAM export {path}: {problem}")]
    BadMesh { path: PathBuf, problem: String },
    #[error(
        "OpenFOAM export {path}: no cell field '{field}' (cell fields present: {present}); \
         a laminar run has no k or epsilon, and foamToVTK must be asked for them \
         (-fields '(k epsilon ...)')"
    )]
    MissingField {
        path: PathBuf,
        field: String,
        present: String,
    },
    #[error("OpenFOAM export {path}: cell field '{field}' {problem}")]
    BadField {
        path: PathBuf,
        field: String,
        problem: String,
    },
    #[error(
        "OpenFOAM export {path}: {field} = {value} in cell {cell}; it must be finite and positive"
    )]
    BadValue {
        path: PathBuf,
        field: String,
        cell: usize,
        value: f64,
    },
    #[error("sample position r/R = {r_over_r} (for {path}) is outside [0, 1]")]
    SampleOutOfRange { path: PathBuf, r_over_r: f64 },
    #[error(
        "OpenFOAM export {path}: sample position r/R = {r_over_r} (r = {r_m} m) is outside the mesh, \
         which spans r = {r_min_m} .. {r_max_m} m from the x axis"
    )]
    OutsideMesh {
        path: PathBuf,
        r_over_r: f64,
        r_m: f64,
        r_min_m: f64,
        r_max_m: f64,
    },
}

type Result<T> = std::result::Result<T, OpenFoamError>;

/// Read k and epsilon from an OpenFOAM VTK export (see the module docs).
pub fn read_turbulence(path: &Path, sample: &SampleSpec) -> Result<OpenFoamTurbulence> {
    if let SampleSpec::Radial { r_over_r } = sample {
        if !(r_over_r.is_finite() && (0.0..=1.0).contains(r_over_r)) {
            return Err(OpenFoamError::SampleOutOfRange {
                path: path.to_path_buf(),
                r_over_r: *r_over_r,
            });
        }
    }
    let (export, selection) = locate_export(path)?;
    let (dataset, index_time) = resolve_dataset(&export)?;
    let grid = load_grid(&dataset)?;
    let time = grid.time.or(index_time);

    let n = grid.num_cells;
    if n == 0 || grid.points.is_empty() {
        return Err(OpenFoamError::BadMesh {
            path: dataset,
            problem: "the mesh has no cells".into(),
        });
    }
    let k = grid.scalar(&dataset, "k")?;
    let epsilon = grid.scalar(&dataset, "epsilon")?;
    for (name, values) in [("k", &k), ("epsilon", &epsilon)] {
        if let Some((cell, &value)) = values
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v > 0.0))
        {
            return Err(OpenFoamError::BadValue {
                path: dataset.clone(),
                field: name.into(),
                cell,
                value,
            });
        }
    }

    // Radial extent of the mesh about the pipe (x) axis.
    let radius = |p: &[f64; 3]| p[1].hypot(p[2]);
    let r_max = grid.points.iter().map(radius).fold(0.0, f64::max);
    let r_min = grid.points.iter().map(radius).fold(f64::INFINITY, f64::min);
    if !(r_max.is_finite() && r_max > 0.0) {
        return Err(OpenFoamError::BadMesh {
            path: dataset,
            problem: format!("the mesh points do not surround the x axis (largest radius {r_max})"),
        });
    }

    let (centres, volumes) = grid.centres_and_volumes(&dataset)?;
    check_pipe(&dataset, &grid.points, &volumes)?;
    let mut warnings = flow_along_axis(&dataset, &grid, &volumes)?;
    let convergence = convergence(&export, &dataset);
    match &convergence {
        Ok(c) => {
            if let Some(w) = &c.problem {
                warnings.push(w.clone());
            }
        }
        Err(w) => warnings.push(w.clone()),
    }

    let (bulk_velocity_m_s, temperature_k) = solved_conditions(&export, &dataset, &grid, &volumes)?;
    let mut out = OpenFoamTurbulence {
        file: path.to_path_buf(),
        export,
        selection,
        dataset: dataset.clone(),
        time,
        sample: String::new(),
        cell: None,
        cell_centre_m: None,
        cell_r_over_r: None,
        pipe_radius_m: r_max,
        k_m2_s2: 0.0,
        epsilon_m2_s3: 0.0,
        bulk_velocity_m_s,
        temperature_k,
        convergence: convergence.ok().map(|c| c.said),
        warnings,
    };
    match sample {
        SampleSpec::Average => {
            let total: f64 = volumes.iter().sum();
            let avg = |f: &[f64]| f.iter().zip(&volumes).map(|(a, w)| a * w).sum::<f64>() / total;
            out.k_m2_s2 = avg(&k);
            out.epsilon_m2_s3 = avg(&epsilon);
            out.sample = format!("volume-weighted cross-section average over {n} cells");
        }
        SampleSpec::Radial { r_over_r } => {
            let r_target = r_over_r * r_max;
            // Tolerance for round-off in the float32 coordinates.
            let tol = 1e-6 * r_max;
            if r_target < r_min - tol || r_target > r_max + tol {
                return Err(OpenFoamError::OutsideMesh {
                    path: dataset,
                    r_over_r: *r_over_r,
                    r_m: r_target,
                    r_min_m: r_min,
                    r_max_m: r_max,
                });
            }
            // Distance in the meridional (wedge) plane: each cell centre is
            // mapped to (x, r = sqrt(y^2 + z^2)) and compared with the point
            // (x_mid, r_target), x_mid the middle of the cell centres' axial
            // range. In the periodic slab the flow does not depend on x, so
            // in effect this is the cell whose centre radius is nearest to
            // r_target; ties go to the lowest cell index.
            let (x_lo, x_hi) = centres
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                    (lo.min(c[0]), hi.max(c[0]))
                });
            let x_mid = 0.5 * (x_lo + x_hi);
            let mut best = 0;
            let mut best_d2 = f64::INFINITY;
            for (i, c) in centres.iter().enumerate() {
                let d2 = (c[0] - x_mid).powi(2) + (radius(c) - r_target).powi(2);
                if d2 < best_d2 {
                    best = i;
                    best_d2 = d2;
                }
            }
            let c = centres[best];
            out.cell = Some(best);
            out.cell_centre_m = Some(c);
            out.cell_r_over_r = Some(radius(&c) / r_max);
            out.k_m2_s2 = k[best];
            out.epsilon_m2_s3 = epsilon[best];
            out.sample = format!(
                "r/R = {r_over_r:.3} (nearest cell centre: cell {best} at r/R = {:.4})",
                radius(&c) / r_max
            );
        }
    }
    Ok(out)
}

/// How far a mesh's volume may be from that of the pipe (or wedge of it)
/// its extent describes: a polygonal full pipe of 16 faces has 0.974 of the
/// circle's area, a one-cell 5-degree wedge 0.9997 of its sector's.
const PIPE_VOLUME_TOLERANCE: f64 = 0.1;

/// The mesh's volume over that of the pipe its points span about `axis`
/// (0, 1, 2 = x, y, z): the sector of the points' angular extent, between
/// their smallest and largest radius (an export of the outer cells only is
/// an annulus), over their axial length. 1 for a pipe or wedge about the
/// axis; a channel, a step or a pipe about another axis is far from it.
fn pipe_fill(points: &[[f64; 3]], volume: f64, axis: usize) -> f64 {
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    let r = |p: &[f64; 3]| p[a].hypot(p[b]);
    let r_max = points.iter().map(r).fold(0.0, f64::max);
    let r_min = points.iter().map(r).fold(f64::INFINITY, f64::min);
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[axis]), hi.max(p[axis]))
        });
    // The angular extent: the full turn less the largest gap between the
    // angles of the points off the axis.
    let mut angles: Vec<f64> = points
        .iter()
        .filter(|p| r(p) > 1e-6 * r_max)
        .map(|p| p[b].atan2(p[a]))
        .collect();
    angles.sort_by(f64::total_cmp);
    let tau = std::f64::consts::TAU;
    let gap = match (angles.first(), angles.last()) {
        (Some(first), Some(last)) => angles
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(first + tau - last, f64::max),
        _ => tau,
    };
    let span = tau - gap;
    volume / (0.5 * span * (r_max * r_max - r_min * r_min) * (hi - lo))
}

/// Refuses a mesh that is not a pipe (or a wedge of one) about the x axis,
/// which the sample positions r/R and the pipe radius assume: its volume
/// must be that of the pipe its extent spans. Where another axis fits, the
/// message says so.
fn check_pipe(dataset: &Path, points: &[[f64; 3]], volumes: &[f64]) -> Result<()> {
    let volume: f64 = volumes.iter().sum();
    let fill = pipe_fill(points, volume, 0);
    if (fill - 1.0).abs() <= PIPE_VOLUME_TOLERANCE {
        return Ok(());
    }
    let other = [(1, "y"), (2, "z")]
        .into_iter()
        .find(|&(axis, _)| (pipe_fill(points, volume, axis) - 1.0).abs() <= PIPE_VOLUME_TOLERANCE)
        .map_or(String::new(), |(_, name)| {
            format!(
                "; it does fit a pipe about the {name} axis: the reader takes the pipe's axis to be x \
                 (as cases/openfoam solves it), so rotate the case"
            )
        });
    Err(OpenFoamError::BadMesh {
        path: dataset.to_path_buf(),
        problem: format!(
            "not a pipe about the x axis: the cells' volume is {fill:.3} times that of the pipe (or wedge) \
             the mesh spans about x (expected 1 within {PIPE_VOLUME_TOLERANCE}), so it is a channel, a step \
             or another geometry, whose k and epsilon at r/R or averaged are not those of the pipe flow the \
             run assumes (docs/model.md section 2){other}"
        ),
    })
}

/// Volume share of reverse flow, and rms cross flow over the bulk velocity,
/// beyond which an export is warned about as not a developed pipe flow.
const REVERSE_FLOW_SHARE: f64 = 0.01;
const CROSS_FLOW_RATIO: f64 = 0.05;

/// Warnings where the exported U is not a developed flow along x: reverse
/// flow (a recirculation) in more than 1 % of the volume, or an rms cross
/// flow above 5 % of the bulk velocity. Nothing without a U field.
fn flow_along_axis(dataset: &Path, grid: &Grid, volumes: &[f64]) -> Result<Vec<String>> {
    if !grid.cell_data.contains_key("U") {
        return Ok(Vec::new());
    }
    let u = grid.field(dataset, "U", 3)?;
    let total: f64 = volumes.iter().sum();
    let (mut bulk, mut reverse, mut cross2) = (0.0, 0.0, 0.0);
    for (u, v) in u.chunks_exact(3).zip(volumes) {
        bulk += u[0] * v;
        if u[0] <= 0.0 {
            reverse += v;
        }
        cross2 += (u[1] * u[1] + u[2] * u[2]) * v;
    }
    let (bulk, reverse, cross) = (bulk / total, reverse / total, (cross2 / total).sqrt());
    let mut out = Vec::new();
    if reverse > REVERSE_FLOW_SHARE {
        out.push(format!(
            "OpenFOAM export {}: U_x <= 0 in {:.1} % of the volume: a recirculation, not the developed pipe \
             flow along x the reader assumes; its k and epsilon may not be the pipe's",
            dataset.display(),
            100.0 * reverse
        ));
    }
    if bulk > 0.0 && cross > CROSS_FLOW_RATIO * bulk {
        out.push(format!(
            "OpenFOAM export {}: rms cross flow (U_y, U_z) is {:.3} of the bulk velocity {bulk:.4} m/s: \
             not the developed pipe flow along x the reader assumes",
            dataset.display(),
            cross / bulk
        ));
    }
    Ok(out)
}

/// Whether the solver converged, in words, with a warning where it did not.
struct Convergence {
    said: String,
    problem: Option<String>,
}

/// Largest final initial residual of a SIMPLE run that stopped without
/// meeting its residualControl, beyond which it is warned about.
const RESIDUAL_LIMIT: f64 = 1e-3;

/// Convergence of the export's run: `result.json`'s `converged` (written by
/// cases/openfoam/run.sh), else the solver's log (`log.simpleFoam`, or
/// `log`, beside the export or in the case folder above its `VTK/`): its
/// "SIMPLE solution converged" line, or its last initial residuals. Err:
/// why it could not be told.
fn convergence(export: &Path, dataset: &Path) -> std::result::Result<Convergence, String> {
    if let Some(rj) = result_json_near(export, dataset) {
        let json: Option<serde_json::Value> = std::fs::read(&rj)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok());
        if let Some(c) = json
            .as_ref()
            .and_then(|j| j.get("converged"))
            .and_then(|c| c.as_bool())
        {
            let said = format!("{}: converged = {c}", rj.display());
            let problem = (!c).then(|| {
                format!(
                    "OpenFOAM export {}: the solver did not converge ({}); its k and epsilon are not a \
                     steady solution",
                    export.display(),
                    said
                )
            });
            return Ok(Convergence { said, problem });
        }
    }
    let log = [export, dataset]
        .iter()
        .flat_map(|p| p.ancestors().skip(1).take(3))
        .flat_map(|d| [d.join("log.simpleFoam"), d.join("log")])
        .find(|p| p.is_file());
    let Some(log) = log else {
        return Err(format!(
            "OpenFOAM export {}: whether its solver converged was not checked: no result.json with \
             `converged` and no solver log (log.simpleFoam) beside it or in its case folder",
            export.display()
        ));
    };
    let text = std::fs::read_to_string(&log).map_err(|e| {
        format!(
            "OpenFOAM export {}: whether its solver converged was not checked: cannot read {}: {e}",
            export.display(),
            log.display()
        )
    })?;
    if let Some(line) = text
        .lines()
        .rev()
        .find(|l| l.contains("solution converged in"))
    {
        return Ok(Convergence {
            said: format!("{}: {}", log.display(), line.trim()),
            problem: None,
        });
    }
    // The last initial residual of each field solved.
    let mut last: Vec<(String, f64)> = Vec::new();
    for l in text.lines() {
        let (Some(f), Some(r)) = (l.find("Solving for "), l.find("Initial residual = ")) else {
            continue;
        };
        let field = l[f + 12..]
            .split(',')
            .next()
            .unwrap_or("")
            .trim()
            .to_string();
        let value = l[r + 19..]
            .split(',')
            .next()
            .and_then(|v| v.trim().parse::<f64>().ok());
        if let Some(v) = value {
            match last.iter_mut().find(|(name, _)| *name == field) {
                Some(e) => e.1 = v,
                None => last.push((field, v)),
            }
        }
    }
    let Some((field, worst)) = last.iter().cloned().max_by(|a, b| a.1.total_cmp(&b.1)) else {
        return Err(format!(
            "OpenFOAM export {}: whether its solver converged was not checked: {} has no residuals",
            export.display(),
            log.display()
        ));
    };
    let said = format!(
        "{}: no convergence line; last initial residuals up to {worst:e} ({field})",
        log.display()
    );
    let problem = (worst > RESIDUAL_LIMIT).then(|| {
        format!(
            "OpenFOAM export {}: the solver stopped unconverged: the last initial residual of {field} is \
             {worst:e} (> {RESIDUAL_LIMIT:e}) in {}; its k and epsilon are not a steady solution",
            export.display(),
            log.display()
        )
    });
    Ok(Convergence { said, problem })
}

/// The unstructured grid of an export, in f64.
struct Grid {
    points: Vec<[f64; 3]>,
    num_cells: usize,
    /// Point indices of each cell, and its VTK type.
    cells: Vec<(CellType, Vec<usize>)>,
    /// Cell fields: name -> (components, values).
    cell_data: HashMap<String, (usize, Vec<f64>)>,
    time: Option<f64>,
}

impl Grid {
    fn field(&self, path: &Path, name: &str, ncomp: usize) -> Result<&[f64]> {
        let (nc, values) = self
            .cell_data
            .get(name)
            .ok_or_else(|| OpenFoamError::MissingField {
                path: path.to_path_buf(),
                field: name.into(),
                present: {
                    let mut names: Vec<&str> = self.cell_data.keys().map(|s| s.as_str()).collect();
                    names.sort_unstable();
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                },
            })?;
        if *nc != ncomp || values.len() != ncomp * self.num_cells {
            return Err(OpenFoamError::BadField {
                path: path.to_path_buf(),
                field: name.into(),
                problem: format!(
                    "has {nc} component(s) and {} values; expected {ncomp} component(s) for each of {} cells",
                    values.len(),
                    self.num_cells
                ),
            });
        }
        Ok(values)
    }

    fn scalar(&self, path: &Path, name: &str) -> Result<Vec<f64>> {
        self.field(path, name, 1).map(|v| v.to_vec())
    }

    /// Cell centres and volumes: the exported `C` and `V` when present
    /// (exact, from OpenFOAM), otherwise computed from the cell vertices.
    fn centres_and_volumes(&self, path: &Path) -> Result<(Vec<[f64; 3]>, Vec<f64>)> {
        let from_vertices = if self.cell_data.contains_key("C") && self.cell_data.contains_key("V")
        {
            None
        } else {
            Some(self.geometric_centres_and_volumes(path)?)
        };
        let centres = if self.cell_data.contains_key("C") {
            self.field(path, "C", 3)?
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect()
        } else {
            from_vertices.as_ref().expect("computed above").0.clone()
        };
        let volumes = if self.cell_data.contains_key("V") {
            self.field(path, "V", 1)?.to_vec()
        } else {
            from_vertices.as_ref().expect("computed above").1.clone()
        };
        for (name, bad) in [
            (
                "C",
                centres
                    .iter()
                    .position(|c| !c.iter().all(|x| x.is_finite())),
            ),
            (
                "V",
                volumes.iter().position(|v| !(v.is_finite() && *v > 0.0)),
            ),
        ] {
            if let Some(cell) = bad {
                return Err(OpenFoamError::BadField {
                    path: path.to_path_buf(),
                    field: name.into(),
                    problem: format!("is not finite (or, for V, not positive) in cell {cell}"),
                });
            }
        }
        Ok((centres, volumes))
    }

    /// Fallback when the export lacks `C` or `V` (it was made without the
    /// writeCellCentres/writeCellVolumes function objects). A plain vertex
    /// average of a cell's points is biased for the annular hex cells (its
    /// radius is below the centroid's), so, like OpenFOAM itself, each face is
    /// split into triangles about its vertex average, each triangle joined to
    /// the cell's vertex average into a tetrahedron, and the centre is the
    /// volume-weighted centroid of those tetrahedra. Collapsed (degenerate)
    /// faces of the wedge cells on the axis contribute nothing.
    fn geometric_centres_and_volumes(&self, path: &Path) -> Result<(Vec<[f64; 3]>, Vec<f64>)> {
        let mut centres = Vec::with_capacity(self.cells.len());
        let mut volumes = Vec::with_capacity(self.cells.len());
        for (i, (kind, verts)) in self.cells.iter().enumerate() {
            let faces: &[&[usize]] = match (kind, verts.len()) {
                (CellType::Tetra, 4) => &[&[0, 2, 1], &[0, 1, 3], &[1, 2, 3], &[0, 3, 2]],
                (CellType::Pyramid, 5) => &[&[0, 3, 2, 1], &[0, 1, 4], &[1, 2, 4], &[2, 3, 4], &[3, 0, 4]],
                (CellType::Wedge, 6) => &[&[0, 1, 2], &[3, 5, 4], &[0, 3, 4, 1], &[1, 4, 5, 2], &[2, 5, 3, 0]],
                (CellType::Hexahedron, 8) => &[
                    &[0, 3, 2, 1],
                    &[4, 5, 6, 7],
                    &[0, 1, 5, 4],
                    &[1, 2, 6, 5],
                    &[2, 3, 7, 6],
                    &[3, 0, 4, 7],
                ],
                _ => {
                    return Err(OpenFoamError::BadMesh {
                        path: path.to_path_buf(),
                        problem: format!(
                            "cell {i} is a {kind:?} with {} points; without exported cell centres C and \
                             volumes V only tetra, pyramid, wedge and hexahedron cells are handled",
                            verts.len()
                        ),
                    })
                }
            };
            let p = |j: usize| -> Result<[f64; 3]> {
                self.points
                    .get(verts[j])
                    .copied()
                    .ok_or_else(|| OpenFoamError::BadMesh {
                        path: path.to_path_buf(),
                        problem: format!(
                            "cell {i} refers to point {} of {}",
                            verts[j],
                            self.points.len()
                        ),
                    })
            };
            let mut apex = [0.0; 3];
            for j in 0..verts.len() {
                let q = p(j)?;
                for d in 0..3 {
                    apex[d] += q[d] / verts.len() as f64;
                }
            }
            let mut vol = 0.0;
            let mut moment = [0.0; 3];
            for face in faces {
                let mut fc = [0.0; 3];
                for &j in face.iter() {
                    let q = p(j)?;
                    for d in 0..3 {
                        fc[d] += q[d] / face.len() as f64;
                    }
                }
                for e in 0..face.len() {
                    let a = p(face[e])?;
                    let b = p(face[(e + 1) % face.len()])?;
                    let tv = tet_volume(apex, fc, a, b).abs();
                    vol += tv;
                    for d in 0..3 {
                        moment[d] += tv * (apex[d] + fc[d] + a[d] + b[d]) / 4.0;
                    }
                }
            }
            if vol > 0.0 {
                centres.push([moment[0] / vol, moment[1] / vol, moment[2] / vol]);
            } else {
                centres.push(apex);
            }
            volumes.push(vol);
        }
        Ok((centres, volumes))
    }
}

fn tet_volume(a: [f64; 3], b: [f64; 3], c: [f64; 3], d: [f64; 3]) -> f64 {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0]))
        / 6.0
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    if !path.exists() {
        return Err(OpenFoamError::Missing {
            path: path.to_path_buf(),
        });
    }
    std::fs::read(path).map_err(|source| OpenFoamError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// The export file that `path` names: a directory's latest export in its
/// `VTK/` folder, a `.vtm.series` index's entry of the largest time, or the
/// file itself; with a sentence saying how it was chosen (None for a file).
pub fn locate_export(path: &Path) -> Result<(PathBuf, Option<String>)> {
    if path.is_dir() {
        return latest_in_case(path);
    }
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if name.to_ascii_lowercase().ends_with(".vtm.series") {
        return series_entry(path);
    }
    Ok((path.to_path_buf(), None))
}

/// The time of an export file in a `VTK/` folder: a `.vtm`'s header time,
/// else the number that ends its name (`<case>_<time>.vtm`, foamToVTK's).
fn export_time(file: &Path) -> Option<f64> {
    if extension(file) == "vtm" {
        if let Some(t) = std::fs::read(file)
            .ok()
            .and_then(|b| time_value(&String::from_utf8_lossy(&b)))
        {
            return Some(t);
        }
    }
    let stem = file.file_stem()?.to_str()?;
    stem.rsplit('_').next()?.parse::<f64>().ok()
}

fn latest_in_case(dir: &Path) -> Result<(PathBuf, Option<String>)> {
    let no_export = |problem: String| OpenFoamError::NoExport {
        path: dir.to_path_buf(),
        problem,
    };
    let expected = "expected an OpenFOAM case directory after foamToVTK (holding VTK/<case>_<time>.vtm), \
                    or a directory written by cases/openfoam/run.sh (holding result.json and the case)";
    let vtk = dir.join("VTK");
    if !vtk.is_dir() {
        return Err(no_export(format!(
            "a directory without a VTK/ folder: {expected}"
        )));
    }
    let entries = std::fs::read_dir(&vtk).map_err(|source| OpenFoamError::Io {
        path: vtk.clone(),
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    // The XML index if there is one; a legacy export (foamToVTK -legacy) otherwise.
    let mut kind = "vtm";
    let mut candidates: Vec<&PathBuf> = files.iter().filter(|p| extension(p) == "vtm").collect();
    if candidates.is_empty() {
        kind = "vtk";
        candidates = files.iter().filter(|p| extension(p) == "vtk").collect();
    }
    if candidates.is_empty() {
        return Err(no_export(format!(
            "its VTK/ folder holds no .vtm or legacy .vtk export (run foamToVTK in the case): {expected}"
        )));
    }
    let mut timed = Vec::with_capacity(candidates.len());
    for c in &candidates {
        let t = export_time(c).ok_or_else(|| {
            no_export(format!(
                "cannot tell the time of {} (no time in its header, and its name does not end in \
                 _<time>), so the latest of the {} .{kind} exports in VTK/ is unknown: name one file instead",
                c.display(),
                candidates.len()
            ))
        })?;
        timed.push((t, (*c).clone()));
    }
    // Latest time; of equal times the last name.
    let (t, chosen) = timed
        .iter()
        .max_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)))
        .cloned()
        .expect("at least one candidate");
    let how = if timed.len() == 1 {
        format!("the only .{kind} export in {} (time {t})", vtk.display())
    } else {
        format!(
            "the latest (time {t}) of the {} .{kind} exports in {}",
            timed.len(),
            vtk.display()
        )
    };
    Ok((chosen, Some(how)))
}

/// The entry of the largest time in a `.vtm.series` file, foamToVTK's JSON
/// index `{"file-series-version": "1.0", "files": [{"name": ..., "time": ...}]}`;
/// names are relative to the series file.
fn series_entry(path: &Path) -> Result<(PathBuf, Option<String>)> {
    let bytes = read_bytes(path)?;
    let bad = |problem: String| OpenFoamError::BadSeries {
        path: path.to_path_buf(),
        problem,
    };
    let json: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| {
        bad(format!(
            "not JSON ({e}): expected {{\"files\": [{{\"name\": ..., \"time\": ...}}, ...]}}"
        ))
    })?;
    let files = json
        .get("files")
        .and_then(|f| f.as_array())
        .ok_or_else(|| bad("it has no \"files\" list".into()))?;
    let mut best: Option<(f64, &str)> = None;
    for (i, entry) in files.iter().enumerate() {
        let name = entry.get("name").and_then(|n| n.as_str());
        let time = entry.get("time").and_then(|t| t.as_f64());
        let (Some(name), Some(time)) = (name, time) else {
            return Err(bad(format!(
                "entry {i} of \"files\" is {entry}, expected {{\"name\": \"<file>\", \"time\": <number>}}"
            )));
        };
        if !time.is_finite() {
            return Err(bad(format!(
                "entry {i} has time {time}, not a finite number"
            )));
        }
        if best.is_none_or(|(t, _)| time >= t) {
            best = Some((time, name));
        }
    }
    let (time, name) = best.ok_or_else(|| bad("its \"files\" list is empty".into()))?;
    let chosen = path.parent().unwrap_or(Path::new("")).join(name);
    let how = format!(
        "the entry of the latest time ({time}) of the {} in {}",
        files.len(),
        path.display()
    );
    Ok((chosen, Some(how)))
}

/// The nearest `result.json` of `cases/openfoam/run.sh` at or above the
/// export (the run directory holds it and `VTK/`), at most three levels up
/// from the dataset (`DIR/VTK/<case>_<time>/internal.vtu`).
fn result_json_near(export: &Path, dataset: &Path) -> Option<PathBuf> {
    for start in [export, dataset] {
        let mut dir = start.parent();
        for _ in 0..3 {
            let d = dir?;
            let candidate = d.join("result.json");
            if candidate.is_file() {
                return Some(candidate);
            }
            dir = d.parent();
        }
    }
    None
}

/// The bulk velocity and temperature an export was solved at: the case's
/// `result.json` (the `velocity_m_s` the flow was driven at by
/// meanVelocityForce, and `temperature_k`) where there is one, else the
/// export's own fields (sum U_x V / sum V; the volume average of T, which the
/// incompressible solver does not write).
fn solved_conditions(
    export: &Path,
    dataset: &Path,
    grid: &Grid,
    volumes: &[f64],
) -> Result<(Option<Sourced>, Option<Sourced>)> {
    let mut velocity = None;
    let mut temperature = None;
    if let Some(rj) = result_json_near(export, dataset) {
        let json: serde_json::Value = std::fs::read(&rj)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .unwrap_or(serde_json::Value::Null);
        let key = |name: &str| {
            json.get(name)
                .and_then(|v| v.as_f64())
                .filter(|v| v.is_finite() && *v > 0.0)
                .map(|value| Sourced {
                    value,
                    source: format!("{} key `{name}`", rj.display()),
                })
        };
        velocity = key("velocity_m_s");
        temperature = key("temperature_k");
    }
    let v_total: f64 = volumes.iter().sum();
    let v_note = if grid.cell_data.contains_key("V") {
        "exported V"
    } else {
        "V from the cell vertices"
    };
    if velocity.is_none() && grid.cell_data.contains_key("U") {
        let u = grid.field(dataset, "U", 3)?;
        let sum: f64 = u.chunks_exact(3).zip(volumes).map(|(u, v)| u[0] * v).sum();
        velocity = Some(Sourced {
            value: sum / v_total,
            source: format!(
                "{}: sum U_x V / sum V over its {} cells ({v_note})",
                dataset.display(),
                grid.num_cells
            ),
        });
    }
    if temperature.is_none() && grid.cell_data.contains_key("T") {
        let t = grid.field(dataset, "T", 1)?;
        let sum: f64 = t.iter().zip(volumes).map(|(t, v)| t * v).sum();
        temperature = Some(Sourced {
            value: sum / v_total,
            source: format!(
                "{}: volume average of T over its {} cells ({v_note})",
                dataset.display(),
                grid.num_cells
            ),
        });
    }
    Ok((velocity, temperature))
}

/// For a `.vtm` index: the internal-mesh dataset it points to (its `file=`
/// attribute, relative to the .vtm) and the index's TimeValue. Any other file
/// is its own dataset.
fn resolve_dataset(path: &Path) -> Result<(PathBuf, Option<f64>)> {
    if extension(path) != "vtm" {
        return Ok((path.to_path_buf(), None));
    }
    let bytes = read_bytes(path)?;
    let text = String::from_utf8_lossy(&bytes);
    let bad = |problem: String| OpenFoamError::BadIndex {
        path: path.to_path_buf(),
        problem,
    };
    if xml_root_type(&text).as_deref() != Some("vtkMultiBlockDataSet") {
        return Err(bad(
            "it is not a VTKFile of type vtkMultiBlockDataSet".into()
        ));
    }
    // foamToVTK writes `<DataSet name='internal' file='case_N/internal.vtu' />`.
    // Take the block named "internal"; failing that, the only DataSet there is.
    let datasets = tags(&text, "DataSet");
    let chosen = datasets
        .iter()
        .find(|t| xml_attr(t, "name").as_deref() == Some("internal"))
        .or(if datasets.len() == 1 {
            datasets.first()
        } else {
            None
        })
        .ok_or_else(|| {
            bad(format!(
                "no DataSet named 'internal' among its {} DataSet entries",
                datasets.len()
            ))
        })?;
    let file = xml_attr(chosen, "file")
        .ok_or_else(|| bad("the internal DataSet has no file= attribute".into()))?;
    let dataset = path.parent().unwrap_or(Path::new("")).join(file);
    Ok((dataset, time_value(&text)))
}

/// The insides of the opening tags `<name ...>` in an XML text.
fn tags<'a>(text: &'a str, name: &str) -> Vec<&'a str> {
    let open = format!("<{name}");
    text.match_indices(open.as_str())
        .filter_map(|(i, _)| {
            let rest = &text[i + open.len()..];
            let next = rest.chars().next()?;
            if !(next.is_whitespace() || next == '>' || next == '/') {
                return None;
            }
            let end = rest.find('>')?;
            Some(&rest[..end])
        })
        .collect()
}

/// Value of attribute `name` in the inside of a tag (single or double quotes).
fn xml_attr(tag: &str, name: &str) -> Option<String> {
    let mut search = 0;
    while let Some(pos) = tag[search..].find(name) {
        let at = search + pos;
        search = at + name.len();
        let before_ok = at == 0 || tag[..at].ends_with(|c: char| c.is_whitespace());
        let rest = tag[at + name.len()..].trim_start();
        if !before_ok || !rest.starts_with('=') {
            continue;
        }
        let rest = rest[1..].trim_start();
        let quote = rest.chars().next()?;
        if quote != '\'' && quote != '"' {
            return None;
        }
        let end = rest[1..].find(quote)?;
        return Some(rest[1..1 + end].to_string());
    }
    None
}

fn xml_root_type(text: &str) -> Option<String> {
    tags(text, "VTKFile")
        .first()
        .and_then(|t| xml_attr(t, "type"))
}

/// Time of an XML export: foamToVTK's header comment `<!-- ... time='357' ... -->`,
/// else an ascii `TimeValue` FieldData array.
fn time_value(text: &str) -> Option<f64> {
    if let Some(start) = text.find("<!--") {
        if let Some(len) = text[start..].find("-->") {
            if let Some(t) =
                xml_attr(&text[start + 4..start + len], "time").and_then(|s| s.trim().parse().ok())
            {
                return Some(t);
            }
        }
    }
    let at = text
        .find("Name='TimeValue'")
        .or_else(|| text.find("Name=\"TimeValue\""))?;
    let tag_end = at + text[at..].find('>')?;
    let tag = &text[..tag_end];
    if !tag[tag.rfind("<DataArray")?..].contains("ascii") {
        return None;
    }
    let body = &text[tag_end + 1..];
    body[..body.find('<')?].trim().parse().ok()
}

/// Reads the grid of a `.vtu` or legacy `.vtk`. The file is untrusted: the
/// legacy headers' counts are checked against the data before vtkio sees it,
/// compressed XML is refused (this build has no decompressor), and any panic
/// left in the VTK crate is caught and reported as a parse error.
fn load_grid(path: &Path) -> Result<Grid> {
    let bytes = read_bytes(path)?;
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| parse_grid(path, &bytes)))
        .unwrap_or_else(|panic| {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(OpenFoamError::Parse {
                path: path.to_path_buf(),
                problem: format!(
                    "the VTK reader failed on it ({what}): the file is damaged, cut short, or its headers \
                     do not match its data"
                ),
            })
        })
}

fn parse_grid(path: &Path, bytes: &[u8]) -> Result<Grid> {
    let parse_err = |e: vtkio::Error| OpenFoamError::Parse {
        path: path.to_path_buf(),
        problem: e.to_string(),
    };
    let (vtk, time) = if extension(path) == "vtk" {
        let (cleaned, time) = strip_legacy_field_data(bytes);
        check_legacy(&cleaned).map_err(|problem| OpenFoamError::Parse {
            path: path.to_path_buf(),
            problem,
        })?;
        (Vtk::parse_legacy_be(&cleaned[..]).map_err(parse_err)?, time)
    } else {
        let text = String::from_utf8_lossy(bytes);
        match xml_root_type(&text) {
            Some(t) if t == "UnstructuredGrid" => {}
            Some(t) => {
                return Err(OpenFoamError::WrongKind {
                    path: path.to_path_buf(),
                    found: format!("a VTK {t} dataset"),
                })
            }
            None => {
                return Err(OpenFoamError::UnsupportedFile {
                    path: path.to_path_buf(),
                })
            }
        }
        if let Some(c) = tags(&text, "VTKFile")
            .first()
            .and_then(|t| xml_attr(t, "compressor"))
        {
            return Err(OpenFoamError::Parse {
                path: path.to_path_buf(),
                problem: format!(
                    "its VTKFile header says compressor='{c}', and this sootpath reads only uncompressed \
                     exports (foamToVTK's default): its data would be taken for compressed blocks whether \
                     or not they are; export it again without compression"
                ),
            });
        }
        check_xml_arrays(&text).map_err(|problem| OpenFoamError::Parse {
            path: path.to_path_buf(),
            problem,
        })?;
        let time = time_value(&text);
        (Vtk::parse_xml(bytes).map_err(parse_err)?, time)
    };
    let pieces = match vtk.data {
        DataSet::UnstructuredGrid { pieces, .. } => pieces,
        other => {
            let found = match other {
                DataSet::ImageData { .. } => "an ImageData (structured points) dataset",
                DataSet::StructuredGrid { .. } => "a StructuredGrid dataset",
                DataSet::RectilinearGrid { .. } => "a RectilinearGrid dataset",
                DataSet::PolyData { .. } => "a PolyData dataset",
                DataSet::Field { .. } => "only a FIELD block",
                DataSet::UnstructuredGrid { .. } => unreachable!(),
            };
            return Err(OpenFoamError::WrongKind {
                path: path.to_path_buf(),
                found: found.into(),
            });
        }
    };
    if pieces.len() != 1 {
        return Err(OpenFoamError::BadMesh {
            path: path.to_path_buf(),
            problem: format!(
                "{} pieces in the grid; a serial foamToVTK export has exactly one",
                pieces.len()
            ),
        });
    }
    let piece: UnstructuredGridPiece = pieces
        .into_iter()
        .next()
        .expect("one piece")
        .into_loaded_piece_data(Some(path))
        .map_err(|e| parse_err(vtkio::Error::Load(e)))?;
    grid_from_piece(path, piece, time)
}

fn grid_from_piece(path: &Path, piece: UnstructuredGridPiece, time: Option<f64>) -> Result<Grid> {
    let bad = |problem: String| OpenFoamError::BadMesh {
        path: path.to_path_buf(),
        problem,
    };
    let coords: Vec<f64> = piece
        .points
        .cast_into::<f64>()
        .ok_or_else(|| bad("point coordinates are not numbers".into()))?;
    if !coords.len().is_multiple_of(3) {
        return Err(bad(format!(
            "{} point coordinates, not a multiple of 3",
            coords.len()
        )));
    }
    let points: Vec<[f64; 3]> = coords.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    if let Some(i) = points.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
        return Err(bad(format!("point {i} has non-finite coordinates")));
    }
    let types = piece.cells.types;
    let num_cells = types.len();
    let (connectivity, offsets) = match piece.cells.cell_verts {
        // vtkio's own conversion asserts; a file whose CELLS counts lie must
        // give an error instead.
        vtkio::model::VertexNumbers::Legacy {
            num_cells,
            vertices,
        } => legacy_topology(num_cells as usize, &vertices).map_err(bad)?,
        xml => xml.into_xml(),
    };
    // offsets give the end of each cell; some files carry a leading zero.
    let offsets: Vec<usize> = if offsets.len() == num_cells + 1 && offsets.first() == Some(&0) {
        offsets[1..].iter().map(|&o| o as usize).collect()
    } else {
        offsets.iter().map(|&o| o as usize).collect()
    };
    if offsets.len() != num_cells || offsets.last().copied().unwrap_or(0) > connectivity.len() {
        return Err(bad(format!(
            "cell connectivity does not match the {num_cells} cell types"
        )));
    }
    let mut cells = Vec::with_capacity(num_cells);
    let mut start = 0;
    for (kind, &end) in types.into_iter().zip(&offsets) {
        if end < start || end > connectivity.len() {
            return Err(bad(format!(
                "cell offsets decrease or pass the end of the {} connectivity entries",
                connectivity.len()
            )));
        }
        cells.push((
            kind,
            connectivity[start..end]
                .iter()
                .map(|&v| v as usize)
                .collect(),
        ));
        start = end;
    }

    let mut cell_data = HashMap::new();
    let mut insert = |name: &str, ncomp: u32, data: &vtkio::model::IOBuffer| -> Result<()> {
        let values = data
            .cast_into::<f64>()
            .ok_or_else(|| OpenFoamError::BadField {
                path: path.to_path_buf(),
                field: name.into(),
                problem: "is not numeric".into(),
            })?;
        cell_data.insert(name.to_string(), (ncomp as usize, values));
        Ok(())
    };
    for attr in &piece.data.cell {
        match attr {
            Attribute::DataArray(a) => insert(&a.name, a.elem.num_comp(), &a.data)?,
            // Legacy files carry the cell fields as arrays of a FIELD block.
            Attribute::Field { data_array, .. } => {
                for a in data_array {
                    insert(&a.name, a.elem, &a.data)?;
                }
            }
        }
    }
    Ok(Grid {
        points,
        num_cells,
        cells,
        cell_data,
        time,
    })
}

/// Inline binary DataArrays must hold at least their byte-count header (4
/// or 8 bytes, base64-encoded): vtkio slices into them unchecked.
fn check_xml_arrays(text: &str) -> std::result::Result<(), String> {
    let header_bytes = match tags(text, "VTKFile")
        .first()
        .and_then(|t| xml_attr(t, "header_type"))
        .as_deref()
    {
        Some("UInt64") => 8usize,
        _ => 4,
    };
    let min_chars = (header_bytes * 4).div_ceil(3);
    for (at, _) in text.match_indices("<DataArray") {
        let rest = &text[at..];
        let Some(end) = rest.find('>') else {
            return Err("a DataArray tag is not closed: the file is cut short".into());
        };
        let tag = &rest[..end];
        if tag.ends_with('/') || xml_attr(tag, "format").as_deref() != Some("binary") {
            continue;
        }
        let body = &rest[end + 1..];
        let body = &body[..body.find('<').unwrap_or(body.len())];
        let chars = body.bytes().filter(|b| !b.is_ascii_whitespace()).count();
        if chars < min_chars {
            return Err(format!(
                "binary DataArray '{}' holds {chars} base64 characters, fewer than its own {header_bytes}-byte \
                 size header needs: the file is cut short or damaged",
                xml_attr(tag, "Name").unwrap_or_default()
            ));
        }
    }
    Ok(())
}

/// Splits legacy `n v1 .. vn` cell lists into connectivity and end offsets,
/// checking that they hold exactly the `num_cells` cells the header states.
fn legacy_topology(
    num_cells: usize,
    vertices: &[u32],
) -> std::result::Result<(Vec<u64>, Vec<u64>), String> {
    let mut connectivity = Vec::with_capacity(vertices.len().saturating_sub(num_cells));
    let mut offsets = Vec::with_capacity(num_cells.min(vertices.len()));
    let mut at = 0;
    while at < vertices.len() {
        let n = vertices[at] as usize;
        let Some(list) = vertices.get(at + 1..at + 1 + n) else {
            return Err(format!(
                "CELLS: cell {} says it has {n} points, but only {} numbers are left in the section",
                offsets.len(),
                vertices.len() - at - 1
            ));
        };
        connectivity.extend(list.iter().map(|&v| v as u64));
        offsets.push(connectivity.len() as u64);
        at += 1 + n;
    }
    if offsets.len() != num_cells {
        return Err(format!(
            "CELLS: the header states {num_cells} cells, its {} numbers hold {}",
            vertices.len(),
            offsets.len()
        ));
    }
    Ok((connectivity, offsets))
}

/// Bytes of one value of a legacy data type, None for types not checked here.
fn legacy_type_size(name: &str) -> Option<usize> {
    Some(match name.to_ascii_lowercase().as_str() {
        "char" | "unsigned_char" => 1,
        "short" | "unsigned_short" => 2,
        "int" | "unsigned_int" | "float" => 4,
        "long" | "unsigned_long" | "double" | "vtktypeint64" | "vtktypeuint64" => 8,
        _ => return None,
    })
}

/// A cursor over a legacy file: header lines and blocks of values.
struct LegacyCursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    binary: bool,
}

impl<'a> LegacyCursor<'a> {
    /// The next line, blank lines skipped; None at the end.
    fn line(&mut self) -> Option<String> {
        loop {
            if self.pos >= self.bytes.len() {
                return None;
            }
            let rest = &self.bytes[self.pos..];
            let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
            self.pos += (end + 1).min(rest.len());
            let text = String::from_utf8_lossy(&rest[..end]).trim().to_string();
            if !text.is_empty() {
                return Some(text);
            }
        }
    }

    /// Skips `count` values of type `ty` (named `what` in errors), checking
    /// that they are there (and, in ASCII, numbers).
    fn values(&mut self, count: usize, ty: &str, what: &str) -> std::result::Result<(), String> {
        let Some(size) = legacy_type_size(ty) else {
            return Err(format!("{what}: unknown data type `{ty}`"));
        };
        if self.binary {
            let need = count.saturating_mul(size);
            let left = self.bytes.len() - self.pos;
            if need > left {
                return Err(format!(
                    "{what}: its header promises {count} values ({need} bytes), but the file has only {left} \
                     bytes left: the file is cut short or the count is wrong"
                ));
            }
            self.pos += need;
            return Ok(());
        }
        for got in 0..count {
            let rest = &self.bytes[self.pos..];
            let Some(start) = rest.iter().position(|b| !b.is_ascii_whitespace()) else {
                return Err(format!(
                    "{what}: the file ends after {got} of the {count} values its header promises \
                     (cut short, or the count is wrong)"
                ));
            };
            let len = rest[start..]
                .iter()
                .position(|b| b.is_ascii_whitespace())
                .unwrap_or(rest.len() - start);
            let token = String::from_utf8_lossy(&rest[start..start + len]);
            if token.parse::<f64>().is_err() {
                return Err(format!(
                    "{what}: value {} of the {count} its header promises is `{token}`, not a number \
                     (the count is wrong, or the file is damaged)",
                    got + 1
                ));
            }
            self.pos += start + len;
        }
        Ok(())
    }
}

/// Walks the sections of a legacy UNSTRUCTURED_GRID file with the counts its
/// headers state (POINTS, CELLS, CELL_TYPES, CELL_DATA/POINT_DATA with FIELD,
/// SCALARS, VECTORS, NORMALS, TENSORS arrays) and checks that the data is
/// there and that the counts agree. vtkio panics or allocates without bound on
/// some such lies, and says only "Parse error" on a cut file. Sections this
/// walk does not know end it; vtkio then reads them as usual.
fn check_legacy(bytes: &[u8]) -> std::result::Result<(), String> {
    let mut c = LegacyCursor {
        bytes,
        pos: 0,
        binary: false,
    };
    let first = c.line().unwrap_or_default();
    if !first.starts_with("# vtk DataFile") {
        return Err(
            "not a legacy VTK file: its first line is not `# vtk DataFile Version ...`".into(),
        );
    }
    // The title is one line, possibly empty.
    let rest = &bytes[c.pos..];
    c.pos += rest
        .iter()
        .position(|&b| b == b'\n')
        .map_or(rest.len(), |p| p + 1);
    match c.line().as_deref().map(str::to_ascii_uppercase).as_deref() {
        Some("ASCII") => {}
        Some("BINARY") => c.binary = true,
        other => {
            return Err(format!(
                "line 3 is {:?}, expected ASCII or BINARY",
                other.unwrap_or("(end of file)")
            ))
        }
    }
    let dataset = c.line().unwrap_or_default();
    if !dataset.to_ascii_uppercase().contains("UNSTRUCTURED_GRID") {
        // Another kind of dataset: vtkio reads it and the caller refuses it by kind.
        return Ok(());
    }
    let count = |tok: Option<&str>, what: &str| -> std::result::Result<usize, String> {
        tok.and_then(|t| t.parse::<usize>().ok())
            .ok_or_else(|| format!("{what}: expected a whole-number count in its header"))
    };
    let (mut points, mut cells, mut types) = (None, None, None);
    // The number of tuples of the attribute section we are in.
    let mut tuples = 0usize;
    let mut last = String::from("the DATASET line");
    while let Some(header) = c.line() {
        let t: Vec<&str> = header.split_whitespace().collect();
        let key = t[0].to_ascii_uppercase();
        match key.as_str() {
            "POINTS" => {
                let n = count(t.get(1).copied(), "POINTS")?;
                c.values(n.saturating_mul(3), t.get(2).copied().unwrap_or(""), "POINTS")?;
                points = Some(n);
            }
            "CELLS" => {
                let n = count(t.get(1).copied(), "CELLS")?;
                let size = count(t.get(2).copied(), "CELLS")?;
                let save = c.pos;
                if c.line().is_some_and(|l| l.to_ascii_uppercase().starts_with("OFFSETS")) {
                    // The VTK 5 layout: vtkio checks it.
                    return Ok(());
                }
                c.pos = save;
                if size < n {
                    return Err(format!(
                        "CELLS {n} {size}: {size} numbers cannot hold {n} cells (each needs its point count)"
                    ));
                }
                c.values(size, "int", &format!("CELLS {n} {size}"))?;
                cells = Some(n);
            }
            "CELL_TYPES" => {
                let n = count(t.get(1).copied(), "CELL_TYPES")?;
                if let Some(cn) = cells.filter(|&cn| cn != n) {
                    return Err(format!("CELL_TYPES {n} does not match the {cn} cells of CELLS"));
                }
                c.values(n, "int", "CELL_TYPES")?;
                types = Some(n);
            }
            "CELL_DATA" | "POINT_DATA" => {
                let n = count(t.get(1).copied(), &key)?;
                let (of, expected) = if key == "CELL_DATA" {
                    ("cells", cells)
                } else {
                    ("points", points)
                };
                if let Some(e) = expected.filter(|&e| e != n) {
                    return Err(format!("{key} {n} does not match the {e} {of} of the grid"));
                }
                tuples = n;
            }
            "FIELD" => {
                let arrays = count(t.get(2).copied(), "FIELD")?;
                for _ in 0..arrays {
                    let Some(a) = c.line() else {
                        return Err(format!(
                            "{header}: the file ends before all its {arrays} arrays (cut short?)"
                        ));
                    };
                    let f: Vec<&str> = a.split_whitespace().collect();
                    let what = format!("array {}", f[0]);
                    let ncomp = count(f.get(1).copied(), &what)?;
                    let ntup = count(f.get(2).copied(), &what)?;
                    if ntup != tuples {
                        return Err(format!(
                            "{what}: {ntup} tuples, but its section holds {tuples}"
                        ));
                    }
                    c.values(ncomp.saturating_mul(ntup), f.get(3).copied().unwrap_or(""), &what)?;
                }
            }
            "SCALARS" => {
                let ncomp = match t.get(3) {
                    Some(n) => count(Some(n), "SCALARS")?,
                    None => 1,
                };
                let save = c.pos;
                if !c.line().is_some_and(|l| l.to_ascii_uppercase().starts_with("LOOKUP_TABLE")) {
                    c.pos = save;
                }
                c.values(tuples.saturating_mul(ncomp), t.get(2).copied().unwrap_or(""), &header)?;
            }
            "VECTORS" | "NORMALS" => {
                c.values(tuples.saturating_mul(3), t.get(2).copied().unwrap_or(""), &header)?
            }
            "TENSORS" => {
                c.values(tuples.saturating_mul(9), t.get(2).copied().unwrap_or(""), &header)?
            }
            k if k.starts_with(|ch: char| ch.is_ascii_alphabetic()) => return Ok(()),
            _ => {
                return Err(format!(
                    "after {last}: found data where a section header was expected: a count in a header \
                     is smaller than the data"
                ))
            }
        }
        last = header;
    }
    for (name, seen) in [("POINTS", points), ("CELLS", cells), ("CELL_TYPES", types)] {
        if seen.is_none() {
            return Err(format!(
                "the file ends before its {name} section (cut short?)"
            ));
        }
    }
    Ok(())
}

/// foamToVTK's legacy files put a dataset-level `FIELD FieldData 1` block
/// (holding `TimeValue`) between `DATASET UNSTRUCTURED_GRID` and `POINTS`.
/// vtkio (0.6 and 0.7) cannot parse a FIELD block in that place, so it is cut
/// out here before parsing; its TimeValue (ascii text, or a big-endian binary
/// float/double) is returned. Files without such a block pass unchanged.
fn strip_legacy_field_data(bytes: &[u8]) -> (Vec<u8>, Option<f64>) {
    let find = |hay: &[u8], needle: &[u8], from: usize| -> Option<usize> {
        hay.get(from..)?
            .windows(needle.len())
            .position(|w| w == needle)
            .map(|p| p + from)
    };
    let Some(points) = find(bytes, b"\nPOINTS ", 0) else {
        return (bytes.to_vec(), None);
    };
    let Some(field) = find(&bytes[..points], b"\nFIELD ", 0) else {
        return (bytes.to_vec(), None);
    };
    let binary = find(&bytes[..field], b"\nBINARY", 0).is_some();
    let mut time = None;
    if let Some(tv) = find(&bytes[..points], b"TimeValue ", field) {
        if let Some(eol) = find(&bytes[..points], b"\n", tv) {
            let header = String::from_utf8_lossy(&bytes[tv..eol]);
            let kind = header.split_whitespace().nth(3).unwrap_or("");
            let data = &bytes[eol + 1..points];
            time = if binary {
                match kind {
                    "float" if data.len() >= 4 => {
                        Some(f32::from_be_bytes(data[..4].try_into().unwrap()) as f64)
                    }
                    "double" if data.len() >= 8 => {
                        Some(f64::from_be_bytes(data[..8].try_into().unwrap()))
                    }
                    _ => None,
                }
            } else {
                String::from_utf8_lossy(data)
                    .split_whitespace()
                    .next()
                    .and_then(|s| s.parse().ok())
            };
        }
    }
    let mut out = Vec::with_capacity(bytes.len());
    out.extend_from_slice(&bytes[..field]);
    out.extend_from_slice(&bytes[points..]);
    (out, time)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_attributes_with_either_quote() {
        let tag = " name='internal' file=\"case_12/internal.vtu\" ";
        assert_eq!(xml_attr(tag, "name").as_deref(), Some("internal"));
        assert_eq!(
            xml_attr(tag, "file").as_deref(),
            Some("case_12/internal.vtu")
        );
        assert_eq!(xml_attr(tag, "filex"), None);
        // an attribute name that ends another one is not matched
        assert_eq!(xml_attr(" basename='a'", "name"), None);
    }

    #[test]
    fn time_from_header_comment_or_field_data() {
        let a = "<?xml version='1.0'?>\n<!-- case='c' time='357' index='357' -->\n<VTKFile type='UnstructuredGrid'>";
        assert_eq!(time_value(a), Some(357.0));
        let b = "<VTKFile><FieldData><DataArray type='Float32' Name='TimeValue' NumberOfTuples='1' format='ascii'>\n244\n</DataArray>";
        assert_eq!(time_value(b), Some(244.0));
        let c = "<VTKFile><FieldData><DataArray type='Float32' Name='TimeValue' format='binary'>BAAAAAAAAAAAAHRD</DataArray>";
        assert_eq!(time_value(c), None);
    }

    #[test]
    fn legacy_field_block_is_cut_before_points() {
        let ascii = b"# vtk DataFile Version 2.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nFIELD FieldData 1\nTimeValue 1 1 float\n357\n\nPOINTS 1 float\n0 0 0\n";
        let (out, t) = strip_legacy_field_data(ascii);
        assert_eq!(t, Some(357.0));
        assert_eq!(
            out,
            b"# vtk DataFile Version 2.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 1 float\n0 0 0\n".to_vec()
        );
        let mut binary = b"# vtk DataFile Version 2.0\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\nFIELD FieldData 1\nTimeValue 1 1 float\n".to_vec();
        binary.extend_from_slice(&244.0f32.to_be_bytes());
        binary.extend_from_slice(b"\n\nPOINTS 1 float\n");
        assert_eq!(strip_legacy_field_data(&binary).1, Some(244.0));
        let plain = b"# vtk DataFile Version 2.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 1 float\n0 0 0\n";
        assert_eq!(strip_legacy_field_data(plain), (plain.to_vec(), None));
    }

    /// The vertex fallback reproduces exact volumes and centroids of simple cells.
    #[test]
    fn geometric_fallback_on_unit_hex_and_wedge() {
        let points = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 2.0],
            [1.0, 0.0, 2.0],
            [1.0, 1.0, 2.0],
            [0.0, 1.0, 2.0],
        ];
        let grid = Grid {
            points,
            num_cells: 2,
            cells: vec![
                (CellType::Hexahedron, (0..8).collect()),
                // triangular prism: triangle (0,1,3) extruded to (4,5,7)
                (CellType::Wedge, vec![0, 1, 3, 4, 5, 7]),
            ],
            cell_data: HashMap::new(),
            time: None,
        };
        let (c, v) = grid
            .geometric_centres_and_volumes(Path::new("x.vtu"))
            .unwrap();
        assert!((v[0] - 2.0).abs() < 1e-12, "{v:?}");
        assert!((v[1] - 1.0).abs() < 1e-12, "{v:?}");
        for (got, want) in c[0].iter().zip([0.5, 0.5, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{c:?}");
        }
        for (got, want) in c[1].iter().zip([1.0 / 3.0, 1.0 / 3.0, 1.0]) {
            assert!((got - want).abs() < 1e-12, "{c:?}");
        }
    }

    #[test]
    fn out_of_range_sample_is_refused_before_reading() {
        for r in [-0.1, 1.5, f64::NAN] {
            let e = read_turbulence(
                Path::new("nowhere.vtm"),
                &SampleSpec::Radial { r_over_r: r },
            )
            .unwrap_err();
            assert!(matches!(e, OpenFoamError::SampleOutOfRange { .. }), "{e}");
            assert!(e.to_string().contains("nowhere.vtm"), "{e}");
        }
    }
}
