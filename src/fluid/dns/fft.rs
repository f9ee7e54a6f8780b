//! The one 3-D transform of the DNS (docs/dns.md section 3): a real field on
//! the N^3 grid to its half spectrum and back. Everything else in the solver
//! sees only `forward` and `inverse` and the spectral layout, so a distributed
//! (pencil) transform can take this struct's place for grids one machine
//! cannot hold.
//!
//! Layouts. Physical: u[(ix N + iy) N + iz] (z fastest). Spectral:
//! c[(jy M + kz) N + jx], M = N/2 + 1 (x fastest), the half spectrum in z of
//! a real field. Each pass transforms whole lines, one group of lines per
//! task in a fixed partition (x planes, then y rows), so the result is the
//! same bit for bit for any number of threads.

use rayon::prelude::*;
use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Plans and work space of the N^3 real transform.
#[derive(Clone)]
pub struct Fft3 {
    n: usize,
    m: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    forward: Arc<dyn Fft<f64>>,
    backward: Arc<dyn Fft<f64>>,
    /// After the z pass, layout [ix][jy][kz].
    planes: Vec<Complex64>,
    /// The x pass's copy of the spectrum (the inverse keeps its input).
    rows: Vec<Complex64>,
    /// One [kz][jy] transpose per x plane.
    columns: Vec<Complex64>,
    /// One real line and one FFT scratch per task (N tasks a pass).
    lines: Vec<Vec<f64>>,
    scratch: Vec<Vec<Complex64>>,
}

impl std::fmt::Debug for Fft3 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Fft3 {{ n: {} }}", self.n)
    }
}

impl Fft3 {
    /// Plans for an even N.
    pub fn new(n: usize) -> Fft3 {
        assert!(n >= 4 && n.is_multiple_of(2), "grid {n}: an even N >= 4");
        let m = n / 2 + 1;
        let mut real = RealFftPlanner::<f64>::new();
        let mut complex = FftPlanner::<f64>::new();
        let r2c = real.plan_fft_forward(n);
        let c2r = real.plan_fft_inverse(n);
        let forward = complex.plan_fft_forward(n);
        let backward = complex.plan_fft_inverse(n);
        let s = [
            r2c.get_scratch_len(),
            c2r.get_scratch_len(),
            forward.get_inplace_scratch_len(),
            backward.get_inplace_scratch_len(),
        ]
        .into_iter()
        .max()
        .unwrap_or(0);
        let zero = Complex64::new(0.0, 0.0);
        Fft3 {
            n,
            m,
            r2c,
            c2r,
            forward,
            backward,
            planes: vec![zero; n * n * m],
            rows: vec![zero; n * n * m],
            columns: vec![zero; n * n * m],
            lines: vec![vec![0.0; n]; n],
            scratch: vec![vec![zero; s]; n],
        }
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Length of a spectral array, N N (N/2 + 1).
    pub fn spectral_len(&self) -> usize {
        self.n * self.n * self.m
    }

    /// c = (1/N^3) sum_x u(x) exp(-i k.x): the coefficients of
    /// u(x) = sum_k c_k exp(i k.x).
    pub fn forward(&mut self, u: &[f64], c: &mut [Complex64]) {
        let (n, m) = (self.n, self.m);
        assert_eq!(u.len(), n * n * n);
        assert_eq!(c.len(), n * n * m);
        let (r2c, fwd) = (&self.r2c, &self.forward);
        // z (real to complex), then y, plane by plane.
        self.planes
            .par_chunks_mut(n * m)
            .zip(self.columns.par_chunks_mut(n * m))
            .zip(u.par_chunks(n * n))
            .zip(self.lines.par_iter_mut().zip(self.scratch.par_iter_mut()))
            .for_each(|(((plane, col), u), (line, scratch))| {
                for jy in 0..n {
                    line.copy_from_slice(&u[jy * n..(jy + 1) * n]);
                    r2c.process_with_scratch(line, &mut plane[jy * m..(jy + 1) * m], scratch)
                        .expect("lengths from the plan");
                }
                transpose(plane, col, n, m);
                fwd.process_with_scratch(col, scratch);
                transpose(col, plane, m, n);
            });
        // x, row by row of fixed (jy, kz).
        let planes = &self.planes;
        let scale = 1.0 / (n * n * n) as f64;
        c.par_chunks_mut(m * n)
            .zip(self.scratch.par_iter_mut())
            .enumerate()
            .for_each(|(jy, (row, scratch))| {
                for kz in 0..m {
                    for ix in 0..n {
                        row[kz * n + ix] = planes[(ix * n + jy) * m + kz];
                    }
                }
                fwd.process_with_scratch(row, scratch);
                row.iter_mut().for_each(|v| *v *= scale);
            });
    }

    /// u(x) = sum_k c_k exp(i k.x) on the grid; c is left as it was. The
    /// imaginary parts that a real field's kz = 0 and kz = N/2 planes cannot
    /// have (rounding only, for a spectrum of a real field) are dropped.
    pub fn inverse(&mut self, c: &[Complex64], u: &mut [f64]) {
        let (n, m) = (self.n, self.m);
        assert_eq!(u.len(), n * n * n);
        assert_eq!(c.len(), n * n * m);
        let (c2r, bwd) = (&self.c2r, &self.backward);
        self.rows
            .par_chunks_mut(m * n)
            .zip(c.par_chunks(m * n))
            .zip(self.scratch.par_iter_mut())
            .for_each(|((row, c), scratch)| {
                row.copy_from_slice(c);
                bwd.process_with_scratch(row, scratch);
            });
        let rows = &self.rows;
        self.planes
            .par_chunks_mut(n * m)
            .zip(self.columns.par_chunks_mut(n * m))
            .zip(u.par_chunks_mut(n * n))
            .zip(self.lines.par_iter_mut().zip(self.scratch.par_iter_mut()))
            .enumerate()
            .for_each(|(ix, (((plane, col), u), (line, scratch)))| {
                for jy in 0..n {
                    for kz in 0..m {
                        col[kz * n + jy] = rows[(jy * m + kz) * n + ix];
                    }
                }
                bwd.process_with_scratch(col, scratch);
                transpose(col, plane, m, n);
                for jy in 0..n {
                    let half = &mut plane[jy * m..(jy + 1) * m];
                    half[0].im = 0.0;
                    half[m - 1].im = 0.0;
                    c2r.process_with_scratch(half, line, scratch)
                        .expect("lengths from the plan; real end values");
                    u[jy * n..(jy + 1) * n].copy_from_slice(line);
                }
            });
    }
}

/// b[j][i] = a[i][j] for a of `rows` x `cols`.
fn transpose(a: &[Complex64], b: &mut [Complex64], rows: usize, cols: usize) {
    for i in 0..rows {
        for j in 0..cols {
            b[j * rows + i] = a[i * cols + j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transform of a few exact modes: each lands in its slot with its
    /// amplitude, and the inverse gives the field back.
    #[test]
    fn modes_land_in_their_slots_and_come_back() {
        let n = 8;
        let m = n / 2 + 1;
        let mut fft = Fft3::new(n);
        let tau = std::f64::consts::TAU;
        let mut u = vec![0.0; n * n * n];
        for ix in 0..n {
            for iy in 0..n {
                for iz in 0..n {
                    let (x, y, z) = (ix as f64, iy as f64, iz as f64);
                    let ph = tau * (x + 2.0 * y - 3.0 * z) / n as f64;
                    u[(ix * n + iy) * n + iz] = 2.0 * ph.cos() + 0.5;
                }
            }
        }
        let mut c = vec![Complex64::new(0.0, 0.0); fft.spectral_len()];
        fft.forward(&u, &mut c);
        // 2 cos(k.x) = e^{ik.x} + e^{-ik.x}: the half spectrum holds k_z = +3,
        // i.e. -k = (-1, -2, 3) at jx = n - 1, jy = n - 2.
        let at = |jx: usize, jy: usize, kz: usize| c[(jy * m + kz) * n + jx];
        assert!((at(n - 1, n - 2, 3) - Complex64::new(1.0, 0.0)).norm() < 1e-14);
        assert!((at(0, 0, 0) - Complex64::new(0.5, 0.0)).norm() < 1e-14);
        let total: f64 = c.iter().map(|v| v.norm()).sum();
        assert!((total - 1.5).abs() < 1e-12);
        let mut back = vec![0.0; n * n * n];
        fft.inverse(&c, &mut back);
        let err = u
            .iter()
            .zip(&back)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-13, "round trip {err:e}");
    }
}
