//! The exact particle response over a step (docs/model.md section 4) for a fluid
//! velocity seen that is constant over the step. Within a step a particle
//! moves along the straight segment between its end points.

use crate::periodic::Vec3;

/// A particle's path over the rest of the current step: from offset `off0`
/// (relative to its position at the start of the step) at time `t0` to
/// `off0 + disp` at the end of the step. The particle's velocity at `t0`, its
/// fluid velocity seen and its relaxation time are kept with the particle
/// (velocity, `us`, `tau`), not here: a path is written for every particle
/// every step, and it is the largest array of the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Path {
    pub t0: f64,
    pub off0: Vec3,
    pub disp: Vec3,
    /// exp(-(dt - t0)/tau): how much of v0 - u_s is left at the end of the step.
    pub decay: f64,
}

impl Path {
    /// A path starting at time `t0` (s into a step of length `dt`) with
    /// velocity `v0`, fluid velocity seen `us` (constant over the step) and
    /// relaxation time `tau` (s; infinite for ballistic motion).
    pub fn start(t0: f64, off0: Vec3, v0: Vec3, us: Vec3, tau: f64, dt: f64) -> Path {
        let span = dt - t0;
        let (disp, decay) = if tau.is_infinite() {
            (v0 * span, 1.0)
        } else {
            // x(n+1) - x(n) = u_s dt + (v(n) - u_s) tau_p (1 - exp(-dt/tau_p))
            let em1 = (-span / tau).exp_m1();
            (us * span + (v0 - us) * (-tau * em1), 1.0 + em1)
        };
        Path {
            t0,
            off0,
            disp,
            decay,
        }
    }

    /// Fraction of the remaining path covered at time t.
    fn fraction(&self, t: f64, dt: f64) -> f64 {
        let span = dt - self.t0;
        if span > 0.0 {
            (t - self.t0) / span
        } else {
            0.0
        }
    }

    /// Offset from the start-of-step position at time t (on the segment).
    pub fn offset_at(&self, t: f64, dt: f64) -> Vec3 {
        self.off0 + self.disp * self.fraction(t, dt)
    }

    /// Displacement from time t to the end of the step.
    pub fn remaining_from(&self, t: f64, dt: f64) -> Vec3 {
        self.disp * (1.0 - self.fraction(t, dt))
    }

    /// The particle's own velocity at time t, for velocity `v0` at `t0`:
    /// v = u_s + (v0 - u_s) exp(-(t - t0)/tau).
    pub fn velocity_at(&self, t: f64, v0: Vec3, us: Vec3, tau: f64) -> Vec3 {
        if tau.is_infinite() {
            v0
        } else {
            us + (v0 - us) * (-(t - self.t0) / tau).exp()
        }
    }

    /// The particle's velocity at the end of the step, for velocity `v0` at `t0`.
    pub fn end_velocity(&self, v0: Vec3, us: Vec3) -> Vec3 {
        us + (v0 - us) * self.decay
    }

    /// Largest distance of the path from the start-of-step position.
    pub fn extent(&self) -> f64 {
        self.off0.norm().max((self.off0 + self.disp).norm())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_response_to_constant_fluid_velocity() {
        let us = Vec3::new(1.0, 0.0, 0.0);
        let tau = 1e-3;
        let dt = 2e-3;
        let p = Path::start(0.0, Vec3::zeros(), Vec3::zeros(), us, tau, dt);
        // From rest: x = u (t - tau (1 - e^{-t/tau})), v = u (1 - e^{-t/tau}).
        let expect = dt - tau * (1.0 - (-2.0f64).exp());
        assert!((p.disp.x - expect).abs() < 1e-15);
        let v0 = Vec3::zeros();
        assert!((p.velocity_at(dt, v0, us, tau).x - (1.0 - (-2.0f64).exp())).abs() < 1e-15);
        assert!((p.end_velocity(v0, us) - p.velocity_at(dt, v0, us, tau)).norm() < 1e-15);
        // Splitting the step in two gives the same end point and velocity.
        let first = Path::start(0.0, Vec3::zeros(), Vec3::zeros(), us, tau, dt / 2.0);
        let second = Path::start(
            dt / 2.0,
            first.disp,
            first.velocity_at(dt / 2.0, v0, us, tau),
            us,
            tau,
            dt,
        );
        assert!((second.off0 + second.disp - p.disp).norm() < 1e-15);
    }

    #[test]
    fn ballistic_is_straight() {
        let v = Vec3::new(0.1, -0.2, 0.3);
        let p = Path::start(1e-6, Vec3::zeros(), v, Vec3::zeros(), f64::INFINITY, 5e-6);
        assert!((p.disp - v * 4e-6).norm() < 1e-18);
        assert_eq!(p.velocity_at(3e-6, v, Vec3::zeros(), f64::INFINITY), v);
        assert_eq!(p.end_velocity(v, Vec3::zeros()), v);
    }
}
