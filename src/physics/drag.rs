//! Particle response to the gas: slip correction, drag correction, relaxation
//! time and Stokes numbers (docs/model.md section 3).

use crate::lanes::{exp_m1_reduced, log_parts, times_power_of_two, ROUND};
use crate::physics::gas::Gas;
use crate::physics::turbulence::Turbulence;
use serde::Serialize;
use wide::{f64x4, CmpGt};

/// Cunningham slip correction C_c = 1 + Kn (1.257 + 0.4 exp(-1.1/Kn)), Kn = 2 lambda / d.
pub fn cunningham(diameter_m: f64, mean_free_path_m: f64) -> f64 {
    let kn = 2.0 * mean_free_path_m / diameter_m;
    // For micron particles exp(-1.1/Kn) is below 1e-17 of 1.257: skipping it is
    // exact to round-off and saves an exp per particle and step.
    let tail = if 1.1 / kn > 40.0 {
        0.0
    } else {
        0.4 * (-1.1 / kn).exp()
    };
    1.0 + kn * (1.257 + tail)
}

/// Particle relaxation time tau_p = rho_p d^2 C_c / (18 mu f), with the
/// Schiller-Naumann factor f = 1 + 0.15 Re_p^0.687 of the slip speed (m/s).
/// The same bits as lane 0 of [`relaxation_times`], which the steps use.
pub fn relaxation_time(diameter_m: f64, density_kg_m3: f64, slip_m_s: f64, gas: &Gas) -> f64 {
    relaxation_times(
        f64x4::splat(diameter_m),
        density_kg_m3,
        f64x4::splat(slip_m_s),
        gas,
    )
    .to_array()[0]
}

/// tau_p of four particles at once (diameters and slip speeds in lanes):
/// each lane is the formula of [`relaxation_time`], and no lane depends on
/// another, so a particle's tau_p is the same whichever batch it is in.
#[inline]
pub fn relaxation_times(
    diameter_m: f64x4,
    density_kg_m3: f64,
    slip_m_s: f64x4,
    gas: &Gas,
) -> f64x4 {
    let re_p = slip_m_s * diameter_m / f64x4::splat(gas.kinematic_viscosity_m2_s);
    let f = f64x4::ONE + f64x4::splat(0.15) * pow_0687(re_p);
    let kn = f64x4::splat(2.0 * gas.mean_free_path_m) / diameter_m;
    // As in `cunningham`: the exp tail only where it is above round-off.
    let c_c = if (f64x4::splat(1.1) / kn).cmp_gt(f64x4::splat(40.0)).all() {
        f64x4::ONE + kn * f64x4::splat(1.257)
    } else {
        let d = diameter_m.to_array();
        f64x4::from(d.map(|d| cunningham(d, gas.mean_free_path_m)))
    };
    f64x4::splat(density_kg_m3) * diameter_m * diameter_m * c_c
        / (f64x4::splat(18.0 * gas.dynamic_viscosity_pa_s) * f)
}

/// x^0.687 for x >= 0, within 4.5e-16 relative (2 ulp; 2.2e-16 measured) of libm for
/// x in [1e-12, 1e6] (test `fast_power_is_within_its_bound`), four lanes at
/// a time without libm: log2 x from the exponent bits and the atanh series of
/// the mantissa reduced to [1/sqrt 2, sqrt 2), then 2^y from the nearest
/// integer power of two and the Taylor series of e^r, |r| <= ln2/2. The libm
/// pow was a tenth of a step. Below about 1e-30 the result is not x^0.687
/// but still below 1e-20, so 1 + 0.15 x^0.687 is 1 to the bit either way
/// (0 gives 2^-703).
#[inline(always)]
fn pow_0687(x: f64x4) -> f64x4 {
    let (e, ln_m) = log_parts(x);
    // y = 0.687 log2 x as y_hi + y_lo: 0.687 split so that 0.687_hi e is
    // exact (20 bits times an 11-bit exponent), which keeps the rounding of
    // y (up to 27 at x = 1e-12) out of r.
    const C: f64 = 0.687;
    const C_HI: f64 = 720_371.0 / 1_048_576.0; // 0.687 truncated to 20 bits
    let y_hi = f64x4::splat(C_HI) * e;
    let y_lo = f64x4::splat(C - C_HI) * e
        + f64x4::splat(C) * ln_m * f64x4::splat(std::f64::consts::LOG2_E);
    let shifted = (y_hi + y_lo) + f64x4::splat(ROUND);
    let n = shifted - f64x4::splat(ROUND);
    let r = ((y_hi - n) + y_lo) * f64x4::splat(std::f64::consts::LN_2);
    times_power_of_two(exp_m1_reduced(r) + f64x4::ONE, shifted)
}

/// The three Stokes numbers of a particle size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StokesNumbers {
    /// The paper's eq. (12): rho_p d^2 / (18 rho_f eta^2).
    pub paper_eq12: f64,
    /// tau_p / tau_eta with the full tau_p (slip correction, no slip velocity).
    pub kolmogorov: f64,
    /// tau_p / T_L with the full tau_p.
    pub lagrangian: f64,
    /// The diameter they are evaluated at, m.
    pub diameter_m: f64,
    /// The full relaxation time at zero slip, s.
    pub relaxation_time_s: f64,
}

impl StokesNumbers {
    pub fn new(diameter_m: f64, density_kg_m3: f64, gas: &Gas, turb: &Turbulence) -> Self {
        let eta = turb.kolmogorov_length_m;
        let tau_p = relaxation_time(diameter_m, density_kg_m3, 0.0, gas);
        StokesNumbers {
            paper_eq12: density_kg_m3 * diameter_m * diameter_m
                / (18.0 * gas.density_kg_m3 * eta * eta),
            kolmogorov: tau_p / turb.kolmogorov_time_s,
            lagrangian: tau_p / turb.lagrangian_time_s,
            diameter_m,
            relaxation_time_s: tau_p,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::gas::P_ATM_PA;

    #[test]
    fn cunningham_limits() {
        // Kn = 2 * 0.0665/5 = 0.0266: C_c = 1 + 0.0266 (1.257 + 0.4 e^-41.35) = 1.033436
        assert!((cunningham(5e-6, 0.0665e-6) - 1.0334362).abs() < 1e-7);
        // Free-molecular limit: Kn large gives C_c -> 1 + Kn (1.657)
        let c = cunningham(1e-9, 1e-6);
        assert!((c / (2000.0 * 1.657) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn stokes_eq12_is_stokes_tau_over_tau_eta() {
        let gas = Gas::air(293.15, P_ATM_PA);
        let t = Turbulence::from_k_epsilon("given", 0.0137, 0.0313, &gas, 0.3, 16000.0);
        let s = StokesNumbers::new(5e-6, 2250.0, &gas, &t);
        let tau_stokes = 2250.0 * 25e-12 / (18.0 * gas.dynamic_viscosity_pa_s);
        assert!((s.paper_eq12 / (tau_stokes / t.kolmogorov_time_s) - 1.0).abs() < 1e-12);
        // The full tau_p only adds the slip correction at zero slip.
        assert!((s.kolmogorov / s.paper_eq12 - cunningham(5e-6, 0.0665e-6)).abs() < 1e-12);
        // Schiller-Naumann: Re_p = 1 gives f = 1.15.
        let slip = gas.kinematic_viscosity_m2_s / 5e-6;
        let ratio = relaxation_time(5e-6, 2250.0, slip, &gas) / s.relaxation_time_s;
        assert!((ratio - 1.0 / 1.15).abs() < 1e-12);
    }

    #[test]
    fn fast_power_is_within_its_bound() {
        // Log-spaced points over 1e-12..1e6 and the exact powers of two,
        // against libm's pow (correctly rounded to within 1 ulp, ~1.1e-16).
        let mut xs: Vec<f64> = (0..200_000)
            .map(|i| 10f64.powf(-12.0 + 18.0 * i as f64 / 199_999.0))
            .collect();
        xs.extend((-40..20).map(|k| 2f64.powi(k)));
        let worst = crate::lanes::largest_relative_error(&xs, pow_0687, |x| x.powf(0.687));
        assert!(worst < 4.5e-16, "largest relative error {worst:e}");
        assert_eq!(pow_0687(f64x4::splat(1.0)).to_array()[0], 1.0);
        // Zero and the smallest values leave the drag factor at exactly 1.
        for x in [0.0, 1e-300, 5e-324, 1e-30] {
            let p = pow_0687(f64x4::splat(x)).to_array()[0];
            assert!(p < 1e-20 && 1.0 + 0.15 * p == 1.0, "{x:e}: {p:e}");
        }
    }

    #[test]
    fn batched_relaxation_times_equal_the_scalar_formula() {
        let gas = Gas::air(773.15, P_ATM_PA);
        let d = f64x4::from([2e-6, 5e-6, 9e-6, 20e-9]);
        let slip = f64x4::from([0.0, 0.03, 1.5, 0.2]);
        let got = relaxation_times(d, 2250.0, slip, &gas).to_array();
        for (k, (&d, &w)) in d.as_array_ref().iter().zip(slip.as_array_ref()).enumerate() {
            let re = w * d / gas.kinematic_viscosity_m2_s;
            let expect = 2250.0 * d * d * cunningham(d, gas.mean_free_path_m)
                / (18.0 * gas.dynamic_viscosity_pa_s * (1.0 + 0.15 * re.powf(0.687)));
            assert!((got[k] / expect - 1.0).abs() < 1e-15, "lane {k}");
            assert_eq!(got[k], relaxation_time(d, 2250.0, w, &gas));
        }
    }
}
