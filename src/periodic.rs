//! The cubic periodic box: wrapping and minimum-image separations (docs/model.md section 4).

use nalgebra::Vector3;

pub type Vec3 = Vector3<f64>;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox {
    /// Edge length, m.
    pub edge: f64,
}

impl PeriodicBox {
    pub fn new(edge: f64) -> Self {
        PeriodicBox { edge }
    }

    pub fn volume(&self) -> f64 {
        self.edge.powi(3)
    }

    /// Wraps a position into [0, edge) on every axis. (Inlined: as a call it
    /// was a third of the end-positions stage.)
    #[inline]
    pub fn wrap(&self, x: Vec3) -> Vec3 {
        let l = self.edge;
        x.map(|c| {
            // Particles move far less than a box edge in a step: one shift suffices.
            if (0.0..l).contains(&c) {
                return c;
            }
            if (-l..0.0).contains(&c) && c + l < l {
                return c + l;
            }
            if (l..2.0 * l).contains(&c) {
                return c - l;
            }
            let w = c.rem_euclid(l);
            // rem_euclid can return exactly `edge` for tiny negative inputs.
            if w >= self.edge {
                0.0
            } else {
                w
            }
        })
    }

    /// The minimum-image vector from `a` to `b`, both inside the box.
    pub fn min_image(&self, a: &Vec3, b: &Vec3) -> Vec3 {
        let (l, half) = (self.edge, 0.5 * self.edge);
        (b - a).map(|c| nearest_image(c, l, half))
    }
}

/// The image nearest zero of one component `c` of a separation between two
/// points inside a periodic box of edge `l` (`half` = l / 2), in whatever
/// precision the caller works in.
#[inline(always)]
pub fn nearest_image<T>(c: T, l: T, half: T) -> T
where
    T: Copy + PartialOrd + std::ops::Neg<Output = T> + std::ops::Add<Output = T>,
    T: std::ops::Sub<Output = T>,
{
    if c > half {
        c - l
    } else if c < -half {
        c + l
    } else {
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_and_min_image() {
        let b = PeriodicBox::new(1.0);
        let w = b.wrap(Vec3::new(-0.25, 1.5, 0.5));
        assert!((w - Vec3::new(0.75, 0.5, 0.5)).norm() < 1e-15);
        assert_eq!(b.wrap(Vec3::new(-1e-20, 0.0, 0.0)).x, 0.0);
        let r = b.min_image(&Vec3::new(0.05, 0.5, 0.95), &Vec3::new(0.95, 0.5, 0.05));
        assert!((r - Vec3::new(-0.1, 0.0, 0.1)).norm() < 1e-12);
    }
}
