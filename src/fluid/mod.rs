//! The fluid velocity seen by each particle, as a family of models, one file
//! each (docs/model.md section 4, docs/correlated.md sections 3-5): `langevin`
//! (independent Ornstein-Uhlenbeck velocity per particle), `ballistic` (no
//! fluid: constant velocities), `correlated` (one gradient-matched field in
//! the box plus the box acceleration of `box_acceleration`), `still` (gas at
//! rest), `dns` (the Navier-Stokes equations solved in the box), the forces beside the fluid (`forces`: gravity, Brownian motion)
//! and the exact response of a particle over a step (`path`). May use
//! `physics` and the crate's foundations (`periodic`, `rng`).
//!
//! The step reaches every model through [`FluidModel`]: at t = 0 it asks for
//! initial velocities; each step it asks, for every particle, for the velocity
//! it relaxes toward over the step (the fluid velocity seen u_s) and its
//! relaxation time; after a merge it asks what the merged particle sees.

pub mod ballistic;
pub mod box_acceleration;
pub mod correlated;
pub mod dns;
pub mod forces;
pub mod langevin;
pub mod path;
pub mod still;

use crate::periodic::Vec3;
use crate::physics::drag::{relaxation_time, relaxation_times};
use crate::physics::gas::Gas;
use crate::storage::{for_each_four, PASS_CHUNK};
use rayon::prelude::*;
use wide::f64x4;

/// What a relaxation time needs: the gas and the particle material density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drag {
    pub gas: Gas,
    pub density_kg_m3: f64,
}

impl Drag {
    /// tau_p of a particle of diameter d (m) at slip speed |u_f - v| (m/s).
    pub fn tau(&self, diameter_m: f64, slip_m_s: f64) -> f64 {
        relaxation_time(diameter_m, self.density_kg_m3, slip_m_s, &self.gas)
    }

    /// tau_p of four particles, lane by lane as `tau`.
    #[inline]
    pub fn taus(&self, diameter_m: f64x4, slip_m_s: f64x4) -> f64x4 {
        relaxation_times(diameter_m, self.density_kg_m3, slip_m_s, &self.gas)
    }
}

/// The particles as a model reads them (storage order).
#[derive(Debug, Clone, Copy)]
pub struct ParticleView<'a> {
    pub id: &'a [u32],
    pub pos: &'a [Vec3],
    pub diameter: &'a [f64],
}

/// Each particle's fluid velocity seen and relaxation time from a field
/// model's `toward` (shared by the models with a field in the box,
/// `correlated` and `dns`), four particles at a time: `toward` takes their
/// positions, velocities and diameters and gives what they relax toward and
/// their relaxation times. A batch short of four repeats its last particle;
/// lanes are independent, so a particle's result never depends on its
/// batch. Tracers take the fluid velocity as their own.
pub(crate) fn seen_in_field(
    p: ParticleView,
    vel: &mut [Vec3],
    us: &mut [Vec3],
    tau: &mut [f64],
    tracer: bool,
    toward: impl Fn(&[Vec3; 4], &[Vec3; 4], &[f64; 4]) -> ([Vec3; 4], [f64; 4]) + Sync,
) {
    us.par_chunks_mut(PASS_CHUNK)
        .zip(tau.par_chunks_mut(PASS_CHUNK))
        .zip(vel.par_chunks_mut(PASS_CHUNK))
        .zip(
            p.pos
                .par_chunks(PASS_CHUNK)
                .zip(p.diameter.par_chunks(PASS_CHUNK)),
        )
        .for_each(|(((us, tau), v), (x, d))| {
            for_each_four(us.len(), |first, count, at| {
                let (u, t) = toward(&at.map(|j| x[j]), &at.map(|j| v[j]), &at.map(|j| d[j]));
                for j in 0..count {
                    if tracer {
                        v[first + j] = u[j];
                    }
                    us[first + j] = u[j];
                    tau[first + j] = t[j];
                }
            });
        });
}

/// A merged particle just after the merge.
#[derive(Debug, Clone, Copy)]
pub struct MergedParticle {
    /// Where it is (wrapped into the box), m.
    pub position: Vec3,
    /// Its velocity (momentum conserved), m/s.
    pub velocity: Vec3,
    pub diameter_m: f64,
    /// The survivor's fluid velocity seen before the merge, m/s.
    pub survivor_seen: Vec3,
}

/// The motion model of a run.
#[derive(Debug, Clone)]
pub enum FluidModel {
    Langevin(langevin::Langevin),
    Ballistic(ballistic::Ballistic),
    Correlated(Box<correlated::Correlated>),
    Still(still::Still),
    Dns(Box<dns::Dns>),
}

impl FluidModel {
    /// The model's own state that evolves over a run, for a checkpoint
    /// (langevin's lives in the particles' fluid velocities seen).
    pub fn state(&self) -> Vec<f64> {
        match self {
            FluidModel::Correlated(m) => m.state(),
            FluidModel::Dns(m) => m.state(),
            _ => Vec::new(),
        }
    }

    /// Restores a state taken by `state`.
    pub fn restore(&mut self, s: &[f64]) -> Result<(), String> {
        match self {
            FluidModel::Correlated(m) => m.restore(s),
            FluidModel::Dns(m) => m.restore(s),
            _ if s.is_empty() => Ok(()),
            _ => Err(format!(
                "expected no motion-model state, found {} values",
                s.len()
            )),
        }
    }

    /// Initial particle velocities `vel` and fluid velocities seen `us` (m/s).
    pub fn initial(&self, p: ParticleView, vel: &mut [Vec3], us: &mut [Vec3]) {
        match self {
            FluidModel::Langevin(m) => m.initial(p, vel, us),
            FluidModel::Ballistic(m) => m.initial(p, vel, us),
            FluidModel::Correlated(m) => m.initial(p, vel, us),
            FluidModel::Still(_) => still::Still::initial(vel, us),
            FluidModel::Dns(m) => m.initial(p, vel, us),
        }
    }

    /// For step `step` (starting at `time`, s): each particle's fluid velocity
    /// seen over the step into `us` and relaxation time into `tau` (s; infinite:
    /// no drag). A model may also set the particle's velocity at the start of
    /// the step (tracers follow the fluid).
    pub fn seen(
        &mut self,
        step: u64,
        time: f64,
        p: ParticleView,
        vel: &mut [Vec3],
        us: &mut [Vec3],
        tau: &mut Vec<f64>,
    ) {
        tau.resize(p.id.len(), 0.0);
        match self {
            FluidModel::Langevin(m) => m.seen(step, p, vel, us, tau),
            FluidModel::Ballistic(_) => ballistic::Ballistic::seen(us, tau),
            FluidModel::Correlated(m) => m.seen(step, time, p, vel, us, tau),
            FluidModel::Still(m) => m.seen(p, vel, us, tau),
            FluidModel::Dns(m) => m.seen(p, vel, us, tau),
        }
    }

    /// What a merged particle sees for the rest of the step: its fluid
    /// velocity seen (m/s) and relaxation time (s).
    pub fn merged(&self, m: &MergedParticle) -> (Vec3, f64) {
        match self {
            FluidModel::Langevin(l) => l.merged(m),
            FluidModel::Ballistic(_) => (Vec3::zeros(), f64::INFINITY),
            FluidModel::Correlated(c) => c.merged(m),
            FluidModel::Still(s) => s.merged(m),
            FluidModel::Dns(d) => d.merged(m),
        }
    }

    /// Where near neighbours move alike (one smooth field, or gas at rest
    /// with the same settling), the flow's gradient bound this step (1/s)
    /// and the frame acceleration in u_s = u - tau_p a (m/s^2), so that the
    /// pair search can measure extents from the flow's motion, smaller than
    /// the absolute ones. None under independent velocities (`langevin`,
    /// `ballistic`), and under `dns`, whose boxes hold particles far apart.
    pub fn shared_flow(&self) -> Option<(f64, Vec3)> {
        match self {
            FluidModel::Correlated(c) => Some(c.shared_flow()),
            FluidModel::Still(_) => Some((0.0, Vec3::zeros())),
            _ => None,
        }
    }

    /// Per-component std of independent particle velocities, m/s: what
    /// kinetic theory and the stochastic detection read (u' for the
    /// turbulence models).
    pub fn velocity_std(&self) -> f64 {
        match self {
            FluidModel::Langevin(m) => m.u_rms,
            FluidModel::Ballistic(m) => m.velocity_std,
            FluidModel::Correlated(m) => m.u_rms,
            FluidModel::Still(_) => 0.0,
            FluidModel::Dns(m) => m.u_rms,
        }
    }
}
