//! Settling under gravity (docs/model.md section 10): the terminal velocity
//! of a particle with the model's drag law, and the geometric kernel of
//! differential settling.

use crate::physics::drag::relaxation_time;
use crate::physics::gas::Gas;
use std::f64::consts::PI;

/// Terminal settling speed |v_t| = tau_p(|v_t|) |g| of a particle of
/// diameter `d` (m) and density `rho` (kg/m^3) under gravity of magnitude
/// `g` (m/s^2): the fixed point of the drag law with its slip correction
/// and its Schiller-Naumann factor at the slip |v_t|, m/s. The map
/// v -> tau_p(v) g is a contraction (tau_p falls slowly with the slip), so a
/// few dozen iterations reach round-off for any soot-sized particle.
pub fn terminal_speed(d: f64, rho: f64, g: f64, gas: &Gas) -> f64 {
    let mut v = relaxation_time(d, rho, 0.0, gas) * g;
    for _ in 0..100 {
        let next = relaxation_time(d, rho, v, gas) * g;
        if (next - v).abs() <= 1e-14 * next {
            return next;
        }
        v = next;
    }
    v
}

/// The gravitational collision kernel of two spheres of radii `r1`, `r2`
/// (m) settling at speeds `v1`, `v2` (m/s) with collision efficiency 1 (no
/// hydrodynamic interaction, as in the model): pi (r1 + r2)^2 |v1 - v2|, m^3/s.
pub fn gravitational_kernel(r1: f64, r2: f64, v1: f64, v2: f64) -> f64 {
    PI * (r1 + r2) * (r1 + r2) * (v1 - v2).abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::drag::cunningham;
    use crate::physics::gas::P_ATM_PA;

    #[test]
    fn terminal_speed_is_stokes_law_with_the_slip_correction_at_small_reynolds_number() {
        let gas = Gas::air(293.15, P_ATM_PA);
        let (d, rho, g) = (5e-6, 2250.0, 9.81);
        let stokes = rho * d * d * g * cunningham(d, gas.mean_free_path_m)
            / (18.0 * gas.dynamic_viscosity_pa_s);
        let v = terminal_speed(d, rho, g, &gas);
        // Re_p = 5e-4: the Schiller-Naumann factor is 1 + 0.15 Re^0.687 = 1.0009.
        let re: f64 = v * d / gas.kinematic_viscosity_m2_s;
        let f = 1.0 + 0.15 * re.powf(0.687);
        assert!((v * f / stokes - 1.0).abs() < 1e-10, "{v} {stokes}");
        // About 1.7 mm/s (tau_p g with tau_p = 0.18 ms).
        assert!((v - 1.75e-3).abs() < 0.1e-3, "{v}");
    }

    #[test]
    fn a_large_heavy_particle_settles_slower_than_stokes_law_says() {
        // 100 um at 2250 kg/m^3: Re_p about 1, the drag factor is felt.
        let gas = Gas::air(293.15, P_ATM_PA);
        let (d, rho, g) = (100e-6, 2250.0, 9.81);
        let v = terminal_speed(d, rho, g, &gas);
        let tau = relaxation_time(d, rho, v, &gas);
        assert!((tau * g / v - 1.0).abs() < 1e-12);
        assert!(v < relaxation_time(d, rho, 0.0, &gas) * g * 0.95);
    }

    #[test]
    fn kernel_is_symmetric_and_zero_for_equal_speeds() {
        let k = gravitational_kernel(2e-6, 4e-6, 1e-3, 4e-3);
        assert!((k - PI * 36e-12 * 3e-3).abs() < 1e-25);
        assert_eq!(k, gravitational_kernel(4e-6, 2e-6, 4e-3, 1e-3));
        assert_eq!(gravitational_kernel(3e-6, 3e-6, 2e-3, 2e-3), 0.0);
    }
}
