//! The `correlated` fluid velocity: a gradient-matched periodic kinematic
//! field (docs/correlated.md sections 2-3). A box of about one Kolmogorov
//! length holds no resolved eddy, only a nearly linear flow with the velocity
//! gradient statistics of isotropic turbulence. A linear field is not periodic,
//! so the field folds that gradient into the lowest box harmonics: 13
//! wavevector directions in three shells, two polarisations perpendicular to
//! each (div u = 0 exactly), weighted so the gradient is isotropic with
//! <A_ij A_ij> = eps/nu.
//!
//! Each realisation is normalised so that its own box-mean gradient variance
//! is exactly eps/nu (docs/correlated.md section 3): the box mean of
//! A_ij A_ij does not change in time (each mode only turns at its own
//! frequency), so one scale factor at the draw makes it exact for the whole run
//! and removes the run-to-run scatter of the overall level. What is left
//! between realisations is the anisotropy of one draw.

use crate::fluid::box_acceleration::BoxAcceleration;
use crate::fluid::{seen_in_field, Drag, MergedParticle, ParticleView};
use crate::lanes::sin_cos_turns;
use crate::periodic::Vec3;
use crate::rng::{stream, Purpose};
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;
use wide::f64x4;

/// Integer wavevectors, one of each +-n pair, shell by shell.
pub const DIRECTIONS: [[i32; 3]; 13] = [
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 1, 0],
    [1, -1, 0],
    [1, 0, 1],
    [1, 0, -1],
    [0, 1, 1],
    [0, 1, -1],
    [1, 1, 1],
    [1, 1, -1],
    [1, -1, 1],
    [1, -1, -1],
];

/// Amplitude variance of one coefficient, in units of (eps/nu)/k0^2, for a
/// direction of squared length 1, 2, 3 (shells S1, S2, S3). These are the
/// weights 25/18 : 1 : 1 per direction that make the gradient isotropic; the
/// test `weights_give_isotropic_gradient` re-derives that to rounding.
const SHELL_VARIANCE: [f64; 3] = [5.0 / 102.0, 3.0 / 170.0, 1.0 / 85.0];

/// Default c_A in the frequency scale s_w = sqrt(pi/2) / (c_A tau_eta).
pub const DEFAULT_TIME_COEFFICIENT: f64 = 2.0;

/// One wavevector direction: its two polarisations with their cosine and sine
/// amplitudes (m/s) and fixed angular frequencies (1/s).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mode {
    n: [i32; 3],
    pol: [Vec3; 2],
    a: [f64; 2],
    b: [f64; 2],
    w: [f64; 2],
}

/// One realisation of the field for a box of edge L.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrelatedField {
    /// k0 = 2 pi / L, 1/m.
    k0: f64,
    modes: Vec<Mode>,
}

/// What the field looks like at one time: for each direction n,
/// u = sum_n c_n cos(k_n . x) + s_n sin(k_n . x). Built once a step.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldAt {
    k0: f64,
    n: [[i32; 3]; 13],
    c: [Vec3; 13],
    s: [Vec3; 13],
    /// c and s with each component in all four lanes, for the four-lane sum
    /// (read from memory rather than broadcast once per batch).
    c_lanes: [[f64x4; 3]; 13],
    s_lanes: [[f64x4; 3]; 13],
}

/// The settings of the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldSpec {
    pub edge_m: f64,
    /// eps/nu, the target <A_ij A_ij>, 1/s^2.
    pub gradient_variance: f64,
    pub kolmogorov_time_s: f64,
    /// c_A: the frequency time scale is c_A tau_eta.
    pub time_coefficient: f64,
    /// Multiplies every amplitude (1 = the turbulence of the case, 0 = no field).
    pub scale: f64,
}

/// Two unit vectors perpendicular to n and to each other.
fn polarisations(n: [i32; 3]) -> [Vec3; 2] {
    let k = Vec3::new(n[0] as f64, n[1] as f64, n[2] as f64).normalize();
    // Any fixed choice will do: the amplitudes are isotropic in the plane.
    let helper = if k.z.abs() < 0.9 {
        Vec3::new(0.0, 0.0, 1.0)
    } else {
        Vec3::new(1.0, 0.0, 0.0)
    };
    let e1 = k.cross(&helper).normalize();
    let e2 = k.cross(&e1);
    [e1, e2]
}

fn length_sq(n: [i32; 3]) -> i32 {
    n[0] * n[0] + n[1] * n[1] + n[2] * n[2]
}

impl CorrelatedField {
    /// Draws the realisation of a run from its seed: amplitudes
    /// a, b ~ N(0, s_n^2) and frequencies w ~ N(0, s_w^2), then the
    /// normalisation to <A_ij A_ij> = scale^2 eps/nu exactly.
    pub fn draw(spec: &FieldSpec, seed: u64) -> CorrelatedField {
        let k0 = 2.0 * PI / spec.edge_m;
        let s_w = (PI / 2.0).sqrt() / (spec.time_coefficient * spec.kolmogorov_time_s);
        let mut rng = stream(seed, Purpose::CorrelatedField, 0, 0);
        let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut modes: Vec<Mode> = DIRECTIONS
            .iter()
            .map(|&n| {
                let s = (SHELL_VARIANCE[(length_sq(n) - 1) as usize] * spec.gradient_variance)
                    .sqrt()
                    / k0;
                let mut m = Mode {
                    n,
                    pol: polarisations(n),
                    a: [0.0; 2],
                    b: [0.0; 2],
                    w: [0.0; 2],
                };
                for p in 0..2 {
                    m.a[p] = s * normal();
                    m.b[p] = s * normal();
                    m.w[p] = s_w * normal();
                }
                m
            })
            .collect();
        let mut field = CorrelatedField {
            k0,
            modes: Vec::new(),
        };
        std::mem::swap(&mut field.modes, &mut modes);
        let measured = field.gradient_variance();
        let factor = spec.scale * (spec.gradient_variance / measured).sqrt();
        for m in &mut field.modes {
            for p in 0..2 {
                m.a[p] *= factor;
                m.b[p] *= factor;
            }
        }
        field
    }

    /// A field of the given directions only, each with the given coefficient
    /// variance (in units of (eps/nu)/k0^2 = 1/k0^2 here), drawn without
    /// normalisation: lets tests show what other weights would do.
    #[cfg(test)]
    fn with_weights(edge: f64, weights: &[([i32; 3], f64)], seed: u64) -> CorrelatedField {
        let k0 = 2.0 * PI / edge;
        let mut rng = stream(seed, Purpose::CorrelatedField, 1, 0);
        let modes = weights
            .iter()
            .map(|&(n, var)| {
                let s = var.sqrt() / k0;
                let mut draw = || -> f64 {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    s * z
                };
                Mode {
                    n,
                    pol: polarisations(n),
                    a: [draw(), draw()],
                    b: [draw(), draw()],
                    w: [0.0; 2],
                }
            })
            .collect();
        CorrelatedField { k0, modes }
    }

    pub fn mode_count(&self) -> usize {
        self.modes.len()
    }

    /// Box mean of A_ij A_ij, 1/s^2; the same at every time.
    pub fn gradient_variance(&self) -> f64 {
        self.modes
            .iter()
            .map(|m| {
                let k2 = self.k0 * self.k0 * length_sq(m.n) as f64;
                0.5 * k2
                    * (0..2)
                        .map(|p| m.a[p] * m.a[p] + m.b[p] * m.b[p])
                        .sum::<f64>()
            })
            .sum()
    }

    /// rms of |u_f| over the box, m/s; the same at every time.
    pub fn rms_velocity(&self) -> f64 {
        self.modes
            .iter()
            .map(|m| {
                0.5 * (0..2)
                    .map(|p| m.a[p] * m.a[p] + m.b[p] * m.b[p])
                    .sum::<f64>()
            })
            .sum::<f64>()
            .sqrt()
    }

    /// The field at time t (s since the start of the run).
    pub fn at(&self, t: f64) -> FieldAt {
        let mut f = FieldAt {
            k0: self.k0,
            n: DIRECTIONS,
            c: [Vec3::zeros(); 13],
            s: [Vec3::zeros(); 13],
            c_lanes: [[f64x4::ZERO; 3]; 13],
            s_lanes: [[f64x4::ZERO; 3]; 13],
        };
        for m in &self.modes {
            // Each mode in its direction's slot: the phases are those of DIRECTIONS.
            let k = DIRECTIONS
                .iter()
                .position(|d| *d == m.n)
                .expect("modes are box directions");
            for p in 0..2 {
                let (sw, cw) = (m.w[p] * t).sin_cos();
                // a cos(th + wt) + b sin(th + wt) = cos th (a cw + b sw) + sin th (b cw - a sw)
                f.c[k] += m.pol[p] * (m.a[p] * cw + m.b[p] * sw);
                f.s[k] += m.pol[p] * (m.b[p] * cw - m.a[p] * sw);
            }
        }
        f.c_lanes = f.c.map(|c| [0, 1, 2].map(|i| f64x4::splat(c[i])));
        f.s_lanes = f.s.map(|s| [0, 1, 2].map(|i| f64x4::splat(s[i])));
        f
    }
}

/// Four positions as three lanes of coordinates.
#[inline(always)]
fn coordinates(x: &[Vec3; 4]) -> [f64x4; 3] {
    [0, 1, 2].map(|i| f64x4::from([x[0][i], x[1][i], x[2][i], x[3][i]]))
}

/// cos and sin of k_n . x for the thirteen DIRECTIONS, in their order, for
/// four positions: three sin/cos pairs and nine complex products (no branch
/// per direction).
#[inline(always)]
fn phases(k0: f64, x: &[Vec3; 4]) -> [(f64x4, f64x4); 13] {
    let turns = f64x4::splat(k0 / std::f64::consts::TAU);
    let [ex, ey, ez] = coordinates(x).map(|xi| {
        let (s, c) = sin_cos_turns(turns * xi);
        (c, s)
    });
    let mul = |p: (f64x4, f64x4), q: (f64x4, f64x4)| (p.0 * q.0 - p.1 * q.1, p.0 * q.1 + p.1 * q.0);
    let conj = |p: (f64x4, f64x4)| (p.0, -p.1);
    let (xy, x_y) = (mul(ex, ey), mul(ex, conj(ey)));
    [
        ex,
        ey,
        ez,
        xy,
        x_y,
        mul(ex, ez),
        mul(ex, conj(ez)),
        mul(ey, ez),
        mul(ey, conj(ez)),
        mul(xy, ez),
        mul(xy, conj(ez)),
        mul(x_y, ez),
        mul(x_y, conj(ez)),
    ]
}

/// Lane `k` of each of three coordinate lanes, as a vector.
#[inline(always)]
fn lane(u: &[f64x4; 3], k: usize) -> Vec3 {
    Vec3::new(
        u[0].as_array_ref()[k],
        u[1].as_array_ref()[k],
        u[2].as_array_ref()[k],
    )
}

impl FieldAt {
    /// u_f at four positions (m/s), as three coordinate lanes. A position's
    /// velocity is the same to the bit whichever lane and batch it is in.
    #[inline]
    fn velocity_lanes(&self, x: &[Vec3; 4]) -> [f64x4; 3] {
        let ph = phases(self.k0, x);
        let mut u = [f64x4::ZERO; 3];
        for ((c, s), (cos, sin)) in self.c_lanes.iter().zip(&self.s_lanes).zip(ph) {
            for i in 0..3 {
                u[i] += c[i] * cos + s[i] * sin;
            }
        }
        u
    }

    /// u_f(x), m/s.
    pub fn velocity(&self, x: &Vec3) -> Vec3 {
        lane(&self.velocity_lanes(&[*x; 4]), 0)
    }

    /// The velocity gradient A_ij = du_i/dx_j at x, 1/s.
    pub fn gradient(&self, x: &Vec3) -> nalgebra::Matrix3<f64> {
        let ph = phases(self.k0, &[*x; 4]).map(|(c, s)| (c.as_array_ref()[0], s.as_array_ref()[0]));
        let mut a = nalgebra::Matrix3::zeros();
        for (((n, c), s), (cos, sin)) in self.n.iter().zip(&self.c).zip(&self.s).zip(ph) {
            let kv = Vec3::new(n[0] as f64, n[1] as f64, n[2] as f64) * self.k0;
            a += (s * cos - c * sin) * kv.transpose();
        }
        a
    }

    /// A bound on the velocity gradient's operator norm anywhere in the box,
    /// 1/s: |u_f(x + r) - u_f(x)| <= bound |r| for every x and r. A mode
    /// contributes (s cos - c sin) k^T, whose norm is |k| times the length of
    /// s cos - c sin, at most the largest singular value of the 3 x 2 matrix
    /// [c s]; the sum over modes bounds their sum (with 1e-12 of itself to
    /// spare for rounding).
    pub fn gradient_bound(&self) -> f64 {
        let sum: f64 = (0..13)
            .map(|k| {
                let (c, s) = (self.c[k], self.s[k]);
                let (p, q, r) = (c.norm_squared(), s.norm_squared(), c.dot(&s));
                let largest = 0.5 * (p + q) + (0.25 * (p - q) * (p - q) + r * r).sqrt();
                let n = self.n[k];
                self.k0 * (length_sq(n) as f64).sqrt() * largest.sqrt()
            })
            .sum();
        sum * (1.0 + 1e-12)
    }

    /// Box mean of A_ij A_lm (exact: distinct wavevectors do not mix), 1/s^2.
    pub fn box_mean_gradient_product(&self, i: usize, j: usize, l: usize, m: usize) -> f64 {
        (0..13)
            .map(|k| {
                let n = self.n[k];
                self.k0
                    * self.k0
                    * (n[j] * n[m]) as f64
                    * 0.5
                    * (self.c[k][i] * self.c[k][l] + self.s[k][i] * self.s[k][l])
            })
            .sum()
    }

    /// Box mean of ((u(x + r) - u(x)) . r/|r|)^2 (exact), m^2/s^2.
    pub fn box_mean_longitudinal_structure(&self, r: &Vec3) -> f64 {
        let e = r.normalize();
        (0..13)
            .map(|k| {
                let n = self.n[k];
                let kr = self.k0 * (n[0] as f64 * r.x + n[1] as f64 * r.y + n[2] as f64 * r.z);
                (self.c[k].dot(&e).powi(2) + self.s[k].dot(&e).powi(2)) * (1.0 - kr.cos())
            })
            .sum()
    }
}

/// The `correlated` motion model: particles respond to the field at their
/// own position in the frame of the box, which accelerates uniformly
/// (docs/correlated.md sections 4-5): dv/dt = (u_f(x, t) - v)/tau_p - a_b(t),
/// i.e. they relax toward u_s = u_f - tau_p a_b. No per-particle state.
#[derive(Debug, Clone)]
pub struct Correlated {
    /// u' of the case, m/s (for the kinetic-theory reference only).
    pub u_rms: f64,
    field: CorrelatedField,
    accel: BoxAcceleration,
    /// `motion.tracer`: particles move with the fluid exactly (v = u_f).
    tracer: bool,
    drag: Drag,
    /// eps/nu of the case, 1/s^2.
    target_gradient_variance: f64,
    /// The field and a_b of the current step.
    now: FieldAt,
    accel_now: Vec3,
}

/// What `summary.json` reports of the field (`motion.field`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FieldReport {
    pub modes: usize,
    /// Measured box mean of A_ij A_ij of this realisation, over eps/nu.
    pub gradient_variance_ratio: f64,
    /// rms of |u_f| over the box, m/s.
    pub rms_velocity_m_s: f64,
    /// rms of |a_b|, m/s^2 (stationary law, or |a_b| when fixed).
    pub box_acceleration_rms_m_s2: f64,
}

impl Correlated {
    pub fn new(
        spec: &FieldSpec,
        seed: u64,
        accel: BoxAcceleration,
        tracer: bool,
        drag: Drag,
        u_rms: f64,
    ) -> Correlated {
        let field = CorrelatedField::draw(spec, seed);
        Correlated {
            u_rms,
            now: field.at(0.0),
            accel_now: accel.current(),
            field,
            accel,
            tracer,
            drag,
            target_gradient_variance: spec.gradient_variance,
        }
    }

    pub fn report(&self) -> FieldReport {
        FieldReport {
            modes: self.field.mode_count(),
            gradient_variance_ratio: self.field.gradient_variance() / self.target_gradient_variance,
            rms_velocity_m_s: self.field.rms_velocity(),
            box_acceleration_rms_m_s2: self.accel.rms(),
        }
    }

    /// What a particle of diameter d with velocity v at x relaxes toward now,
    /// and its relaxation time (drag acts on the slip u_f - v; a_b is the
    /// frame's inertial force).
    fn toward(&self, x: &Vec3, v: &Vec3, d: f64) -> (Vec3, f64) {
        let (us, tau) = self.toward_lanes(&[*x; 4], &[*v; 4], &[d; 4]);
        (us[0], tau[0])
    }

    /// `toward` for four particles at once, each lane to the bit what
    /// `toward` gives that particle.
    #[inline]
    fn toward_lanes(&self, x: &[Vec3; 4], v: &[Vec3; 4], d: &[f64; 4]) -> ([Vec3; 4], [f64; 4]) {
        let uf = self.now.velocity_lanes(x);
        if self.tracer {
            return ([0, 1, 2, 3].map(|k| lane(&uf, k)), [f64::INFINITY; 4]);
        }
        let vl = coordinates(v);
        let w = [0, 1, 2].map(|i| uf[i] - vl[i]);
        let slip = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let tau = self.drag.taus(f64x4::from(*d), slip);
        let us = [0, 1, 2].map(|i| uf[i] - f64x4::splat(self.accel_now[i]) * tau);
        ([0, 1, 2, 3].map(|k| lane(&us, k)), tau.to_array())
    }

    /// v(0) = u_s(0) (docs/correlated.md section 5); tracers v(0) = u_f.
    pub fn initial(&self, p: ParticleView, vel: &mut [Vec3], us: &mut [Vec3]) {
        us.par_iter_mut()
            .zip(vel.par_iter_mut())
            .zip(p.pos.par_iter().zip(p.diameter.par_iter()))
            .for_each(|((us, vel), (x, &d))| {
                let uf = self.now.velocity(x);
                // At rest relative to u_s the slip is tau_p |a_b|: one fixed-point pass.
                let tau0 = self.drag.tau(d, 0.0);
                let tau = self.drag.tau(d, tau0 * self.accel_now.norm());
                *us = if self.tracer {
                    uf
                } else {
                    uf - self.accel_now * tau
                };
                *vel = *us;
            });
    }

    /// The field and a_b at the start of the step, each particle's u_s and
    /// tau_p there; then a_b moves on to the next step.
    pub fn seen(
        &mut self,
        step: u64,
        time: f64,
        p: ParticleView,
        vel: &mut [Vec3],
        us: &mut [Vec3],
        tau: &mut [f64],
    ) {
        self.now = self.field.at(time);
        self.accel_now = self.accel.current();
        let model = &*self;
        seen_in_field(p, vel, us, tau, model.tracer, |x, v, d| {
            model.toward_lanes(x, v, d)
        });
        self.accel.advance(step);
    }

    /// The state that evolves over a run (the field itself is fixed by the seed).
    pub fn state(&self) -> Vec<f64> {
        self.accel.state()
    }

    pub fn restore(&mut self, s: &[f64]) -> Result<(), String> {
        self.accel.restore(s)?;
        self.accel_now = self.accel.current();
        Ok(())
    }

    /// The field's gradient bound this step (1/s) and the frame acceleration
    /// in u_s = u_f - tau_p a_b (m/s^2; tracers follow u_f itself).
    pub fn shared_flow(&self) -> (f64, Vec3) {
        let a = if self.tracer {
            Vec3::zeros()
        } else {
            self.accel_now
        };
        (self.now.gradient_bound(), a)
    }

    /// A merged particle simply sees the field where it is.
    pub fn merged(&self, m: &MergedParticle) -> (Vec3, f64) {
        self.toward(&m.position, &m.velocity, m.diameter_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    /// The baseline of docs/correlated.md: eps = 0.031268, nu = 1.50607e-5.
    fn baseline(seed: u64) -> (FieldSpec, CorrelatedField) {
        let spec = FieldSpec {
            edge_m: 1e-3,
            gradient_variance: 0.031268 / 1.50607e-5,
            kolmogorov_time_s: (1.50607e-5f64 / 0.031268).sqrt(),
            time_coefficient: DEFAULT_TIME_COEFFICIENT,
            scale: 1.0,
        };
        (spec, CorrelatedField::draw(&spec, seed))
    }

    /// The ensemble mean of <A_ij A_lm> for given weights, exactly:
    /// sum_n k_j k_m s_n^2 (d_il - k_i k_l / k^2) (two polarisations, each
    /// with <a^2 + b^2>/2 = s_n^2), in units of eps/nu.
    fn expected_gradient_tensor(weights: &[([i32; 3], f64)]) -> [[[[f64; 3]; 3]; 3]; 3] {
        let mut t = [[[[0.0; 3]; 3]; 3]; 3];
        for &(n, var) in weights {
            let k = n.map(|c| c as f64);
            let k2 = length_sq(n) as f64;
            for i in 0..3 {
                for j in 0..3 {
                    for l in 0..3 {
                        for m in 0..3 {
                            let proj = if i == l { 1.0 } else { 0.0 } - k[i] * k[l] / k2;
                            t[i][j][l][m] += k[j] * k[m] * var * proj;
                        }
                    }
                }
            }
        }
        t
    }

    fn isotropic(i: usize, j: usize, l: usize, m: usize) -> f64 {
        let d = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
        (4.0 * d(i, l) * d(j, m) - d(i, j) * d(l, m) - d(i, m) * d(j, l)) / 30.0
    }

    fn shell_weights() -> Vec<([i32; 3], f64)> {
        DIRECTIONS
            .iter()
            .map(|&n| (n, SHELL_VARIANCE[(length_sq(n) - 1) as usize]))
            .collect()
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // index notation of the tensor
    fn weights_give_isotropic_gradient() {
        // docs/correlated.md section 2: <A_ij A_lm> = (eps/(30 nu)) (4 d_il d_jm - d_ij d_lm - d_im d_jl).
        let t = expected_gradient_tensor(&shell_weights());
        for i in 0..3 {
            for j in 0..3 {
                for l in 0..3 {
                    for m in 0..3 {
                        let want = isotropic(i, j, l, m);
                        assert!(
                            (t[i][j][l][m] - want).abs() < 1e-14,
                            "{i}{j}{l}{m}: {} vs {want}",
                            t[i][j][l][m]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn shell_one_alone_fails() {
        // Guards the weights: the three axis modes, scaled to the right total,
        // have no longitudinal gradient at all.
        let w: Vec<_> = DIRECTIONS[..3].iter().map(|&n| (n, 1.0 / 6.0)).collect();
        let t = expected_gradient_tensor(&w);
        let total: f64 = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| t[i][j][i][j])
            .sum();
        assert!((total - 1.0).abs() < 1e-14);
        assert_eq!(t[0][0][0][0], 0.0);
        assert!((isotropic(0, 0, 0, 0) - 1.0 / 15.0).abs() < 1e-15);
        // The same failure in a realisation: du1/dx1 vanishes everywhere.
        let f = CorrelatedField::with_weights(1e-3, &w, 3).at(0.0);
        let mut rng = stream(9, Purpose::Placement, 0, 0);
        for _ in 0..100 {
            let x = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * 1e-3;
            let a = f.gradient(&x);
            assert!(a[(0, 0)].abs() < 1e-12 * a.norm(), "{a}");
        }
    }

    #[test]
    fn realisation_is_normalised_and_repeatable() {
        let (spec, f) = baseline(1);
        assert_eq!(f.mode_count(), 13);
        assert!((f.gradient_variance() / spec.gradient_variance - 1.0).abs() < 1e-12);
        assert_eq!(f, baseline(1).1);
        assert_ne!(f, baseline(2).1);
        // The box mean is the same later: each mode only turns.
        let later = f.at(0.3);
        let trace: f64 = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| later.box_mean_gradient_product(i, j, i, j))
            .sum();
        assert!((trace / spec.gradient_variance - 1.0).abs() < 1e-12);
        let off = CorrelatedField::draw(&FieldSpec { scale: 0.0, ..spec }, 1);
        assert_eq!(
            off.at(0.1).velocity(&Vec3::new(1e-4, 2e-4, 3e-4)),
            Vec3::zeros()
        );
    }

    #[test]
    fn sampled_field_matches_its_box_means_and_is_divergence_free() {
        let (spec, f) = baseline(5);
        let at = f.at(0.01);
        let mut rng = stream(2, Purpose::Placement, 0, 0);
        let (mut u2, mut a2) = (0.0, 0.0);
        let samples = 20000;
        let g = spec.gradient_variance.sqrt();
        for _ in 0..samples {
            let x = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * spec.edge_m;
            let a = at.gradient(&x);
            assert!(a.trace().abs() < 1e-12 * g, "div u = {}", a.trace());
            // The gradient is the derivative of the velocity (central differences).
            let h = 1e-7;
            for j in 0..3 {
                let mut dx = Vec3::zeros();
                dx[j] = h;
                let fd = (at.velocity(&(x + dx)) - at.velocity(&(x - dx))) / (2.0 * h);
                for i in 0..3 {
                    assert!((fd[i] - a[(i, j)]).abs() < 1e-6 * g, "{i}{j}");
                }
            }
            u2 += at.velocity(&x).norm_squared();
            a2 += a.norm_squared();
        }
        // Sampling error of a mean of 2e4 points: a few percent.
        let (u2, a2) = (u2 / samples as f64, a2 / samples as f64);
        assert!((u2.sqrt() / f.rms_velocity() - 1.0).abs() < 0.03, "{u2}");
        assert!((a2 / spec.gradient_variance - 1.0).abs() < 0.05, "{a2}");
        // Periodic: exact box harmonics.
        let x = Vec3::new(1e-4, 7e-4, 3e-4);
        let shifted = x + Vec3::new(spec.edge_m, -spec.edge_m, 2.0 * spec.edge_m);
        assert!((at.velocity(&x) - at.velocity(&shifted)).norm() < 1e-12);
    }

    #[test]
    fn rms_velocity_at_baseline() {
        // docs/correlated.md section 3: (0.6 eps/nu)^1/2 / k0 = 5.6 mm/s.
        let (spec, f) = baseline(1);
        let want = (0.6 * spec.gradient_variance).sqrt() * spec.edge_m / (2.0 * PI);
        assert!((want - 5.55e-3).abs() < 1e-4, "{want}");
        // One realisation differs from the ensemble by its anisotropy only.
        assert!((f.rms_velocity() / want - 1.0).abs() < 0.5);
    }

    #[test]
    fn gradient_statistics_over_realisations() {
        // docs/correlated.md section 6: over realisations, <A11^2> : <A12^2> :
        // <A11 A22> = 1 : 2 : -1/2 of eps/(15 nu) within 2 %, and <A_ij A_ij>
        // = eps/nu within 1 %. Every equivalent component pair is averaged.
        let realisations = 20000;
        let (mut long, mut trans, mut cross) = (0.0, 0.0, 0.0);
        for seed in 0..realisations {
            let (spec, f) = baseline(seed);
            let at = f.at(0.0);
            let unit = spec.gradient_variance / 15.0;
            for i in 0..3 {
                long += at.box_mean_gradient_product(i, i, i, i) / unit / 3.0;
                for j in 0..3 {
                    if i != j {
                        trans += at.box_mean_gradient_product(i, j, i, j) / unit / 6.0;
                        cross += at.box_mean_gradient_product(i, i, j, j) / unit / 6.0;
                    }
                }
            }
        }
        let r = realisations as f64;
        let (long, trans, cross) = (long / r, trans / r, cross / r);
        assert!((long - 1.0).abs() < 0.02, "A11^2: {long}");
        assert!((trans - 2.0).abs() < 0.04, "A12^2: {trans}");
        assert!((cross + 0.5).abs() < 0.01, "A11 A22: {cross}");
        // Trace: 3 long + 6 trans = 15 units.
        assert!(((3.0 * long + 6.0 * trans) / 15.0 - 1.0).abs() < 0.01);
    }

    #[test]
    fn structure_function_at_small_separations() {
        // docs/correlated.md section 6: D_LL(r) = eps r^2 / (15 nu) within 1 %
        // at r = 5-20 um, over realisations and the three axes.
        let realisations = 20000;
        for r in [5e-6, 10e-6, 20e-6] {
            let mut sum = 0.0;
            for seed in 0..realisations {
                let (spec, f) = baseline(seed);
                let at = f.at(0.0);
                for axis in 0..3 {
                    let mut v = Vec3::zeros();
                    v[axis] = r;
                    sum += at.box_mean_longitudinal_structure(&v)
                        / (spec.gradient_variance * r * r / 15.0);
                }
            }
            let ratio = sum / (3 * realisations) as f64;
            assert!((ratio - 1.0).abs() < 0.01, "r = {r}: {ratio}");
        }
    }

    #[test]
    fn gradient_bound_holds_and_is_not_loose() {
        // The largest gradient norm found at 20,000 random points of each of
        // 20 realisations is within the bound, and the bound within a small
        // factor of it (the pair search's cells grow with it): at the
        // baseline the bound is 190-220 /s, the largest found 58-77 /s, the
        // rms (eps/nu)^1/2 46 /s.
        let mut rng = stream(5, Purpose::Placement, 0, 0);
        let (mut worst, mut loosest): (f64, f64) = (0.0, 0.0);
        for seed in 0..20 {
            let (spec, f) = baseline(seed);
            let at = f.at(0.01 * seed as f64);
            let bound = at.gradient_bound();
            let mut largest: f64 = 0.0;
            for _ in 0..20000 {
                let x = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * spec.edge_m;
                let norm = at.gradient(&x).singular_values().max();
                largest = largest.max(norm);
            }
            worst = worst.max(largest / bound);
            loosest = loosest.max(bound / largest);
        }
        assert!(worst <= 1.0, "{worst}");
        assert!(loosest < 4.0, "{loosest}");
    }

    #[test]
    fn sampled_structure_function_matches_box_mean() {
        // The exact box mean agrees with sampling the field at random point pairs.
        let (_, f) = baseline(7);
        let at = f.at(0.002);
        let r = Vec3::new(0.0, 1e-5, 0.0);
        let mut rng = stream(3, Purpose::Placement, 0, 0);
        let n = 40000;
        let mut sum = 0.0;
        for _ in 0..n {
            let x = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * 1e-3;
            sum += (at.velocity(&(x + r)) - at.velocity(&x)).y.powi(2);
        }
        let exact = at.box_mean_longitudinal_structure(&r);
        assert!(
            (sum / n as f64 / exact - 1.0).abs() < 0.05,
            "{} vs {exact}",
            sum / n as f64
        );
    }
}
