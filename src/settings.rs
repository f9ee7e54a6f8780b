//! What a simulation is run with, resolved and validated from a case
//! (`run::resolve`): the box, the step, the gas, the motion model, the
//! detection mode, the collision outcome's material and the forces.

use crate::collision::outcome::{CriticalDiameter, Material};
use crate::fluid::forces::Forces;
use crate::fluid::FluidModel;
use crate::periodic::PeriodicBox;
use crate::physics::gas::Gas;

/// How pairs are found to collide (docs/model.md section 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DetectionMode {
    /// Exact swept-sphere trajectory intersection.
    Trajectory,
    /// Sommerfeld/O'Rourke probability P_12 among real partners in a cell.
    Stochastic {
        cells_per_edge: usize,
        partner: PartnerVelocity,
    },
    /// The paper's eq. (1): trajectory intersection and RN < P_c.
    Paper,
}

/// The partner's velocity in the P_12 draw of `stochastic` detection
/// (docs/correlated.md section 7). Only the draw sees it: an outcome uses the
/// real velocities of both particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PartnerVelocity {
    /// The real partner's velocity.
    Real,
    /// Sommerfeld's correlated partner R v_i + (1 - R^2)^1/2 s_p xi with
    /// R = exp(-0.55 St^0.4), St = tau_p / T_L (tau_p of particle i at zero
    /// slip), xi a standard normal vector from the cell's stream.
    Sommerfeld {
        lagrangian_time_s: f64,
        partner_rms_m_s: f64,
    },
}

/// Sommerfeld's correlation R = exp(-0.55 St^0.4) of the partner's velocity
/// with the particle's, St = tau_p / T_L.
pub fn sommerfeld_correlation(stokes_lagrangian: f64) -> f64 {
    (-0.55 * stokes_lagrangian.powf(0.4)).exp()
}

/// Everything a run needs, resolved and validated.
#[derive(Debug, Clone)]
pub struct Settings {
    pub bx: PeriodicBox,
    pub dt: f64,
    pub seed: u64,
    pub gas: Gas,
    pub motion: FluidModel,
    pub detection: DetectionMode,
    /// `collision.ghost`: contacts are counted, once per encounter, and nothing happens.
    pub ghost: bool,
    pub material: Material,
    pub agglomeration: bool,
    pub critical_diameter: CriticalDiameter,
    /// Gravity and Brownian motion (docs/model.md section 10).
    pub forces: Forces,
}
