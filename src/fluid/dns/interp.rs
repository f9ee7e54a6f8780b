//! The fluid velocity at a particle from the physical-space grid: 4-point
//! Lagrange interpolation in each direction (tricubic, 64 nodes, error
//! O(h^4)), periodic (docs/dns.md section 4). Its error against the exact
//! spectral sum is measured in the tests of the module `dns`.

use crate::periodic::Vec3;

/// Weights of the nodes at offsets -1, 0, 1, 2 for a point a fraction f in
/// [0, 1) past node 0.
fn weights(f: f64) -> [f64; 4] {
    let (a, b, c, d) = (f + 1.0, f, f - 1.0, f - 2.0);
    [
        -b * c * d / 6.0,
        a * c * d / 2.0,
        -a * b * d / 2.0,
        a * b * c / 6.0,
    ]
}

/// u(x) of the three grid components (N^3 each, z fastest) of a box of edge L.
pub fn velocity(u: &[Vec<f64>; 3], n: usize, edge_m: f64, x: &Vec3) -> Vec3 {
    let h = edge_m / n as f64;
    let mut nodes = [[0usize; 4]; 3];
    let mut w = [[0.0; 4]; 3];
    for d in 0..3 {
        let s = (x[d] / h).rem_euclid(n as f64);
        let i0 = (s.floor() as usize).min(n - 1);
        w[d] = weights(s - i0 as f64);
        for (o, node) in nodes[d].iter_mut().enumerate() {
            *node = (i0 + n + o - 1) % n;
        }
    }
    let mut out = Vec3::zeros();
    for (a, &ix) in nodes[0].iter().enumerate() {
        for (b, &iy) in nodes[1].iter().enumerate() {
            let wxy = w[0][a] * w[1][b];
            let row = (ix * n + iy) * n;
            for (c, &iz) in nodes[2].iter().enumerate() {
                let wt = wxy * w[2][c];
                let p = row + iz;
                out += Vec3::new(u[0][p], u[1][p], u[2][p]) * wt;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cubic is reproduced exactly (the weights are the Lagrange basis).
    #[test]
    fn cubics_are_exact() {
        for f in [0.0, 0.25, 0.5, 0.9] {
            let w = weights(f);
            for p in 0..4 {
                let exact = f.powi(p);
                let interp: f64 = (0..4).map(|j| w[j] * (j as f64 - 1.0).powi(p)).sum();
                assert!((interp - exact).abs() < 1e-14, "f {f} power {p}");
            }
        }
    }
}
