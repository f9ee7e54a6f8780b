//! `still`: gas at rest in the box. Particles feel its drag only (and the
//! forces of `forces`: settling, Brownian motion); it is the set-up of the
//! textbook settling and Brownian coagulation kernels (docs/model.md section 10).

use crate::fluid::{Drag, MergedParticle, ParticleView};
use crate::periodic::Vec3;
use rayon::prelude::*;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Still {
    pub drag: Drag,
}

impl Still {
    /// Particles start at rest with the gas (the forces add their part).
    pub fn initial(vel: &mut [Vec3], us: &mut [Vec3]) {
        vel.par_iter_mut().for_each(|v| *v = Vec3::zeros());
        us.par_iter_mut().for_each(|u| *u = Vec3::zeros());
    }

    /// No fluid motion; the relaxation time at the slip |v|.
    pub fn seen(&self, p: ParticleView, vel: &[Vec3], us: &mut [Vec3], tau: &mut [f64]) {
        let drag = self.drag;
        us.par_iter_mut()
            .zip(tau.par_iter_mut())
            .zip(vel.par_iter().zip(p.diameter.par_iter()))
            .for_each(|((u, t), (v, &d))| {
                *u = Vec3::zeros();
                *t = drag.tau(d, v.norm());
            });
    }

    pub fn merged(&self, m: &MergedParticle) -> (Vec3, f64) {
        (
            Vec3::zeros(),
            self.drag.tau(m.diameter_m, m.velocity.norm()),
        )
    }
}
