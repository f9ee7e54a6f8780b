//! The uniform acceleration a_b(t) of the fluid parcel that holds the box
//! (docs/correlated.md section 4). The large eddies carry the whole box; in
//! its frame they act only as a uniform inertial force, which particles feel in
//! proportion to tau_p: dv/dt = (u_f - v)/tau_p - a_b. That separates particles
//! of different sizes and leaves equal ones together.
//!
//! Each component is Sawford's (1991) second-order process with two real time
//! scales T_1 >= T_2: dU = a dt,
//! da = -(1/T_1 + 1/T_2) a dt - U/(T_1 T_2) dt + (2 u'^2 (1/T_1 + 1/T_2)/(T_1 T_2))^1/2 dW.
//! U has variance u'^2, a has variance u'^2/(T_1 T_2), and U's autocorrelation
//! R(tau) = [T_1 e^{-tau/T_1} - T_2 e^{-tau/T_2}]/(T_1 - T_2) is positive
//! with integral T_1 + T_2. The run asks for integral T_L and acceleration
//! variance s_a^2 = a0 (eps^3/nu)^1/2 with Ayala, Rosa & Wang's (2008) a0;
//! both hold only where T_L s_a/u' >= 2 (`time_scales`). Below that no real
//! pair exists (the same constraints on one oscillator would give R a
//! negative lobe), and the process keeps u' and s_a, the acceleration the
//! particles feel, in the critically damped limit T_1 = T_2 = u'/s_a, whose
//! integral time 2u'/s_a exceeds T_L. The white noise enters da, so a itself
//! is continuous: an OU sweep velocity instead would have a white-noise
//! derivative and unphysical accelerations. The process is advanced by its
//! exact discrete law and starts from its stationary law.

use crate::periodic::Vec3;
use crate::rng::{stream, Purpose};
use rand_distr::{Distribution, StandardNormal};

/// Ayala, Rosa & Wang (2008): a0 = (11 + 7 Re_l)/(205 + Re_l).
pub fn ayala_a0(taylor_reynolds: f64) -> f64 {
    (11.0 + 7.0 * taylor_reynolds) / (205.0 + taylor_reynolds)
}

/// Taylor-microscale Reynolds number Re_l = u'^2 (15/(nu eps))^1/2.
pub fn taylor_reynolds(u_rms: f64, nu: f64, epsilon: f64) -> f64 {
    u_rms * u_rms * (15.0 / (nu * epsilon)).sqrt()
}

/// rms of one acceleration component, s_a = (a0 (eps^3/nu)^1/2)^1/2, m/s^2.
pub fn acceleration_rms(u_rms: f64, nu: f64, epsilon: f64) -> f64 {
    let a0 = ayala_a0(taylor_reynolds(u_rms, nu, epsilon));
    (a0 * (epsilon.powi(3) / nu).sqrt()).sqrt()
}

/// T_L s_a/(2 u'): the damping ratio of the oscillator that would hold both
/// the integral time T_L and the acceleration rms s_a; below 1 it is
/// underdamped (R would dip negative), and `time_scales` goes critical.
pub fn damping_ratio(u_rms: f64, lagrangian_time: f64, accel_rms: f64) -> f64 {
    lagrangian_time * accel_rms / (2.0 * u_rms)
}

/// Sawford's time scales (T_1, T_2), T_1 >= T_2, s, for velocity rms u',
/// integral time T_L and acceleration rms s_a: the roots of
/// T_1 + T_2 = T_L, T_1 T_2 = (u'/s_a)^2 where they are real (damping ratio
/// at least 1), else the critically damped T_1 = T_2 = u'/s_a, which keeps
/// s_a and has the smallest integral time (2u'/s_a > T_L) any real pair with
/// that s_a can have.
pub fn time_scales(u_rms: f64, lagrangian_time: f64, accel_rms: f64) -> (f64, f64) {
    let geometric = u_rms / accel_rms;
    let zeta = damping_ratio(u_rms, lagrangian_time, accel_rms);
    if zeta > 1.0 {
        let long = 0.5 * lagrangian_time * (1.0 + (1.0 - 1.0 / (zeta * zeta)).sqrt());
        // T_2 from the product, not T_L - T_1, which cancels where T_2 << T_1.
        (long, geometric * geometric / long)
    } else {
        (geometric, geometric)
    }
}

/// The stationary second-order process of three independent components,
/// with its exact one-step transition for a fixed dt.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrder {
    /// One-step transition matrix of (U, a).
    phi: [[f64; 2]; 2],
    /// Lower Cholesky factor of the one-step noise covariance.
    chol: [[f64; 2]; 2],
    /// (U, a) for x, y, z.
    state: [[f64; 2]; 3],
    /// rms of one component of a, m/s^2.
    accel_rms: f64,
    seed: u64,
}

/// exp(M h) of a 2x2 matrix: e^{tr h/2} (cosh(s h) I + sinh(s h)/s (M - tr/2 I)),
/// s^2 = tr^2/4 - det (trigonometric where s^2 < 0).
fn expm2(m: [[f64; 2]; 2], h: f64) -> [[f64; 2]; 2] {
    let half = 0.5 * (m[0][0] + m[1][1]);
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let disc = half * half - det;
    let (c, g) = if disc > 0.0 {
        let s = disc.sqrt();
        ((s * h).cosh(), (s * h).sinh() / s)
    } else if disc < 0.0 {
        let s = (-disc).sqrt();
        ((s * h).cos(), (s * h).sin() / s)
    } else {
        (1.0, h)
    };
    let e = (half * h).exp();
    [
        [e * (c + g * (m[0][0] - half)), e * g * m[0][1]],
        [e * g * m[1][0], e * (c + g * (m[1][1] - half))],
    ]
}

/// The one-step noise covariance Q(h) = int_0^h e^{M s} N e^{M^T s} ds of
/// dX = M X dt + dW with <dW dW^T> = N dt. Not as S - phi S phi^T, which at
/// the run's dt cancels to nothing in its U part (Q_UU/u'^2 is of order
/// (dt/T)^3, 3e-17 at 0.15 m/s and dt = 5e-6 s). The Taylor series
/// Q(h) = sum_k h^{k+1}/(k+1)! N_k, N_0 = N, N_{k+1} = M N_k + N_k M^T, on
/// a step h_0 with ||M|| h_0 <= 1/2 (20 terms leave 1/21!), then
/// Q(2h) = Q(h) + e^{M h} Q(h) e^{M^T h} back up to h.
fn noise_covariance(m: [[f64; 2]; 2], n: [[f64; 2]; 2], h: f64) -> [[f64; 2]; 2] {
    let norm = m
        .iter()
        .map(|r| r[0].abs() + r[1].abs())
        .fold(0.0, f64::max);
    let (mut step, mut doublings) = (h, 0);
    while step * norm > 0.5 {
        step *= 0.5;
        doublings += 1;
    }
    let (mut q, mut term, mut coef) = ([[0.0; 2]; 2], n, step);
    for k in 0..20 {
        let mut next = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                q[i][j] += coef * term[i][j];
                next[i][j] = (0..2)
                    .map(|l| m[i][l] * term[l][j] + term[i][l] * m[j][l])
                    .sum();
            }
        }
        term = next;
        coef *= step / (k + 2) as f64;
    }
    for _ in 0..doublings {
        let e = expm2(m, step);
        let mut next = q;
        for (i, row) in next.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += (0..2)
                    .flat_map(|k| (0..2).map(move |l| (k, l)))
                    .map(|(k, l)| e[i][k] * q[k][l] * e[j][l])
                    .sum::<f64>();
            }
        }
        q = next;
        step *= 2.0;
    }
    q
}

impl SecondOrder {
    /// A process with velocity rms `u_rms` (u') and Sawford time scales
    /// `time_scales` (T_1, T_2, s), stepped by `dt`, started from its
    /// stationary law drawn from `seed`. Its acceleration rms is
    /// u'/(T_1 T_2)^1/2.
    pub fn new(u_rms: f64, time_scales: (f64, f64), dt: f64, seed: u64) -> Self {
        let (t1, t2) = time_scales;
        let beta = 1.0 / (t1 * t2);
        let alpha = 1.0 / t1 + 1.0 / t2;
        let accel_rms = u_rms * beta.sqrt();
        let drift = [[0.0, 1.0], [-beta, -alpha]];
        let phi = expm2(drift, dt);
        // The stationary law is diag(u'^2, u'^2 beta) (E[U a] = 0, as
        // d<U^2>/dt = 2 <U a> = 0), which this noise keeps.
        let noise = 2.0 * u_rms * u_rms * alpha * beta;
        let q = noise_covariance(drift, [[0.0, 0.0], [0.0, noise]], dt);
        let l00 = q[0][0].sqrt();
        let l10 = q[1][0] / l00;
        // Non-negative but for rounding (Q is positive definite).
        let l11 = (q[1][1] - l10 * l10).max(0.0).sqrt();
        let mut rng = stream(seed, Purpose::BoxAcceleration, 0, 0);
        let mut state = [[0.0; 2]; 3];
        for c in &mut state {
            let (x, y): (f64, f64) = (
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            );
            *c = [u_rms * x, accel_rms * y];
        }
        SecondOrder {
            phi,
            chol: [[l00, 0.0], [l10, l11]],
            state,
            accel_rms,
            seed,
        }
    }

    /// a_b now, m/s^2.
    pub fn acceleration(&self) -> Vec3 {
        Vec3::new(self.state[0][1], self.state[1][1], self.state[2][1])
    }

    /// The box velocity U now (relative to the mean flow), m/s.
    #[cfg(test)]
    fn velocity(&self) -> Vec3 {
        Vec3::new(self.state[0][0], self.state[1][0], self.state[2][0])
    }

    /// The process's state (U, a for x, y, z), for a checkpoint.
    pub fn state(&self) -> Vec<f64> {
        self.state.iter().flatten().copied().collect()
    }

    /// Restores a state taken by `state`.
    pub fn restore(&mut self, s: &[f64]) -> Result<(), String> {
        if s.len() != 6 || !s.iter().all(|x| x.is_finite()) {
            return Err(format!(
                "expected 6 finite box-acceleration state values, found {s:?}"
            ));
        }
        for (c, v) in self.state.iter_mut().zip(s.chunks(2)) {
            *c = [v[0], v[1]];
        }
        Ok(())
    }

    /// Moves the process from the start of step `step` to the start of the next.
    pub fn advance(&mut self, step: u64) {
        let mut rng = stream(self.seed, Purpose::BoxAcceleration, 1, step);
        let (p, l) = (self.phi, self.chol);
        for c in &mut self.state {
            let (x, y): (f64, f64) = (
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            );
            let (u, a) = (c[0], c[1]);
            c[0] = p[0][0] * u + p[0][1] * a + l[0][0] * x;
            c[1] = p[1][0] * u + p[1][1] * a + l[1][0] * x + l[1][1] * y;
        }
    }
}

/// What a_b does in a run.
#[derive(Debug, Clone, PartialEq)]
pub enum BoxAcceleration {
    /// `motion.box_acceleration = false`: a_b = 0.
    Off,
    /// `motion.box_acceleration_m_s2 = [ax, ay, az]`: frozen, for validation.
    Fixed(Vec3),
    /// The stationary second-order process.
    Process(SecondOrder),
}

impl BoxAcceleration {
    pub fn current(&self) -> Vec3 {
        match self {
            BoxAcceleration::Off => Vec3::zeros(),
            BoxAcceleration::Fixed(a) => *a,
            BoxAcceleration::Process(p) => p.acceleration(),
        }
    }

    pub fn advance(&mut self, step: u64) {
        if let BoxAcceleration::Process(p) = self {
            p.advance(step);
        }
    }

    /// The state that evolves over a run (empty unless a process).
    pub fn state(&self) -> Vec<f64> {
        match self {
            BoxAcceleration::Process(p) => p.state(),
            _ => Vec::new(),
        }
    }

    pub fn restore(&mut self, s: &[f64]) -> Result<(), String> {
        match self {
            BoxAcceleration::Process(p) => p.restore(s),
            _ if s.is_empty() => Ok(()),
            _ => Err(format!(
                "expected no box-acceleration state, found {} values",
                s.len()
            )),
        }
    }

    /// rms of |a_b| (all three components), m/s^2: of the process's
    /// stationary law, or the magnitude of a fixed value.
    pub fn rms(&self) -> f64 {
        match self {
            BoxAcceleration::Off => 0.0,
            BoxAcceleration::Fixed(a) => a.norm(),
            BoxAcceleration::Process(p) => 3f64.sqrt() * p.accel_rms,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Baseline of docs/correlated.md: u' = 0.09547, nu = 1.50607e-5,
    // eps = 0.031268.
    const U: f64 = 0.09547;
    const NU: f64 = 1.50607e-5;
    const EPS: f64 = 0.031268;

    #[test]
    fn ayala_numbers_at_baseline() {
        let re = taylor_reynolds(U, NU, EPS);
        assert!((re - 51.4).abs() < 0.05, "{re}");
        assert!((ayala_a0(re) - 1.447).abs() < 5e-4, "{}", ayala_a0(re));
        assert!((acceleration_rms(U, NU, EPS) - 1.436).abs() < 5e-4);
    }

    #[test]
    fn exact_transition_is_a_matrix_exponential() {
        // Compare expm2 with a fine Taylor series of the same matrix.
        let m = [[0.0, 1.0], [-226.0, -29.7]];
        let h = 0.01;
        let mut sum = [[1.0, 0.0], [0.0, 1.0]];
        let mut term = [[1.0, 0.0], [0.0, 1.0]];
        for k in 1..40 {
            let mut next = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    next[i][j] = (0..2).map(|l| term[i][l] * m[l][j]).sum::<f64>() * h / k as f64;
                }
            }
            term = next;
            for i in 0..2 {
                for j in 0..2 {
                    sum[i][j] += term[i][j];
                }
            }
        }
        let e = expm2(m, h);
        for i in 0..2 {
            for j in 0..2 {
                assert!((e[i][j] - sum[i][j]).abs() < 1e-13, "{i}{j}");
            }
        }
        // Over-damped and critical branches agree with the same series idea.
        let over = expm2([[0.0, 1.0], [-1.0, -5.0]], 0.1);
        let crit = expm2([[0.0, 1.0], [-1.0, -2.0]], 0.1);
        // Critical: e^{-h} [[1 + h, h], [-h, 1 - h]].
        let e1 = (-0.1f64).exp();
        assert!((crit[0][0] - e1 * 1.1).abs() < 1e-15 && (crit[1][1] - e1 * 0.9).abs() < 1e-15);
        assert!(over[0][0] > 0.0 && over[0][0] < 1.0);
    }

    /// nu (m^2/s) and the analytic (Fluent) eps (m^2/s^3) at bulk velocity
    /// `v` (m/s) and temperature `t` (K) in the paper's 0.12 m pipe.
    fn pipe_viscosity_dissipation(v: f64, t: f64) -> (f64, f64) {
        use crate::physics::gas::{Gas, P_ATM_PA};
        use crate::physics::turbulence::fluent_estimate;
        let nu = Gas::air(t, P_ATM_PA).kinematic_viscosity_m2_s;
        (nu, fluent_estimate(v, 0.12, nu).epsilon_m2_s3)
    }

    /// u' (m/s), T_L (s) and s_a (m/s^2) of a run at bulk velocity `v` (m/s)
    /// and temperature `t` (K) in the paper's 0.12 m pipe, with the analytic
    /// (Fluent) k and eps and the default c_T = 0.3.
    fn pipe_point(v: f64, t: f64) -> (f64, f64, f64) {
        use crate::physics::gas::{Gas, P_ATM_PA};
        use crate::physics::turbulence::{fluent_estimate, Turbulence};
        let gas = Gas::air(t, P_ATM_PA);
        let nu = gas.kinematic_viscosity_m2_s;
        let f = fluent_estimate(v, 0.12, nu);
        let turb = Turbulence::from_k_epsilon(
            "analytic",
            f.k_m2_s2,
            f.epsilon_m2_s3,
            &gas,
            0.3,
            f.reynolds_number,
        );
        let u = turb.u_rms_m_s;
        (
            u,
            turb.lagrangian_time_s,
            acceleration_rms(u, nu, f.epsilon_m2_s3),
        )
    }

    fn mul(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
        let mut c = [[0.0; 2]; 2];
        for (i, row) in c.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = a[i][0] * b[0][j] + a[i][1] * b[1][j];
            }
        }
        c
    }

    /// The stationary covariance S of (U, a) the process keeps.
    fn stationary(p: &SecondOrder, u: f64) -> [[f64; 2]; 2] {
        [[u * u, 0.0], [0.0, p.accel_rms * p.accel_rms]]
    }

    /// phi^n by squaring: E[(U, a)_n (U, a)_0^T] = phi^n S.
    fn power(phi: [[f64; 2]; 2], mut n: u64) -> [[f64; 2]; 2] {
        let (mut acc, mut sq) = ([[1.0, 0.0], [0.0, 1.0]], phi);
        while n > 0 {
            if n & 1 == 1 {
                acc = mul(acc, sq);
            }
            sq = mul(sq, sq);
            n >>= 1;
        }
        acc
    }

    /// Sawford's (1991) velocity autocorrelation with time scales t1 >= t2,
    /// and its limit (1 + tau/t1) e^{-tau/t1} where they are equal.
    fn sawford(t1: f64, t2: f64, tau: f64) -> f64 {
        if t1 == t2 {
            (1.0 + tau / t1) * (-tau / t1).exp()
        } else {
            (t1 * (-tau / t1).exp() - t2 * (-tau / t2).exp()) / (t1 - t2)
        }
    }

    /// The exact law against Sawford's closed form at a pipe point: U's
    /// stationary autocorrelation from the transition at the paper's
    /// dt = 5e-6 s, and, stepped at T_2/100, its sign at every lag and its
    /// trapezoid integral (exact to O(dt^4) as R'(0) = 0). Returns the
    /// time scales.
    fn check_exact_law(v: f64, t: f64) -> (f64, f64) {
        let (u, t_l, s_a) = pipe_point(v, t);
        let (t1, t2) = time_scales(u, t_l, s_a);
        let p = SecondOrder::new(u, (t1, t2), 5e-6, 7);
        assert!(
            (p.accel_rms / s_a - 1.0).abs() < 1e-12,
            "{} {s_a}",
            p.accel_rms
        );
        let s = stationary(&p, u);
        for tau in [1e-3, 0.3 * t2, t2, t1, 3.0 * t1, 10.0 * t1] {
            let n = (tau / 5e-6).round() as u64;
            let r = mul(power(p.phi, n), s)[0][0] / (u * u);
            let want = sawford(t1, t2, n as f64 * 5e-6);
            assert!(
                (r - want).abs() < 1e-9,
                "{v} m/s, tau = {tau}: {r} vs {want}"
            );
        }
        let dt = t2 / 100.0;
        let coarse = SecondOrder::new(u, (t1, t2), dt, 7);
        // 30 T_1 leave a tail of about 32 e^{-30} T_1 = 3e-12 T_1.
        let (mut c, mut sum) = (stationary(&coarse, u), -0.5);
        for _ in 0..(30.0 * t1 / dt) as usize {
            let r = c[0][0] / (u * u);
            assert!(r >= 0.0, "{v} m/s: R = {r}");
            sum += r;
            c = mul(coarse.phi, c);
        }
        let integral = sum * dt;
        assert!(
            (integral / (t1 + t2) - 1.0).abs() < 1e-9,
            "{v} m/s: {integral} vs {}",
            t1 + t2
        );
        (t1, t2)
    }

    #[test]
    fn sawford_time_scales_where_t_l_and_s_a_both_fit() {
        // 3 m/s at 20 C (the paper's velocity sweep): T_L s_a/u' = 2.31 > 2,
        // so T_1 + T_2 = T_L and T_1 T_2 = (u'/s_a)^2 hold with real roots.
        let (u, t_l, s_a) = pipe_point(3.0, 293.15);
        let zeta = damping_ratio(u, t_l, s_a);
        assert!((zeta - 1.1528).abs() < 5e-4, "{zeta}");
        let (t1, t2) = check_exact_law(3.0, 293.15);
        assert!((t1 + t2 - t_l).abs() < 1e-12 * t_l, "{t1} + {t2} vs {t_l}");
        assert!((t1 * t2 / (u / s_a).powi(2) - 1.0).abs() < 1e-12);
        assert!(t1 > 2.0 * t2, "{t1} {t2}");
    }

    #[test]
    fn critically_damped_at_low_reynolds_keeping_s_a() {
        // 0.15 m/s and 2 m/s at 20 C (Re_lambda 16.6 and 51.4) and 2 m/s at
        // 500 C (25.1): T_L s_a/(2u') < 1, so no real pair has integral T_L
        // and acceleration rms s_a; the process keeps s_a with
        // T_1 = T_2 = u'/s_a and integral 2u'/s_a = T_L/zeta.
        for (v, t, zeta_want) in [
            (0.15, 293.15, 0.3522),
            (2.0, 293.15, 0.9864),
            (2.0, 773.15, 0.5158),
        ] {
            let (u, t_l, s_a) = pipe_point(v, t);
            let zeta = damping_ratio(u, t_l, s_a);
            assert!((zeta - zeta_want).abs() < 5e-4, "{v} m/s {t} K: {zeta}");
            // With T_L = c_T k/eps, zeta is a function of Re_lambda (and c_T):
            // (3/4) c_T a0^1/2 (Re_lambda/15^1/2)^1/2.
            let (nu, eps) = pipe_viscosity_dissipation(v, t);
            let re = taylor_reynolds(u, nu, eps);
            let by_re = 0.75 * 0.3 * ayala_a0(re).sqrt() * (re / 15f64.sqrt()).sqrt();
            assert!((zeta / by_re - 1.0).abs() < 1e-12, "{zeta} vs {by_re}");
            let (t1, t2) = check_exact_law(v, t);
            assert!(t1 == u / s_a && t2 == t1, "{t1} {t2}");
            assert!(((t1 + t2) / t_l - 1.0 / zeta).abs() < 1e-12);
        }
    }

    #[test]
    fn one_step_noise_is_the_sde_s() {
        // L L^T against the SDE's own one-step covariance
        // int_0^dt e^{A s} B B^T e^{A^T s} ds, B B^T = diag(0, 2 u'^2 alpha beta)
        // (Simpson, 2000 intervals), at the paper's dt = 5e-6 s (Taylor series
        // alone), T_2/10 and 3 T_1 (halved and doubled back). Where it does not
        // cancel (the two longer steps), S - phi S phi^T is the same Q: the
        // noise keeps the stationary law diag(u'^2, s_a^2).
        for (v, t) in [(3.0, 293.15), (0.15, 293.15)] {
            let (u, t_l, s_a) = pipe_point(v, t);
            let (t1, t2) = time_scales(u, t_l, s_a);
            let (alpha, beta) = (1.0 / t1 + 1.0 / t2, 1.0 / (t1 * t2));
            for dt in [5e-6, t2 / 10.0, 3.0 * t1] {
                let p = SecondOrder::new(u, (t1, t2), dt, 3);
                let l = p.chol;
                let q = [
                    [l[0][0] * l[0][0], l[0][0] * l[1][0]],
                    [l[1][0] * l[0][0], l[1][0] * l[1][0] + l[1][1] * l[1][1]],
                ];
                let noise = 2.0 * u * u * alpha * beta;
                let n = 2000;
                let mut want = [[0.0; 2]; 2];
                for k in 0..=n {
                    let w = if k == 0 || k == n {
                        1.0
                    } else if k % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    let e = expm2([[0.0, 1.0], [-beta, -alpha]], k as f64 * dt / n as f64);
                    for (i, row) in want.iter_mut().enumerate() {
                        for (j, x) in row.iter_mut().enumerate() {
                            *x += w * dt / (3.0 * n as f64) * e[i][1] * noise * e[j][1];
                        }
                    }
                }
                let s = stationary(&p, u);
                let kept = mul(
                    mul(p.phi, s),
                    [[p.phi[0][0], p.phi[1][0]], [p.phi[0][1], p.phi[1][1]]],
                );
                for i in 0..2 {
                    for j in 0..2 {
                        let scale = (want[i][i] * want[j][j]).sqrt();
                        assert!(
                            (q[i][j] - want[i][j]).abs() < 1e-9 * scale,
                            "{v} m/s dt = {dt}: Q{i}{j} {} vs {}",
                            q[i][j],
                            want[i][j]
                        );
                        if dt > 5e-6 {
                            let by_s = s[i][j] - kept[i][j];
                            assert!(
                                (by_s - want[i][j]).abs() < 1e-9 * scale,
                                "{v} m/s dt = {dt}: S - phi S phi^T {i}{j} {by_s} vs {}",
                                want[i][j]
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn sampled_series_has_sawfords_autocorrelation() {
        // 0.15 m/s at 20 C, critically damped with T = u'/s_a = 1.80 s;
        // 2e5 steps of T/10 (1100 integral times) from one seed, three
        // components. The autocovariance over u'^2 at each lag, and a's
        // variance over s_a^2, against the exact values within 4 of their
        // standard errors (Bartlett's for a Gaussian series,
        // (1/N) sum_m (rho_m^2 + rho_{m+k} rho_{m-k})), from the exact law.
        let (u, t_l, s_a) = pipe_point(0.15, 293.15);
        let (t1, t2) = time_scales(u, t_l, s_a);
        let dt = t1 / 10.0;
        let steps = 200_000usize;
        let mut p = SecondOrder::new(u, (t1, t2), dt, 11);
        let mut series: Vec<Vec<f64>> = (0..3).map(|_| Vec::with_capacity(steps)).collect();
        let mut accel_sq = 0.0;
        for step in 0..steps {
            let (v, a) = (p.velocity(), p.acceleration());
            for c in 0..3 {
                series[c].push(v[c]);
                accel_sq += a[c] * a[c];
            }
            p.advance(step as u64);
        }
        // rho_m of U and of a over 40 T (rho is then below 1e-15).
        let s = stationary(&p, u);
        let (mut c, mut rho_u, mut rho_a) = (s, Vec::new(), Vec::new());
        for _ in 0..400 {
            rho_u.push(c[0][0] / (u * u));
            rho_a.push(c[1][1] / (s_a * s_a));
            c = mul(p.phi, c);
        }
        let at = |rho: &[f64], m: i64| rho.get(m.unsigned_abs() as usize).copied().unwrap_or(0.0);
        let n = (3 * steps) as f64;
        let bartlett = |rho: &[f64], k: i64| {
            let sum: f64 = (-400..=400)
                .map(|m| at(rho, m).powi(2) + at(rho, m + k) * at(rho, m - k))
                .sum();
            (sum / n).sqrt()
        };
        let ratio_a = accel_sq / n / (s_a * s_a);
        let err_a = bartlett(&rho_a, 0);
        assert!(
            (ratio_a - 1.0).abs() < 4.0 * err_a,
            "<a^2>/s_a^2 = {ratio_a} +- {err_a}"
        );
        for k in [0usize, 2, 5, 10, 20, 40] {
            let cov: f64 = series
                .iter()
                .map(|x| {
                    x[..steps - k]
                        .iter()
                        .zip(&x[k..])
                        .map(|(a, b)| a * b)
                        .sum::<f64>()
                })
                .sum::<f64>()
                / (3 * (steps - k)) as f64;
            let r = cov / (u * u);
            let want = sawford(t1, t2, k as f64 * dt);
            let err = bartlett(&rho_u, k as i64);
            assert!(
                (r - want).abs() < 4.0 * err,
                "lag {k}: {r} vs {want} +- {err}"
            );
        }
    }
}
