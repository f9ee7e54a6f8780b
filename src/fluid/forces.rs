//! What moves a particle beside the fluid velocity it sees: gravity and
//! thermal (Brownian) forcing (docs/model.md section 10). Both enter the
//! exact drag response of a step. With a body force g,
//! dv/dt = (u_s - v)/tau + g is the drag response toward u_s + tau g, so
//! gravity shifts what a particle relaxes toward by its settling velocity
//! (tau carries the slip correction and the Schiller-Naumann factor of the
//! slip). The thermal force is white noise of the fluctuation-dissipation
//! amplitude of the particle's own drag; over a step its velocity V and
//! displacement X have an exact joint normal law, which the step carries
//! as a kick of the start velocity and a constant drift added to what the
//! particle relaxes toward (`brownian::kick_and_drift`): the path stays the
//! drag curve that contact detection follows, and it ends where the exact
//! law says.

use crate::periodic::Vec3;
use crate::physics::brownian::{kick_and_drift, thermal_velocity_variance, ThermalStep};
use crate::rng::{stream, Purpose, Streams};
use rand::Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Thermal forcing at the gas temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thermal {
    pub temperature_k: f64,
    /// Particle material density, kg/m^3 (the mass k T / m is per).
    pub density_kg_m3: f64,
    pub seed: u64,
}

impl Thermal {
    /// k T / m of a particle of diameter `d` (m), m^2/s^2.
    pub fn velocity_variance(&self, d: f64) -> f64 {
        thermal_velocity_variance(
            self.density_kg_m3 * PI / 6.0 * d * d * d,
            self.temperature_k,
        )
    }

    /// The kick and drift of a span `span` (s) for relaxation time `tau` (s).
    fn draw(&self, d: f64, tau: f64, span: f64, rng: &mut impl Rng) -> (Vec3, Vec3) {
        let law = ThermalStep::new(self.velocity_variance(d), tau, span);
        let (mut kick, mut drift) = (Vec3::zeros(), Vec3::zeros());
        for c in 0..3 {
            let (v, x) = law.draw(rng.sample(StandardNormal), rng.sample(StandardNormal));
            (kick[c], drift[c]) = kick_and_drift(v, x, tau, span);
        }
        (kick, drift)
    }
}

/// The forces of a run beside the fluid's drag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces {
    /// Gravitational acceleration in the box, m/s^2 (zero: off).
    pub gravity: Vec3,
    pub thermal: Option<Thermal>,
}

impl Forces {
    pub fn none() -> Forces {
        Forces {
            gravity: Vec3::zeros(),
            thermal: None,
        }
    }

    /// Whether anything beside the fluid moves the particles.
    pub fn active(&self) -> bool {
        self.gravity != Vec3::zeros() || self.thermal.is_some()
    }

    /// At t = 0 each particle moves at its settling velocity relative to the
    /// velocity the motion model gave it, plus a thermal velocity from the
    /// equilibrium law (per component N(0, k T / m)). `tau`: each particle's
    /// relaxation time at the settling slip, s.
    pub fn initial(&self, id: &[u32], diameter: &[f64], tau: &[f64], vel: &mut [Vec3]) {
        let (g, thermal) = (self.gravity, self.thermal);
        vel.par_iter_mut()
            .zip(id.par_iter().zip(diameter.par_iter().zip(tau.par_iter())))
            .for_each(|(v, (&id, (&d, &tau)))| {
                *v += g * tau;
                if let Some(th) = thermal {
                    let mut rng = stream(th.seed, Purpose::Brownian, id as u64, u64::MAX);
                    let xi = Vec3::new(
                        rng.sample(StandardNormal),
                        rng.sample(StandardNormal),
                        rng.sample(StandardNormal),
                    );
                    *v += xi * th.velocity_variance(d).sqrt();
                }
            });
    }

    /// For step `step` of length `dt` (s): what each particle relaxes toward
    /// over the step, from its fluid velocity seen `us` and relaxation time
    /// `tau`, into `target`; the thermal kick is added to its start velocity
    /// `vel`. Each particle draws from its own stream (id, step).
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &self,
        step: u64,
        dt: f64,
        id: &[u32],
        diameter: &[f64],
        tau: &[f64],
        us: &[Vec3],
        vel: &mut [Vec3],
        target: &mut Vec<Vec3>,
    ) {
        target.resize(us.len(), Vec3::zeros());
        let g = self.gravity;
        match self.thermal {
            None => target
                .par_iter_mut()
                .zip(us.par_iter().zip(tau.par_iter()))
                .for_each(|(t, (&u, &tau))| *t = u + g * tau),
            Some(th) => {
                let streams = Streams::new(th.seed, Purpose::Brownian, step);
                target
                    .par_iter_mut()
                    .zip(vel.par_iter_mut())
                    .zip(us.par_iter().zip(tau.par_iter()))
                    .zip(id.par_iter().zip(diameter.par_iter()))
                    .for_each(|(((t, v), (&u, &tau)), (&id, &d))| {
                        let (kick, drift) = th.draw(d, tau, dt, &mut streams.get(id as u64));
                        *v += kick;
                        *t = u + g * tau + drift;
                    });
            }
        }
    }

    /// A particle merged at `t` s into a step of length `dt`: what it relaxes
    /// toward for the rest of the step (from its fluid velocity seen `us` and
    /// relaxation time `tau`), with its thermal kick added to `vel`; the
    /// thermal part is drawn for the rest of the step from a stream of its
    /// own (id, step, t).
    #[allow(clippy::too_many_arguments)]
    pub fn merged(
        &self,
        step: u64,
        t: f64,
        dt: f64,
        id: u32,
        d: f64,
        tau: f64,
        us: Vec3,
        vel: &mut Vec3,
    ) -> Vec3 {
        let mut target = us + self.gravity * tau;
        if let Some(th) = self.thermal {
            let span = dt - t;
            if span > 0.0 {
                let mut rng = stream(
                    th.seed,
                    Purpose::BrownianAfterMerge,
                    id as u64,
                    step ^ t.to_bits(),
                );
                let (kick, drift) = th.draw(d, tau, span, &mut rng);
                *vel += kick;
                target += drift;
            }
        }
        target
    }
}
