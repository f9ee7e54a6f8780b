//! The incompressible Navier-Stokes equations in the periodic cube,
//! pseudo-spectral (docs/dns.md sections 2-3): the rotational form
//! du/dt = P[u x w] + nu lap u + f, w = curl u, P the projection onto
//! divergence-free fields (it removes the pressure), the product u x w taken
//! on the grid and dealiased by the 2/3 rule (every |n_i| > (N-1)/3
//! dropped), viscosity by the exact integrating factor exp(-nu k^2 t), time
//! by Heun's second-order Runge-Kutta on the integrating-factor form.
//!
//! Sums over modes are taken in the fixed partition of the spectral rows
//! (one partial per jy) and added in order, so every number is the same for
//! any thread count.

use super::fft::Fft3;
use super::forcing::Forcing;
use rayon::prelude::*;
use realfft::num_complex::Complex64;
use std::f64::consts::TAU;

/// The three components of a spectral field.
pub type Spectral = [Vec<Complex64>; 3];

/// Wavenumbers and dealiasing of an N^3 grid with box edge L.
#[derive(Debug, Clone)]
pub struct Grid {
    pub n: usize,
    /// N/2 + 1.
    pub m: usize,
    pub edge_m: f64,
    /// 2 pi / L, 1/m.
    pub k0: f64,
    /// The largest kept integer wavenumber per direction, (N-1)/3.
    pub kept: i64,
}

impl Grid {
    pub fn new(n: usize, edge_m: f64) -> Grid {
        Grid {
            n,
            m: n / 2 + 1,
            edge_m,
            k0: TAU / edge_m,
            kept: (n as i64 - 1) / 3,
        }
    }

    /// The integer wavevector of spectral index (jy, kz, jx).
    pub fn wavevector(&self, jy: usize, kz: usize, jx: usize) -> [i64; 3] {
        let wrap = |j: usize| {
            let j = j as i64;
            if j > self.n as i64 / 2 {
                j - self.n as i64
            } else {
                j
            }
        };
        [wrap(jx), wrap(jy), kz as i64]
    }

    /// Whether a mode survives the 2/3 rule.
    pub fn kept(&self, n: [i64; 3]) -> bool {
        n.iter().all(|c| c.abs() <= self.kept)
    }

    /// How often a half-spectrum slot counts in a sum over the full
    /// spectrum: once on the kz = 0 and kz = N/2 planes, twice elsewhere
    /// (the slot and its conjugate).
    pub fn weight(&self, kz: usize) -> f64 {
        if kz == 0 || kz == self.n / 2 {
            1.0
        } else {
            2.0
        }
    }

    /// k_max = (N-1)/3 k0, the largest resolved wavenumber per direction, 1/m.
    pub fn k_max(&self) -> f64 {
        self.kept as f64 * self.k0
    }
}

/// Sum over the full spectrum of g(n, weight-free slot value), in the fixed
/// row partition: `partials` holds one sum per jy.
pub fn spectral_sum<F>(grid: &Grid, partials: &mut [f64], f: F) -> f64
where
    F: Fn([i64; 3], usize) -> f64 + Sync,
{
    let (n, m) = (grid.n, grid.m);
    partials.par_iter_mut().enumerate().for_each(|(jy, p)| {
        let mut s = 0.0;
        for kz in 0..m {
            let w = grid.weight(kz);
            for jx in 0..n {
                s += w * f(grid.wavevector(jy, kz, jx), (jy * m + kz) * n + jx);
            }
        }
        *p = s;
    });
    partials.iter().sum()
}

/// Work arrays of one right-hand side.
#[derive(Debug, Clone)]
struct Work {
    w_hat: Spectral,
    u: [Vec<f64>; 3],
    w: [Vec<f64>; 3],
    partials: Vec<f64>,
}

/// The state of the flow and its solver.
#[derive(Debug, Clone)]
pub struct Solver {
    pub grid: Grid,
    /// Kinematic viscosity, m^2/s.
    pub nu: f64,
    pub forcing: Forcing,
    /// Velocity coefficients, u(x) = sum_k u_hat_k exp(i k.x), m/s.
    pub u_hat: Spectral,
    /// Time since the field began, s.
    pub time: f64,
    /// The power the forcing put in over the last step, m^2/s^3: the
    /// forcing of that step on the mean of the field at its two ends.
    pub step_power: f64,
    fft: Fft3,
    stage: Spectral,
    rhs: Spectral,
    work: Work,
}

fn zeros(len: usize) -> Spectral {
    std::array::from_fn(|_| vec![Complex64::new(0.0, 0.0); len])
}

impl Solver {
    /// A solver holding `u_hat` (a divergence-free field in the kept modes).
    pub fn new(grid: Grid, nu: f64, forcing: Forcing, u_hat: Spectral) -> Solver {
        let fft = Fft3::new(grid.n);
        let len = fft.spectral_len();
        let cells = grid.n * grid.n * grid.n;
        assert!(u_hat.iter().all(|c| c.len() == len));
        Solver {
            work: Work {
                w_hat: zeros(len),
                u: std::array::from_fn(|_| vec![0.0; cells]),
                w: std::array::from_fn(|_| vec![0.0; cells]),
                partials: vec![0.0; grid.n],
            },
            stage: zeros(len),
            rhs: zeros(len),
            grid,
            nu,
            forcing,
            u_hat,
            time: 0.0,
            step_power: 0.0,
            fft,
        }
    }

    /// A zero field of the grid's size.
    pub fn zero_field(grid: &Grid) -> Spectral {
        zeros(grid.n * grid.n * grid.m)
    }

    /// The spectrum of a real physical field (each component N^3, layout of `Fft3`).
    pub fn transform(&mut self, u: &[Vec<f64>; 3]) -> Spectral {
        let mut c = zeros(self.fft.spectral_len());
        for (ui, ci) in u.iter().zip(c.iter_mut()) {
            self.fft.forward(ui, ci);
        }
        c
    }

    /// The velocity on the grid, into `u` (three N^3 arrays).
    pub fn velocity_on_grid(&mut self, u: &mut [Vec<f64>; 3]) {
        for (c, ui) in self.u_hat.iter().zip(u.iter_mut()) {
            self.fft.inverse(c, ui);
        }
    }

    /// Removes the divergence and the dealiased modes of `c` in place.
    pub fn project(grid: &Grid, c: &mut Spectral) {
        Solver::solenoidal(grid, c, true);
    }

    /// Removes the divergent part k (k . c_k)/|k|^2 of every mode k != 0 of
    /// `c` in place, and nothing else (the mean, k = 0, and the dealiased
    /// modes stay as they are; `project` zeroes them).
    pub fn remove_divergence(grid: &Grid, c: &mut Spectral) {
        Solver::solenoidal(grid, c, false);
    }

    /// The divergence-free part of every mode k != 0 of `c`, in place; with
    /// `dealias` the mean and the dealiased modes are zeroed too.
    fn solenoidal(grid: &Grid, c: &mut Spectral, dealias: bool) {
        let (n, m) = (grid.n, grid.m);
        let [cx, cy, cz] = c;
        cx.par_chunks_mut(m * n)
            .zip(cy.par_chunks_mut(m * n))
            .zip(cz.par_chunks_mut(m * n))
            .enumerate()
            .for_each(|(jy, ((cx, cy), cz))| {
                for kz in 0..m {
                    for jx in 0..n {
                        let i = kz * n + jx;
                        let k = grid.wavevector(jy, kz, jx);
                        let k2 = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]) as f64;
                        if dealias && (!grid.kept(k) || k2 == 0.0) {
                            let zero = Complex64::new(0.0, 0.0);
                            (cx[i], cy[i], cz[i]) = (zero, zero, zero);
                            continue;
                        }
                        if k2 == 0.0 {
                            continue;
                        }
                        let (kx, ky, kzf) = (k[0] as f64, k[1] as f64, k[2] as f64);
                        let div = (cx[i] * kx + cy[i] * ky + cz[i] * kzf) / k2;
                        cx[i] -= div * kx;
                        cy[i] -= div * ky;
                        cz[i] -= div * kzf;
                    }
                }
            });
    }

    /// Makes the kz = 0 and kz = N/2 planes of `c` Hermitian in place:
    /// slot (jy, jx) and its partner (-jy, -jx) become the conjugates of
    /// their mean (u_k + conj u_-k)/2, a self-partnered slot real. The real
    /// field of the inverse transform is what these planes' Hermitian part
    /// gives; their anti-Hermitian part, (u_k - conj u_-k)/2, is no velocity
    /// anywhere, and the fixed-power forcing (f = P/S u) would feed it
    /// unseen: rounding seeds it, nothing nonlinear acts on it, and it grows
    /// as exp(2 (P/S - nu k^2) t) until it holds most of S and the forcing of
    /// the real flow fades (docs/dns.md section 3).
    pub fn make_hermitian(grid: &Grid, c: &mut Spectral) {
        let (n, m) = (grid.n, grid.m);
        let planes: &[usize] = if n % 2 == 0 { &[0, n / 2] } else { &[0] };
        for comp in c.iter_mut() {
            for &kz in planes {
                if kz >= m {
                    continue;
                }
                for jy in 0..n {
                    for jx in 0..n {
                        let (py, px) = ((n - jy) % n, (n - jx) % n);
                        let (i, p) = ((jy * m + kz) * n + jx, (py * m + kz) * n + px);
                        if p < i {
                            continue;
                        }
                        let mean = 0.5 * (comp[i] + comp[p].conj());
                        comp[i] = mean;
                        comp[p] = mean.conj();
                    }
                }
            }
        }
    }

    /// Mean of |u|^2 / 2 over the box, m^2/s^2 (the turbulent kinetic energy k).
    pub fn energy(&mut self) -> f64 {
        let c = &self.u_hat;
        0.5 * spectral_sum(&self.grid, &mut self.work.partials, |_, i| {
            c[0][i].norm_sqr() + c[1][i].norm_sqr() + c[2][i].norm_sqr()
        })
    }

    /// Dissipation nu <|grad u|^2>, m^2/s^3.
    pub fn dissipation(&mut self) -> f64 {
        let (c, k0) = (&self.u_hat, self.grid.k0);
        self.nu
            * k0
            * k0
            * spectral_sum(&self.grid, &mut self.work.partials, |k, i| {
                (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]) as f64
                    * (c[0][i].norm_sqr() + c[1][i].norm_sqr() + c[2][i].norm_sqr())
            })
    }

    /// The largest |u_i| on the grid (the CFL's speed), m/s.
    pub fn max_speed(&mut self) -> f64 {
        let mut u = std::mem::take(&mut self.work.u);
        self.velocity_on_grid(&mut u);
        let max = u
            .iter()
            .map(|c| c.par_iter().map(|v| v.abs()).reduce(|| 0.0, f64::max))
            .fold(0.0, f64::max);
        self.work.u = u;
        max
    }

    /// One Heun step of dt (s): with E = exp(-nu k^2 dt),
    /// u* = E (u + dt N(u)), u(t+dt) = E (u + dt/2 N(u)) + dt/2 N(u*).
    pub fn step(&mut self, dt: f64) {
        self.forcing.advance(dt);
        let power_before = self.forcing.power_into(&self.u_hat);
        let Solver {
            grid,
            nu,
            forcing,
            u_hat,
            fft,
            stage,
            rhs,
            work,
            ..
        } = self;
        right_hand_side(grid, forcing, fft, work, u_hat, rhs);
        let decay = |k: [i64; 3]| {
            let k2 = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]) as f64 * grid.k0 * grid.k0;
            (-*nu * k2 * dt).exp()
        };
        let (n, m) = (grid.n, grid.m);
        for c in 0..3 {
            u_hat[c]
                .par_chunks_mut(m * n)
                .zip(stage[c].par_chunks_mut(m * n))
                .zip(rhs[c].par_chunks(m * n))
                .enumerate()
                .for_each(|(jy, ((u, s), r))| {
                    for kz in 0..m {
                        for jx in 0..n {
                            let i = kz * n + jx;
                            let e = decay(grid.wavevector(jy, kz, jx));
                            s[i] = (u[i] + r[i] * dt) * e;
                            u[i] = (u[i] + r[i] * (0.5 * dt)) * e;
                        }
                    }
                });
        }
        right_hand_side(grid, forcing, fft, work, stage, rhs);
        for c in 0..3 {
            u_hat[c]
                .par_iter_mut()
                .zip(rhs[c].par_iter())
                .for_each(|(u, r)| *u += r * (0.5 * dt));
        }
        // The forcing, f = P/S u, is added after the projection of N and so
        // would feed a divergent part of u (rounding seeds it, nothing but
        // viscosity acts on it: it grows as the anti-Hermitian part does,
        // docs/dns.md section 3); u is projected after every step.
        Solver::make_hermitian(grid, u_hat);
        Solver::remove_divergence(grid, u_hat);
        self.step_power = 0.5 * (power_before + self.forcing.power_into(&self.u_hat));
        self.time += dt;
    }

    /// The solver's state as numbers: time, then the three components'
    /// real and imaginary parts slot by slot, then the forcing's state (none
    /// for the fixed power).
    pub fn state(&self) -> Vec<f64> {
        let mut s = Vec::with_capacity(self.state_len());
        s.push(self.time);
        for c in &self.u_hat {
            for v in c {
                s.push(v.re);
                s.push(v.im);
            }
        }
        s.extend(self.forcing.state());
        s
    }

    /// The length of `state()`.
    pub fn state_len(&self) -> usize {
        1 + 6 * self.u_hat[0].len() + self.forcing.state_len()
    }

    pub fn restore(&mut self, s: &[f64]) -> Result<(), String> {
        let len = self.u_hat[0].len();
        let field = 1 + 6 * len;
        if s.len() != self.state_len() {
            return Err(format!(
                "expected a dns field of {} values (a {}^3 grid{}), found {}",
                self.state_len(),
                self.grid.n,
                if self.forcing.stochastic.is_some() {
                    " and its stochastic forcing"
                } else {
                    ""
                },
                s.len()
            ));
        }
        self.time = s[0];
        for (c, part) in self.u_hat.iter_mut().zip(s[1..field].chunks(2 * len)) {
            for (v, p) in c.iter_mut().zip(part.chunks(2)) {
                *v = Complex64::new(p[0], p[1]);
            }
        }
        self.forcing.restore(&s[field..]);
        Ok(())
    }
}

/// N(u) = P[u x w] + f(u), into `out`.
fn right_hand_side(
    grid: &Grid,
    forcing: &Forcing,
    fft: &mut Fft3,
    work: &mut Work,
    u_hat: &Spectral,
    out: &mut Spectral,
) {
    let (n, m, k0) = (grid.n, grid.m, grid.k0);
    // w = i k x u.
    {
        let [wx, wy, wz] = &mut work.w_hat;
        let i = Complex64::new(0.0, 1.0);
        wx.par_chunks_mut(m * n)
            .zip(wy.par_chunks_mut(m * n))
            .zip(wz.par_chunks_mut(m * n))
            .enumerate()
            .for_each(|(jy, ((wx, wy), wz))| {
                for kz in 0..m {
                    for jx in 0..n {
                        let k = grid.wavevector(jy, kz, jx).map(|c| c as f64 * k0);
                        let s = (jy * m + kz) * n + jx;
                        let u = [u_hat[0][s], u_hat[1][s], u_hat[2][s]];
                        let l = kz * n + jx;
                        wx[l] = i * (u[2] * k[1] - u[1] * k[2]);
                        wy[l] = i * (u[0] * k[2] - u[2] * k[0]);
                        wz[l] = i * (u[1] * k[0] - u[0] * k[1]);
                    }
                }
            });
    }
    for (((u_hat, w_hat), u), w) in u_hat
        .iter()
        .zip(&work.w_hat)
        .zip(work.u.iter_mut())
        .zip(work.w.iter_mut())
    {
        fft.inverse(u_hat, u);
        fft.inverse(w_hat, w);
    }
    // u x w on the grid, into w.
    {
        let chunk = n * n;
        let [ux, uy, uz] = &work.u;
        let [wx, wy, wz] = &mut work.w;
        wx.par_chunks_mut(chunk)
            .zip(wy.par_chunks_mut(chunk))
            .zip(wz.par_chunks_mut(chunk))
            .zip(ux.par_chunks(chunk))
            .zip(uy.par_chunks(chunk).zip(uz.par_chunks(chunk)))
            .for_each(|((((wx, wy), wz), ux), (uy, uz))| {
                for p in 0..chunk {
                    let (a, b) = ([ux[p], uy[p], uz[p]], [wx[p], wy[p], wz[p]]);
                    wx[p] = a[1] * b[2] - a[2] * b[1];
                    wy[p] = a[2] * b[0] - a[0] * b[2];
                    wz[p] = a[0] * b[1] - a[1] * b[0];
                }
            });
    }
    for (w, out) in work.w.iter().zip(out.iter_mut()) {
        fft.forward(w, out);
    }
    Solver::project(grid, out);
    forcing.add(grid, u_hat, out, &mut work.partials);
}

impl Solver {
    /// Integral scale L = pi / (2 u'^2) int E(k)/k dk, u'^2 = 2k/3, m.
    pub fn integral_scale(&mut self) -> f64 {
        let (c, k0) = (&self.u_hat, self.grid.k0);
        let weighted = 0.5
            * spectral_sum(&self.grid, &mut self.work.partials, |k, i| {
                let k2 = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]) as f64;
                if k2 == 0.0 {
                    return 0.0;
                }
                (c[0][i].norm_sqr() + c[1][i].norm_sqr() + c[2][i].norm_sqr()) / (k0 * k2.sqrt())
            });
        let u2 = 2.0 * self.energy() / 3.0;
        std::f64::consts::PI / (2.0 * u2) * weighted
    }

    /// Skewness of the longitudinal derivatives, <(du_i/dx_i)^3> /
    /// <(du_i/dx_i)^2>^(3/2), the moments averaged over i = x, y, z.
    pub fn derivative_skewness(&mut self) -> f64 {
        let (n, m, k0) = (self.grid.n, self.grid.m, self.grid.k0);
        let (mut s2, mut s3) = (0.0, 0.0);
        for c in 0..3 {
            let grid = &self.grid;
            let u = &self.u_hat[c];
            self.work.w_hat[0]
                .par_chunks_mut(m * n)
                .enumerate()
                .for_each(|(jy, d)| {
                    for kz in 0..m {
                        for jx in 0..n {
                            let kc = grid.wavevector(jy, kz, jx)[c] as f64 * k0;
                            let i = kz * n + jx;
                            d[i] = Complex64::new(0.0, kc) * u[(jy * m + kz) * n + jx];
                        }
                    }
                });
            self.fft.inverse(&self.work.w_hat[0], &mut self.work.w[0]);
            let d = &self.work.w[0];
            self.work
                .partials
                .par_iter_mut()
                .zip(d.par_chunks(n * n))
                .for_each(|(p, d)| *p = d.iter().map(|v| v * v).sum());
            s2 += self.work.partials.iter().sum::<f64>();
            self.work
                .partials
                .par_iter_mut()
                .zip(d.par_chunks(n * n))
                .for_each(|(p, d)| *p = d.iter().map(|v| v * v * v).sum());
            s3 += self.work.partials.iter().sum::<f64>();
        }
        let cells = 3.0 * (n * n * n) as f64;
        (s3 / cells) / (s2 / cells).powf(1.5)
    }
}
