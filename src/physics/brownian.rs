//! Brownian motion of a particle in a gas (docs/model.md section 10): its
//! diffusivity, the exact law of its velocity and displacement over a step
//! of the Langevin equation, and the coagulation kernel of absorbing pairs
//! (Fuchs's transition-regime form and Smoluchowski's transient).

use std::f64::consts::PI;

/// Boltzmann's constant, J/K (exact in the 2019 SI).
pub const BOLTZMANN_J_K: f64 = 1.380_649e-23;

/// Stokes-Einstein diffusivity D = k T / (m / tau_p) = k T C_c / (3 pi mu d) in
/// terms of the relaxation time: D = (k T / m) tau_p, m^2/s. Written this way
/// it carries whatever drag law sets tau_p.
pub fn diffusivity(thermal_velocity_variance: f64, tau_s: f64) -> f64 {
    thermal_velocity_variance * tau_s
}

/// Per-component velocity variance of a particle of mass `mass_kg` in
/// equilibrium with a gas at `temperature_k`: k T / m, m^2/s^2.
pub fn thermal_velocity_variance(mass_kg: f64, temperature_k: f64) -> f64 {
    BOLTZMANN_J_K * temperature_k / mass_kg
}

/// 2h - 3 + 4 e^{-h} - e^{-2h}, the displacement variance over a span of h
/// relaxation times in units of (k T / m) tau^2, without the cancellation of
/// its terms at small h (it starts at 2h^3/3).
fn displacement_factor(h: f64) -> f64 {
    if h < 0.01 {
        // Taylor series: the coefficient of h^n is (-1)^n (4 - 2^n) / n!.
        let h3 = h * h * h;
        h3 * (2.0 / 3.0 + h * (-0.5 + h * (7.0 / 30.0 + h * (-1.0 / 12.0 + h * 31.0 / 1260.0))))
    } else {
        // With a = 1 - e^{-h}: 4 e^{-h} - e^{-2h} - 3 = -2a - a^2.
        let a = -(-h).exp_m1();
        2.0 * (h - a) - a * a
    }
}

/// The exact thermal part of a particle's motion over a span of `h`
/// relaxation times (Chandrasekhar 1943, eqs. 171-173): per component, the
/// velocity V and displacement X added to the drag response are jointly
/// normal with zero means and
/// <V^2> = s (1 - e^{-2h}), <X^2> = s tau^2 (2h - 3 + 4e^{-h} - e^{-2h}),
/// <X V> = s tau (1 - e^{-h})^2, s = k T / m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalStep {
    /// Standard deviation of V, m/s.
    pub velocity_std: f64,
    /// X = slope V + conditional_std xi_2: the regression of X on V, s.
    pub slope: f64,
    /// Standard deviation of X given V, m.
    pub conditional_std: f64,
}

impl ThermalStep {
    /// For velocity variance `s` (k T / m, m^2/s^2), relaxation time `tau`
    /// (s) and span `span` (s).
    pub fn new(s: f64, tau: f64, span: f64) -> ThermalStep {
        let h = span / tau;
        let a = -(-h).exp_m1();
        let var_v = s * a * (2.0 - a);
        if var_v == 0.0 {
            return ThermalStep {
                velocity_std: 0.0,
                slope: 0.0,
                conditional_std: 0.0,
            };
        }
        let cov = s * tau * a * a;
        let var_x = s * tau * tau * displacement_factor(h);
        ThermalStep {
            velocity_std: var_v.sqrt(),
            slope: cov / var_v,
            conditional_std: (var_x - cov * cov / var_v).max(0.0).sqrt(),
        }
    }

    /// (V, X) from two standard normals.
    pub fn draw(&self, xi_v: f64, xi_x: f64) -> (f64, f64) {
        let v = self.velocity_std * xi_v;
        (v, self.slope * v + self.conditional_std * xi_x)
    }
}

/// A particle's path over a step is the drag response toward a constant
/// velocity, x(s) = u s + (v0 - u) tau (1 - e^{-s/tau}). The thermal part
/// (V, X) of the step is carried by that path as a kick k of the start
/// velocity and a constant drift w added to u, which reproduce V and X at
/// the end of the span exactly:
/// k e^{-h} + w (1 - e^{-h}) = V and k tau (1 - e^{-h}) + w (span - tau (1 - e^{-h})) = X.
/// Returns (k, w), m/s.
pub fn kick_and_drift(v: f64, x: f64, tau: f64, span: f64) -> (f64, f64) {
    let h = span / tau;
    let a = -(-h).exp_m1();
    let e = 1.0 - a;
    // The determinant tau (h e^{-h} - a) = tau (h - a) - tau h a; h - a
    // without cancellation for small h.
    let h_minus_a = if h < 0.01 {
        h * h * (0.5 + h * (-1.0 / 6.0 + h * (1.0 / 24.0 - h / 120.0)))
    } else {
        h - a
    };
    let det = tau * (h_minus_a - h * a);
    let k = (v * (span - tau * a) - a * x) / det;
    let w = (e * x - tau * a * v) / det;
    (k, w)
}

/// Fuchs's coagulation kernel of two absorbing spheres in the transition
/// regime (Seinfeld & Pandis, Table 13.1), m^3/s: diameters `d1`, `d2` (m),
/// diffusivities `diff1`, `diff2` (m^2/s), masses `m1`, `m2` (kg). Reduces to
/// 2 pi (D1 + D2)(d1 + d2) = 4 pi (r1 + r2)(D1 + D2) in the continuum limit.
pub fn fuchs_kernel(d: [f64; 2], diff: [f64; 2], mass: [f64; 2], temperature_k: f64) -> f64 {
    let mut c2 = 0.0;
    let mut g2 = 0.0;
    for k in 0..2 {
        let c = (8.0 * BOLTZMANN_J_K * temperature_k / (PI * mass[k])).sqrt();
        let l = 8.0 * diff[k] / (PI * c);
        let g = ((d[k] + l).powi(3) - (d[k] * d[k] + l * l).powf(1.5)) / (3.0 * d[k] * l) - d[k];
        c2 += c * c;
        g2 += g * g;
    }
    let (dd, sd) = (d[0] + d[1], diff[0] + diff[1]);
    let beta = 1.0 / (dd / (dd + 2.0 * g2.sqrt()) + 8.0 * sd / (c2.sqrt() * dd));
    2.0 * PI * sd * dd * beta
}

/// Smoluchowski's transient for absorbing pairs placed uniformly at t = 0:
/// the kernel grows by 1 + R / (pi D t)^1/2, so the expected contacts of a
/// pair by time t are K (t + 2 R (t / (pi D))^1/2) / V. Returns the factor
/// (t + 2 R (t / (pi D))^1/2) / t, for contact distance `r` (m) and the
/// pair's relative diffusivity D1 + D2 (m^2/s).
pub fn transient_factor(r: f64, relative_diffusivity: f64, t: f64) -> f64 {
    if t <= 0.0 {
        return 1.0;
    }
    1.0 + 2.0 * r / (PI * relative_diffusivity * t).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thermal_step_has_chandrasekhars_moments() {
        let (s, tau) = (4.3e-7, 3.1e-5);
        for h in [1e-4, 3e-3, 0.0099, 0.0101, 0.5, 1.0, 7.0, 200.0] {
            let t = ThermalStep::new(s, tau, h * tau);
            let e = (-h).exp();
            let var_v = s * (1.0 - e * e);
            let var_x = s * tau * tau * (2.0 * h - 3.0 + 4.0 * e - e * e);
            let cov = s * tau * (1.0 - e) * (1.0 - e);
            // Rebuilt from the regression: <V^2>, <X V> and <X^2>.
            let v2 = t.velocity_std * t.velocity_std;
            let xv = t.slope * v2;
            let x2 = t.slope * t.slope * v2 + t.conditional_std * t.conditional_std;
            let tol: f64 = if h < 0.1 { 1e-6 } else { 1e-12 };
            assert!((v2 / var_v - 1.0).abs() < 1e-12, "h {h}");
            assert!((xv / cov - 1.0).abs() < 1e-12, "h {h}");
            // The direct formula loses digits at small h; the series does not.
            assert!(
                (x2 / var_x - 1.0).abs() < tol.max(1e-15 / (h * h * h)),
                "h {h}"
            );
        }
        // Long spans: diffusion, <X^2> -> 2 D span (D = s tau) less 3 s tau^2.
        let t = ThermalStep::new(s, tau, 1e4 * tau);
        let x2 = t.slope * t.slope * t.velocity_std.powi(2) + t.conditional_std.powi(2);
        assert!((x2 / (2.0 * s * tau * (1e4 * tau) - 3.0 * s * tau * tau) - 1.0).abs() < 1e-10);
    }

    #[test]
    fn the_series_and_the_closed_form_meet() {
        for h in [0.009f64, 0.0099999, 0.01, 0.011] {
            let e = (-h).exp();
            let direct = 2.0 * h - 3.0 + 4.0 * e - e * e;
            assert!(
                (displacement_factor(h) / direct - 1.0).abs() < 1e-9,
                "h {h}"
            );
        }
    }

    #[test]
    fn kick_and_drift_reproduce_the_end_of_the_span() {
        let tau = 2e-5;
        for h in [1e-3, 0.0099, 0.0101, 0.7, 3.0, 60.0] {
            let span = h * tau;
            let (v, x) = (3.1e-4, -2.2e-9);
            let (k, w) = kick_and_drift(v, x, tau, span);
            // The path of the added velocity: start k, relaxing toward w.
            let e = (-h).exp();
            let v_end = w + (k - w) * e;
            let x_end = w * span + (k - w) * tau * (1.0 - e);
            assert!((v_end / v - 1.0).abs() < 1e-8, "h {h}: {v_end} against {v}");
            assert!((x_end / x - 1.0).abs() < 1e-8, "h {h}: {x_end} against {x}");
        }
    }

    #[test]
    fn fuchs_reduces_to_the_continuum_kernel_for_large_particles() {
        // The correction is about the particle mean free path l = 8 D / (pi c)
        // over d, which falls as d^-1/2: about 1 % at 20 um, half that at 80 um.
        let gas = crate::physics::gas::Gas::air(293.15, crate::physics::gas::P_ATM_PA);
        let mut deficits = Vec::new();
        for d in [20e-6, 80e-6] {
            let cc = crate::physics::drag::cunningham(d, gas.mean_free_path_m);
            let diff = BOLTZMANN_J_K * 293.15 * cc / (3.0 * PI * gas.dynamic_viscosity_pa_s * d);
            let m = 2250.0 * PI / 6.0 * d * d * d;
            let k = fuchs_kernel([d, d], [diff, diff], [m, m], 293.15);
            let continuum = 4.0 * PI * d * 2.0 * diff;
            deficits.push(1.0 - k / continuum);
        }
        assert!(deficits[0] > 0.0 && deficits[0] < 0.012, "{deficits:?}");
        assert!(
            (deficits[1] / deficits[0] - 0.5).abs() < 0.05,
            "{deficits:?}"
        );
        // Nanometre spheres: the free-molecular kernel (pi/4)(d1 + d2)^2 (c1^2 + c2^2)^1/2.
        let gas = crate::physics::gas::Gas::air(293.15, crate::physics::gas::P_ATM_PA);
        let d = 2e-9;
        let cc = crate::physics::drag::cunningham(d, gas.mean_free_path_m);
        let diff = BOLTZMANN_J_K * 293.15 * cc / (3.0 * PI * gas.dynamic_viscosity_pa_s * d);
        let m = 2250.0 * PI / 6.0 * d * d * d;
        let k = fuchs_kernel([d, d], [diff, diff], [m, m], 293.15);
        let c = (8.0 * BOLTZMANN_J_K * 293.15 / (PI * m)).sqrt();
        let free = PI / 4.0 * (2.0 * d).powi(2) * (2.0f64).sqrt() * c;
        assert!((k / free - 1.0).abs() < 0.05, "{}", k / free);
    }

    #[test]
    fn the_transient_decays_as_one_over_root_t() {
        let (r, d) = (2e-6, 2.5e-11);
        let f = transient_factor(r, d, 1.0);
        assert!((f - 1.0 - 2.0 * r / (PI * d).sqrt()).abs() < 1e-12);
        assert!(transient_factor(r, d, 1e6) - 1.0 < 1e-3);
    }
}
