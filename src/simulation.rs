//! The time loop of one run. A step is a fixed sequence of named stages that
//! reads like the physics (docs/model.md sections 4-6):
//! fluid velocity seen -> paths -> cells -> candidate pairs -> collision
//! outcomes in time order -> merges -> end positions -> compaction.
//! Each stage's scratch lives in a struct of its own (the pair search, the
//! contact queue, the stochastic cells); the outcome of a contact is applied
//! to the state in `outcomes.rs`.

use crate::cell_order::Sort;
use crate::collision::cells::{CellGrid, CellIndex};
use crate::collision::contact_queue::ContactQueue;
use crate::collision::detection::{disc_normal, stochastic_probability};
use crate::collision::encounters::Encounters;
use crate::collision::pair_search::{Motion, PairSearch, SharedFlow};
use crate::collision::stochastic_cells::StochasticCells;
use crate::fluid::forces::Forces;
use crate::fluid::path::Path;
use crate::fluid::{FluidModel, ParticleView};
use crate::particles::{Particles, PermuteScratch};
use crate::periodic::Vec3;
use crate::physics::drag::relaxation_time;
use crate::storage::{for_each_four, PASS_CHUNK};
use rand::Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

pub use crate::events::{CollisionEvent, Counts, Outcome};
pub use crate::settings::{sommerfeld_correlation, DetectionMode, PartnerVelocity, Settings};

/// Wall time spent in each stage of the step so far, s (as rapier's
/// counters). Describes the machine, not the result.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    pub paths: f64,
    pub cells: f64,
    pub pairs: f64,
    pub contacts: f64,
    pub end_positions: f64,
    pub compact: f64,
}

/// A stage failed in a way the user must hear about.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationError(pub String);

impl std::fmt::Display for SimulationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SimulationError {}

/// Guard against inelastic collapse (endless contacts in one step).
const MAX_EVENTS_PER_PARTICLE_STEP: usize = 50;

/// What carries over between steps (see `Simulation::state`).
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct SimState {
    pub particles: Particles,
    pub step: u64,
    pub time: f64,
    pub counts: Counts,
    pub events: Vec<CollisionEvent>,
    pub p12_max: f64,
    /// The running sum of diameters (eq. (2)'s domain mean), kept to the bit.
    pub sum_d: f64,
    /// Pairs in an encounter, by particle id.
    pub encounters: Vec<(u32, u32)>,
    pub fluid: Vec<f64>,
    /// Cells per edge of the grid storage is sorted by (0: none), so that a
    /// continued run keeps the grid the uninterrupted one would have kept.
    #[serde(default)]
    pub grid_cells_per_edge: usize,
}

pub struct Simulation {
    pub settings: Settings,
    pub particles: Particles,
    pub step: u64,
    pub time: f64,
    pub counts: Counts,
    /// Every collision so far, in the order processed.
    pub events: Vec<CollisionEvent>,
    /// Largest P_12 seen in `stochastic` mode.
    pub p12_max: f64,
    pub stage_times: StageTimes,
    /// The motion model's own state (e.g. the box acceleration), as the run goes.
    pub(crate) fluid: FluidModel,
    // The state of the current step.
    /// Each particle's relaxation time over the step, s.
    pub(crate) tau: Vec<f64>,
    /// With forces beside the fluid: what each particle relaxes toward over
    /// the step (its fluid velocity seen, its settling velocity and its
    /// thermal drift), m/s; empty without (then it is the fluid velocity seen).
    pub(crate) target: Vec<Vec3>,
    /// Each particle's path over the rest of the step.
    pub(crate) paths: Vec<Path>,
    /// False once a particle has been absorbed in this step.
    pub(crate) alive: Vec<bool>,
    /// Sum of alive diameters (for eq. (2)'s domain-mean d_p) and alive count.
    pub(crate) sum_d: f64,
    pub(crate) n_alive: usize,
    /// The cell list of this step, shared by detection and the storage sort.
    /// Between steps storage is in its order and it holds the current
    /// positions; it has no cells (0 an edge) before the first sort.
    pub(crate) grid: CellGrid,
    // Each stage's own scratch, reused every step.
    pub(crate) search: PairSearch,
    pub(crate) queue: ContactQueue,
    /// Pairs that touched and have not separated since (trajectory modes).
    pub(crate) encounters: Encounters,
    stochastic: StochasticCells,
    pub(crate) sort_scratch: PermuteScratch,
}

impl Simulation {
    /// Sets initial velocities as the motion model says (docs/model.md
    /// section 3, docs/correlated.md section 5).
    pub fn new(settings: Settings, mut particles: Particles) -> Simulation {
        let fluid = settings.motion.clone();
        let p = &mut particles;
        let view = ParticleView {
            id: &p.id,
            pos: &p.pos,
            diameter: &p.diameter,
        };
        fluid.initial(view, &mut p.vel, &mut p.us);
        let forces = settings.forces;
        if forces.active() {
            // The relaxation time at the settling slip: one fixed-point pass from zero slip.
            let (gas, rho, g) = (
                settings.gas,
                settings.material.density_kg_m3,
                forces.gravity.norm(),
            );
            let tau: Vec<f64> = p
                .diameter
                .iter()
                .map(|&d| relaxation_time(d, rho, relaxation_time(d, rho, 0.0, &gas) * g, &gas))
                .collect();
            forces.initial(&p.id, &p.diameter, &tau, &mut p.vel);
        }
        let sum_d = particles.diameter.iter().sum();
        Simulation::assemble(settings, fluid, particles, sum_d)
    }

    fn assemble(
        settings: Settings,
        fluid: FluidModel,
        particles: Particles,
        sum_d: f64,
    ) -> Simulation {
        let n = particles.len();
        Simulation {
            sum_d,
            n_alive: n,
            settings,
            particles,
            step: 0,
            time: 0.0,
            counts: Counts::default(),
            events: Vec::new(),
            p12_max: 0.0,
            stage_times: StageTimes::default(),
            fluid,
            tau: Vec::with_capacity(n),
            target: Vec::new(),
            paths: Vec::with_capacity(n),
            alive: Vec::with_capacity(n),
            grid: CellGrid::default(),
            search: PairSearch::default(),
            queue: ContactQueue::default(),
            encounters: Encounters::default(),
            stochastic: StochasticCells::default(),
            sort_scratch: PermuteScratch::default(),
        }
    }

    /// Everything that carries from one step to the next, for a checkpoint.
    pub fn state(&self) -> SimState {
        SimState {
            particles: self.particles.clone(),
            step: self.step,
            time: self.time,
            counts: self.counts,
            events: self.events.clone(),
            p12_max: self.p12_max,
            sum_d: self.sum_d,
            encounters: self.encounters.id_pairs(&self.particles.id),
            fluid: self.fluid.state(),
            grid_cells_per_edge: self.grid.cells_per_edge(),
        }
    }

    /// A simulation continuing from `state` exactly as the one that took it
    /// would have (storage is in the order of the grid it names, so rebuilding
    /// that grid gives the grid that would have been reused).
    pub fn restore(settings: Settings, state: SimState) -> Result<Simulation, SimulationError> {
        let mut fluid = settings.motion.clone();
        fluid.restore(&state.fluid).map_err(SimulationError)?;
        let mut sim = Simulation::assemble(settings, fluid, state.particles, state.sum_d);
        sim.step = state.step;
        sim.time = state.time;
        sim.counts = state.counts;
        sim.events = state.events;
        sim.p12_max = state.p12_max;
        sim.encounters = Encounters::from_id_pairs(&state.encounters, &sim.particles.id);
        if state.grid_cells_per_edge > 0 {
            sim.sort_storage(state.grid_cells_per_edge, Sort::Particles);
        }
        Ok(sim)
    }

    /// Frees the scratch of the step (the next step would grow it again).
    pub fn release_scratch(&mut self) {
        self.tau = Vec::new();
        self.target = Vec::new();
        self.paths = Vec::new();
        self.alive = Vec::new();
        self.grid = CellGrid::default();
        self.search = PairSearch::default();
        self.queue = ContactQueue::default();
        self.stochastic = StochasticCells::default();
        self.sort_scratch = PermuteScratch::default();
    }

    /// Mean diameter of all particles at this moment, m.
    pub fn mean_diameter(&self) -> f64 {
        self.sum_d / self.n_alive as f64
    }

    /// Advances one time step.
    pub fn advance(&mut self) -> Result<(), SimulationError> {
        let mut clock = Instant::now();
        let mut lap = |slot: &mut f64| {
            let now = Instant::now();
            *slot += (now - clock).as_secs_f64();
            clock = now;
        };
        self.stage_paths();
        lap(&mut self.stage_times.paths);
        match self.settings.detection {
            DetectionMode::Trajectory | DetectionMode::Paper => {
                self.stage_cells_for_trajectories()?;
                lap(&mut self.stage_times.cells);
                self.stage_candidate_pairs();
                lap(&mut self.stage_times.pairs);
                self.stage_contacts_in_time_order()?;
                self.search.end_step();
                lap(&mut self.stage_times.contacts);
                // The end positions are those the re-sort will sort: their
                // pass writes the keys of its grid.
                let edge = self.settings.bx.edge;
                let n = self.grid.cells_per_edge();
                let next =
                    CellIndex::new(self.search.cells_for_next_step(n, self.n_alive, edge), edge);
                self.stage_end_positions(next);
                lap(&mut self.stage_times.end_positions);
                self.stage_compact(Some(next));
            }
            DetectionMode::Stochastic {
                cells_per_edge,
                partner,
            } => {
                // The collision cells are built on the end positions; the
                // re-sort that follows the merges reads the positions again.
                let cells = CellIndex::new(cells_per_edge, self.settings.bx.edge);
                self.stage_end_positions(cells);
                lap(&mut self.stage_times.end_positions);
                self.stage_stochastic_collisions(cells, partner);
                lap(&mut self.stage_times.contacts);
                self.stage_compact(None);
            }
        }
        lap(&mut self.stage_times.compact);
        self.step += 1;
        self.time = self.step as f64 * self.settings.dt;
        Ok(())
    }

    /// Fluid velocity seen for this step and each particle's path over it.
    fn stage_paths(&mut self) {
        let dt = self.settings.dt;
        let p = &mut self.particles;
        let n = p.len();
        let view = ParticleView {
            id: &p.id,
            pos: &p.pos,
            diameter: &p.diameter,
        };
        self.fluid.seen(
            self.step,
            self.time,
            view,
            &mut p.vel,
            &mut p.us,
            &mut self.tau,
        );
        let forces = self.settings.forces;
        if forces.active() {
            forces.step(
                self.step,
                dt,
                &p.id,
                &p.diameter,
                &self.tau,
                &p.us,
                &mut p.vel,
                &mut self.target,
            );
        }
        let us = toward(&forces, &self.target, &p.us);
        let extents = self.search.extents_mut();
        extents.resize(n, 0.0);
        // Every slot is written below.
        self.paths.resize(n, Path::default());
        self.paths
            .par_chunks_mut(PASS_CHUNK)
            .zip(extents.par_chunks_mut(PASS_CHUNK))
            .zip(
                p.vel
                    .par_chunks(PASS_CHUNK)
                    .zip(us.par_chunks(PASS_CHUNK))
                    .zip(self.tau.par_chunks(PASS_CHUNK)),
            )
            .for_each(|((paths, extents), ((v, us), tau))| {
                for_each_four(paths.len(), |first, count, at| {
                    let q = Path::start_lanes(
                        &at.map(|j| v[j]),
                        &at.map(|j| us[j]),
                        &at.map(|j| tau[j]),
                        dt,
                    );
                    for j in 0..count {
                        paths[first + j] = q[j];
                        extents[first + j] = q[j].disp.norm();
                    }
                });
            });
        self.alive.clear();
        self.alive.resize(n, true);
        self.queue.reset(n);
    }

    /// The cell list for trajectory detection, sized by the pair search:
    /// by the extents relative to the flow's motion where they need smaller
    /// cells than the absolute ones (a smooth flow carries neighbours
    /// together), else by the absolute ones.
    fn stage_cells_for_trajectories(&mut self) -> Result<(), SimulationError> {
        let dt = self.settings.dt;
        let current = self.grid.cells_per_edge();
        // The step's paths wrote absolute extents.
        let absolute = self.search.needed_reach(&self.particles.diameter);
        // Only where neighbours move alike can relative extents be smaller:
        // under independent velocities the pass would be wasted (it was a
        // quarter of a langevin step).
        if let Some((gradient_bound, frame_acceleration)) =
            self.fluid.shared_flow().filter(|_| current > 0)
        {
            let flow = SharedFlow {
                gradient_bound,
                seen: &self.particles.us,
                tau: &self.tau,
                frame_acceleration,
            };
            let diameter = &self.particles.diameter;
            if self
                .search
                .relative_extents(&self.paths, diameter, &flow, dt)
                && self.search.needed_reach(diameter) >= absolute
            {
                self.search.absolute_extents(&self.paths);
            }
        }
        let n = self.cells_for_extents(current)?;
        // The grid sorted at the end of the last step holds these very positions,
        // in storage order; otherwise (the first step, a restart, a change of
        // cell size) storage is sorted into the order of a new grid here.
        if current != n {
            // The extents and references follow their particles.
            self.sort_storage(n, Sort::MidStep);
        }
        Ok(())
    }

    /// Cells per edge for the extents the pair search holds, keeping
    /// `current` where it fits.
    fn cells_for_extents(&mut self, current: usize) -> Result<usize, SimulationError> {
        let edge = self.settings.bx.edge;
        self.search
            .cells_per_edge(&self.particles.diameter, edge, current)
            .map_err(|e| {
                SimulationError(format!(
                    "step {}: particles move up to {:.3e} m in one step (run.dt_s = {:e} s), so pairs within \
                     {:.3e} m may touch; that is more than half the box edge {:e} m, where minimum-image \
                     distances stop being unique: shorten run.dt_s or enlarge domain.edge_m",
                    self.step, e.largest_extent, self.settings.dt, e.needed, edge
                ))
            })
    }

    /// Every pair that can touch within the step, queued in time order.
    fn stage_candidate_pairs(&mut self) {
        let p = &self.particles;
        let motion = Motion {
            vel: &p.vel,
            us: toward(&self.settings.forces, &self.target, &p.us),
            tau: &self.tau,
        };
        self.search.find(
            &p.pos,
            &p.diameter,
            &self.paths,
            motion,
            &self.grid,
            &self.settings.bx,
            self.settings.dt,
            &mut self.queue,
        );
    }

    /// Takes contacts earliest first, except pairs still in an encounter; a
    /// particle whose path changed is re-tested along its new path for the
    /// rest of the step.
    fn stage_contacts_in_time_order(&mut self) -> Result<(), SimulationError> {
        let limit = MAX_EVENTS_PER_PARTICLE_STEP * self.particles.len() + 1000;
        let mut processed = 0usize;
        while let Some(c) = self.queue.pop_valid(&self.alive) {
            let (i, j) = (c.i as usize, c.j as usize);
            if self.encounters.contains(i, j) {
                continue;
            }
            processed += 1;
            if processed > limit {
                return Err(SimulationError(format!(
                    "step {}: more than {limit} contacts in one step (inelastic collapse of a cluster); \
                     shorten run.dt_s or raise collision.restitution",
                    self.step
                )));
            }
            self.resolve_contact(i, j, c.t);
        }
        Ok(())
    }

    /// Tests particle `a`'s new path against every particle that can reach it
    /// before the end of the step.
    pub(crate) fn retest(&mut self, a: usize, t: f64) {
        let p = &self.particles;
        let motion = Motion {
            vel: &p.vel,
            us: toward(&self.settings.forces, &self.target, &p.us),
            tau: &self.tau,
        };
        self.search.retest(
            a,
            t,
            self.settings.dt,
            &p.pos,
            &p.diameter,
            &self.paths,
            motion,
            &self.alive,
            &self.grid,
            &self.settings.bx,
            &mut self.queue,
        );
    }

    /// Positions and velocities at the end of the step, and each position's
    /// cell in the grid of `index` (the grid's keys).
    fn stage_end_positions(&mut self, index: CellIndex) {
        let bx = self.settings.bx;
        let p = &mut self.particles;
        let keys = self.grid.keys_mut(p.len());
        let us = toward(&self.settings.forces, &self.target, &p.us);
        p.pos
            .par_chunks_mut(PASS_CHUNK)
            .zip(p.vel.par_chunks_mut(PASS_CHUNK))
            .zip(
                us.par_chunks(PASS_CHUNK)
                    .zip(self.paths.par_chunks(PASS_CHUNK)),
            )
            .zip(keys.par_chunks_mut(PASS_CHUNK))
            .for_each(|(((x, v), (us, q)), keys)| {
                for (((x, v), (&us, q)), key) in x.iter_mut().zip(v).zip(us.iter().zip(q)).zip(keys)
                {
                    *x = bx.wrap(*x + q.off0 + q.disp);
                    *v = q.end_velocity(*v, us);
                    *key = index.of(x);
                }
            });
    }

    /// Stochastic collisions with real partners in the same cell of volume
    /// V_cell (docs/model.md section 5); the relative velocity of the draw is
    /// the real one or Sommerfeld's (docs/correlated.md section 7).
    fn stage_stochastic_collisions(&mut self, cells: CellIndex, partner: PartnerVelocity) {
        let dt = self.settings.dt;
        // The end positions wrote the keys.
        self.grid.build_from_keys(None, cells);
        let v_cell = self.grid.cell_edge().powi(3);
        // Outcomes change the particles while the cells are visited: the cells'
        // own state is set aside meanwhile.
        let mut cells = std::mem::take(&mut self.stochastic);
        let grid = std::mem::take(&mut self.grid);
        cells.for_each_pair(&grid, self.settings.seed, self.step, |i, j, rng| {
            if !(self.alive[i] && self.alive[j]) {
                return;
            }
            let p = &self.particles;
            let g = p.vel[i] - p.vel[j];
            let g_draw = match partner {
                PartnerVelocity::Real => g,
                PartnerVelocity::Sommerfeld {
                    lagrangian_time_s,
                    partner_rms_m_s,
                } => {
                    let s = &self.settings;
                    let tau = relaxation_time(p.diameter[i], s.material.density_kg_m3, 0.0, &s.gas);
                    let r = sommerfeld_correlation(tau / lagrangian_time_s);
                    let xi = Vec3::new(
                        rng.sample(StandardNormal),
                        rng.sample(StandardNormal),
                        rng.sample(StandardNormal),
                    );
                    let v_partner = r * p.vel[i] + (1.0 - r * r).sqrt() * partner_rms_m_s * xi;
                    p.vel[i] - v_partner
                }
            };
            let p12 = stochastic_probability(p.diameter[i], p.diameter[j], &g_draw, dt, v_cell);
            self.p12_max = self.p12_max.max(p12);
            if p12 > 1.0 {
                self.counts.p12_above_one += 1;
            }
            // The contact itself is between the real particles.
            if rng.gen::<f64>() >= p12 || g.norm() == 0.0 {
                return;
            }
            let n = disc_normal(&g, rng);
            self.stochastic_outcome(i, j, n);
        });
        self.stochastic = cells;
        self.grid = grid;
    }

    /// Removes absorbed particles, deferred to one point in the step, and
    /// sorts storage into the cell order of the new positions on this step's
    /// grid, so that the next step's pair search reads each cell's particles
    /// contiguously in storage and reuses that grid if its cells are the same
    /// size. Particles rarely change cell in a step, so the sort moves data
    /// almost in order. The order depends on positions only, never on thread
    /// count. `keyed`: the grid whose keys the end positions wrote; None
    /// keeps the grid of the step (stochastic detection's collision cells)
    /// and computes the keys here, from positions merges may have moved.
    fn stage_compact(&mut self, keyed: Option<CellIndex>) {
        let sort = if self.n_alive < self.particles.len() {
            Sort::DroppingAbsorbed
        } else {
            Sort::Particles
        };
        match keyed {
            Some(index) => self.sort_storage_keyed(index, sort),
            None => self.sort_storage(self.grid.cells_per_edge(), sort),
        }
    }
}

/// What the particles relax toward over the step: with forces beside the
/// fluid their targets, else their fluid velocities seen.
pub(crate) fn toward<'a>(forces: &Forces, target: &'a [Vec3], us: &'a [Vec3]) -> &'a [Vec3] {
    if forces.active() {
        target
    } else {
        us
    }
}
