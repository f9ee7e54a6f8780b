//! Narrow-phase collision detection (docs/model.md section 5).

use crate::periodic::Vec3;
use rand::Rng;

/// Earliest fraction s in [0, 1] of a step at which two spheres with relative
/// position `r` (from 1 to 2, minimum image) and relative displacement `w`
/// (of 2 with respect to 1 over the step) reach the contact distance, while
/// approaching. Pairs that already touch and approach collide at s = 0; pairs
/// that touch and separate do not collide.
pub fn swept_contact(r: &Vec3, w: &Vec3, contact: f64) -> Option<f64> {
    // The first approach within reach; one that starts touching counts only
    // if the pair approaches.
    within_reach(r, w, contact).filter(|&s| s > 0.0 || r.dot(w) < 0.0)
}

/// Earliest fraction s in [0, 1] at which the segment from `r` to `r + w`
/// comes within `reach`, approaching or not: a segment that starts within
/// reach counts at s = 0 (where it bounds a curve that may dip in).
pub fn within_reach(r: &Vec3, w: &Vec3, reach: f64) -> Option<f64> {
    let c = r.norm_squared() - reach * reach;
    if c <= 0.0 {
        return Some(0.0);
    }
    let rw = r.dot(w);
    let a = w.norm_squared();
    let disc = rw * rw - a * c;
    // One well-predicted test for the common miss: separating, or passing wide.
    if (rw >= 0.0) | (disc < 0.0) {
        return None;
    }
    // Smaller root of a s^2 + 2 rw s + c = 0, in the cancellation-free form.
    let s = c / (-rw + disc.sqrt());
    (s <= 1.0).then_some(s)
}

/// Sommerfeld's collision probability of a pair of real partners sharing a
/// cell of volume `v_cell` (m^3) over `dt` (s):
/// P_12 = (pi/4)(d_1 + d_2)^2 |v_1 - v_2| dt / V_cell.
pub fn stochastic_probability(d1: f64, d2: f64, g: &Vec3, dt: f64, v_cell: f64) -> f64 {
    std::f64::consts::PI / 4.0 * (d1 + d2).powi(2) * g.norm() * dt / v_cell
}

/// A contact normal for the stochastic model: the impact point is uniform over
/// the collision disc of radius R normal to the relative velocity `g` = v1 - v2,
/// so the normal n (from 1 to 2) has g . n > 0.
pub fn disc_normal(g: &Vec3, rng: &mut impl Rng) -> Vec3 {
    let ghat = g.normalize();
    // Any unit vector not parallel to ghat spans the disc with ghat x it.
    let helper = if ghat.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let e1 = ghat.cross(&helper).normalize();
    let e2 = ghat.cross(&e1);
    let sin_theta: f64 = rng.gen::<f64>().sqrt();
    let phi = std::f64::consts::TAU * rng.gen::<f64>();
    let cos_theta = (1.0 - sin_theta * sin_theta).sqrt();
    cos_theta * ghat + sin_theta * (phi.cos() * e1 + phi.sin() * e2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::periodic::PeriodicBox;

    #[test]
    fn head_on_root() {
        // 1 at the origin, 2 at x = 10, closing by 8 over the step, contact at 2:
        // |10 - 8 s| = 2 at s = 1.
        let s = swept_contact(&Vec3::new(10.0, 0.0, 0.0), &Vec3::new(-8.0, 0.0, 0.0), 2.0);
        assert_eq!(s, Some(1.0));
        let s = swept_contact(&Vec3::new(10.0, 0.0, 0.0), &Vec3::new(-16.0, 0.0, 0.0), 2.0);
        assert_eq!(s, Some(0.5));
        // Not enough approach within the step.
        assert_eq!(
            swept_contact(&Vec3::new(10.0, 0.0, 0.0), &Vec3::new(-7.9, 0.0, 0.0), 2.0),
            None
        );
    }

    #[test]
    fn oblique_root_and_miss() {
        // Offset b = 1 with contact 2: |(10 - 20 s, 1, 0)| = 2 at 10 - 20 s = sqrt(3).
        let s =
            swept_contact(&Vec3::new(10.0, 1.0, 0.0), &Vec3::new(-20.0, 0.0, 0.0), 2.0).unwrap();
        assert!((s - (10.0 - 3f64.sqrt()) / 20.0).abs() < 1e-15);
        // Offset beyond the contact distance: never touch.
        assert_eq!(
            swept_contact(&Vec3::new(10.0, 2.5, 0.0), &Vec3::new(-20.0, 0.0, 0.0), 2.0),
            None
        );
        // Moving apart.
        assert_eq!(
            swept_contact(&Vec3::new(10.0, 0.0, 0.0), &Vec3::new(5.0, 0.0, 0.0), 2.0),
            None
        );
    }

    #[test]
    fn touching_pairs() {
        let r = Vec3::new(1.9, 0.0, 0.0);
        assert_eq!(
            swept_contact(&r, &Vec3::new(-0.1, 0.0, 0.0), 2.0),
            Some(0.0)
        );
        assert_eq!(swept_contact(&r, &Vec3::new(0.1, 0.0, 0.0), 2.0), None);
    }

    #[test]
    fn across_a_periodic_face() {
        // Box of 1 mm; 5 um particles near opposite x faces, centres 8 um apart
        // through the face, closing by 6 um per step: |8 - 6 s| = 5 at s = 0.5.
        let b = PeriodicBox::new(1e-3);
        let p1 = Vec3::new(0.5e-6, 0.5e-3, 0.5e-3);
        let p2 = Vec3::new(1e-3 - 7.5e-6, 0.5e-3, 0.5e-3);
        let r = b.min_image(&p1, &p2); // -8 um in x
        assert!((r.x + 8e-6).abs() < 1e-15);
        let w = Vec3::new(6e-6, 0.0, 0.0); // 2 moves towards 1 through the face
        let s = swept_contact(&r, &w, 5e-6).unwrap();
        assert!((s - 0.5).abs() < 1e-9, "{s}");
    }

    #[test]
    fn disc_normals_cover_the_disc_uniformly() {
        let g = Vec3::new(0.3, -0.2, 0.9);
        let mut rng = crate::rng::stream(3, crate::rng::Purpose::StochasticCollision, 0, 0);
        let n_draws = 20000;
        let mut mean_b2 = 0.0;
        for _ in 0..n_draws {
            let n = disc_normal(&g, &mut rng);
            assert!((n.norm() - 1.0).abs() < 1e-12);
            assert!(g.dot(&n) > 0.0);
            // Impact parameter b/R = sin(theta), uniform over the disc: <b^2/R^2> = 1/2.
            let cos = g.normalize().dot(&n);
            mean_b2 += 1.0 - cos * cos;
        }
        mean_b2 /= n_draws as f64;
        assert!((mean_b2 - 0.5).abs() < 0.01, "{mean_b2}");
    }
}
