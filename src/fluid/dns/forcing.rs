//! Fixed-power forcing of the lowest wavenumbers (docs/dns.md section 2):
//! f_k = (P / S) u_k for 0 < |n| <= 2 (n the integer wavevector), where
//! S = sum over those modes of |u_k|^2, so that the power put in,
//! sum_k Re(f_k . conj(u_k)) = P, is the target dissipation at every
//! instant. f is parallel to u mode by mode, so it is divergence-free and
//! leaves the phases alone; the large scales are held, the rest of the
//! spectrum is free.

use super::spectral::{spectral_sum, Grid, Spectral};
use rayon::prelude::*;

/// Squared integer wavenumber of the highest forced shell, |n| <= 2.
pub const FORCED_SHELL_SQ: i64 = 4;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forcing {
    /// P, m^2/s^3 (0: no forcing, decaying turbulence).
    pub power_m2_s3: f64,
}

fn forced(k: [i64; 3]) -> bool {
    let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
    k2 > 0 && k2 <= FORCED_SHELL_SQ
}

impl Forcing {
    /// S = sum over the forced modes of |u_k|^2 (full spectrum), m^2/s^2.
    fn band(grid: &Grid, u: &Spectral, partials: &mut [f64]) -> f64 {
        spectral_sum(grid, partials, |k, i| {
            if forced(k) {
                u[0][i].norm_sqr() + u[1][i].norm_sqr() + u[2][i].norm_sqr()
            } else {
                0.0
            }
        })
    }

    /// out += f(u).
    pub fn add(&self, grid: &Grid, u: &Spectral, out: &mut Spectral, partials: &mut [f64]) {
        if self.power_m2_s3 == 0.0 {
            return;
        }
        let s = Self::band(grid, u, partials);
        if s <= 0.0 {
            return;
        }
        let a = self.power_m2_s3 / s;
        let (n, m) = (grid.n, grid.m);
        for (o, u) in out.iter_mut().zip(u) {
            o.par_chunks_mut(m * n)
                .zip(u.par_chunks(m * n))
                .enumerate()
                .for_each(|(jy, (o, u))| {
                    // Only the rows and columns within |n| <= 2 hold forced modes.
                    for kz in 0..m.min(3) {
                        for jx in 0..n {
                            let i = kz * n + jx;
                            if forced(grid.wavevector(jy, kz, jx)) {
                                o[i] += u[i] * a;
                            }
                        }
                    }
                });
        }
    }
}
