//! `langevin`: every particle sees its own fluid velocity, an independent
//! Ornstein-Uhlenbeck process u_s(n+1) = R u_s(n) + u' sqrt(1 - R^2) xi,
//! R = exp(-dt/T_L) (docs/model.md section 4). Neighbours see unrelated fluid, so
//! pairs approach at about u' (kinetic theory).

use crate::fluid::{Drag, MergedParticle, ParticleView};
use crate::periodic::Vec3;
use crate::rng::{stream, Purpose, Streams};
use crate::storage::for_each_four;
use rand::Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use wide::f64x4;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Langevin {
    /// u', m/s.
    pub u_rms: f64,
    /// T_L, s.
    pub lagrangian_time: f64,
    pub dt: f64,
    pub seed: u64,
    pub drag: Drag,
}

fn normal3(rng: &mut impl Rng) -> Vec3 {
    Vec3::new(
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
        rng.sample(StandardNormal),
    )
}

impl Langevin {
    /// u_s from its stationary law, and v(0) = u_s (docs/model.md section 3).
    pub fn initial(&self, p: ParticleView, vel: &mut [Vec3], us: &mut [Vec3]) {
        let (seed, u_rms) = (self.seed, self.u_rms);
        us.par_iter_mut()
            .zip(vel.par_iter_mut())
            .zip(p.id.par_iter())
            .for_each(|((us, vel), &id)| {
                let mut rng = stream(seed, Purpose::InitialVelocity, id as u64, 0);
                *us = normal3(&mut rng) * u_rms;
                *vel = *us;
            });
    }

    /// One OU step of each particle's u_s, and its relaxation time at the
    /// slip |u_s - v|.
    pub fn seen(&self, step: u64, p: ParticleView, vel: &[Vec3], us: &mut [Vec3], tau: &mut [f64]) {
        // The memory factor and the noise amplitude are the same for every particle.
        let r = (-self.dt / self.lagrangian_time).exp();
        let noise = self.u_rms * (1.0 - r * r).sqrt();
        let drag = self.drag;
        let streams = Streams::new(self.seed, Purpose::FluidVelocity, step);
        // In chunks that stay in L1, the draws first and then the relaxation
        // times (the slip parked in `tau`), four particles at a time; the
        // normals of (seed, step, id) in four-lane batches (rng::Streams::normals3).
        const CHUNK: usize = 512;
        us.par_chunks_mut(CHUNK)
            .zip(tau.par_chunks_mut(CHUNK))
            .zip(
                vel.par_chunks(CHUNK)
                    .zip(p.id.par_chunks(CHUNK))
                    .zip(p.diameter.par_chunks(CHUNK)),
            )
            .for_each(|((us, tau), ((vel, id), d))| {
                for_each_four(us.len(), |first, count, at| {
                    let [x, y, z] = streams
                        .normals3(at.map(|j| id[j] as u64))
                        .map(|l| l.to_array());
                    for (j, k) in (first..first + count).enumerate() {
                        us[k] = us[k] * r + Vec3::new(x[j], y[j], z[j]) * noise;
                        tau[k] = (us[k] - vel[k]).norm();
                    }
                });
                for_each_four(tau.len(), |first, count, at| {
                    let slip = f64x4::from(at.map(|j| tau[j]));
                    let t = drag.taus(f64x4::from(at.map(|j| d[j])), slip).to_array();
                    tau[first..first + count].copy_from_slice(&t[..count]);
                });
            });
    }

    /// The survivor keeps its own u_s: it is a sample of the stationary law,
    /// of variance u'^2, where the mass-weighted mean of independent parts
    /// would have about u'^2/k for k parts and take T_L to recover (the parts
    /// in contact see the same fluid).
    pub fn merged(&self, m: &MergedParticle) -> (Vec3, f64) {
        let us = m.survivor_seen;
        (us, self.drag.tau(m.diameter_m, (us - m.velocity).norm()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::gas::{Gas, P_ATM_PA};

    #[test]
    fn merged_particle_keeps_the_survivors_fluid_velocity() {
        let drag = Drag {
            gas: Gas::air(293.15, P_ATM_PA),
            density_kg_m3: 2250.0,
        };
        let l = Langevin {
            u_rms: 0.1,
            lagrangian_time: 0.13,
            dt: 5e-6,
            seed: 1,
            drag,
        };
        let m = MergedParticle {
            position: Vec3::zeros(),
            velocity: Vec3::new(0.01, 0.0, 0.0),
            diameter_m: 6.3e-6,
            survivor_seen: Vec3::new(0.1, -0.05, 0.02),
        };
        let (us, tau) = l.merged(&m);
        assert_eq!(us, m.survivor_seen);
        assert_eq!(tau, drag.tau(6.3e-6, (us - m.velocity).norm()));
    }
}
