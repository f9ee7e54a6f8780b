//! Kinetic theory (docs/model.md section 8): `ballistic` motion, elastic
//! frictionless collisions, no agglomeration; the collision rate of both
//! `trajectory` and `stochastic` detection must match
//! N_c = (1/2) n^2 pi d^2 <|w|> g_0 within 3/sqrt(collisions), at two volume
//! fractions. The swept-sphere gas has excluded volume (Carnahan-Starling g_0);
//! the stochastic model draws point partners within a cell, so its exact limit
//! is g_0 = 1 (validation/kinetic-theory/README.md).

mod common;
use sootpath::physics::kinetic::{collision_rate, contact_g0};
use std::f64::consts::PI;

fn check(mode: &str, phi: f64) {
    let n_particles = 20000.0;
    let d: f64 = 1e-5;
    let edge = (n_particles * PI / 6.0 * d.powi(3) / phi).cbrt();
    let case = common::case(
        "validation/kinetic-theory/case.toml",
        &[
            &format!("domain.edge_m={edge}"),
            &format!("collision.detection=\"{mode}\""),
        ],
    );
    let r = common::run_case(&case, 2);
    let n = n_particles / edge.powi(3);
    let g0 = if mode == "trajectory" {
        contact_g0(phi)
    } else {
        1.0
    };
    let theory = collision_rate(n, d, 0.1, g0);
    let (ratio, tol) = common::rate_ratio(&r, edge, theory);
    eprintln!(
        "{mode} phi {phi}: {} collisions, measured/theory {ratio:.4} (tolerance {tol:.4})",
        r.sim.counts.collisions
    );
    assert!(
        (ratio - 1.0).abs() <= tol,
        "{mode} at phi {phi}: ratio {ratio}, tolerance {tol}"
    );
    // Elastic frictionless collisions conserve kinetic energy and momentum exactly.
    let (p1, ke1) = r.final_momentum_and_energy();
    assert!((ke1 - r.initial_kinetic_energy).abs() <= 1e-10 * r.initial_kinetic_energy);
    // Round-off relative to the sum of |m v| (N m sigma).
    let m = case.particles.density_kg_m3 * PI / 6.0 * d.powi(3);
    let p_scale = n_particles * m * 0.1;
    assert!(
        (p1 - r.initial_momentum).norm() <= 1e-12 * p_scale,
        "{p1:?} vs {:?}",
        r.initial_momentum
    );
}

#[test]
fn trajectory_dilute() {
    check("trajectory", 0.005);
}

#[test]
fn trajectory_dense() {
    check("trajectory", 0.03);
}

#[test]
fn stochastic_dilute() {
    check("stochastic", 0.005);
}

#[test]
fn stochastic_dense() {
    check("stochastic", 0.03);
}

/// Long steps are legal in `trajectory` mode: here particles move up to about
/// 5 diameters a step (10 times the validation case's step), the cells grow to
/// fit, and the rate is unchanged.
#[test]
fn long_steps_give_the_same_rate() {
    let phi: f64 = 0.03;
    let d: f64 = 1e-5;
    let edge = (20000.0 * PI / 6.0 * d.powi(3) / phi).cbrt();
    let case = common::case(
        "validation/kinetic-theory/case.toml",
        &[
            &format!("domain.edge_m={edge}"),
            "run.dt_s=1e-4",
            "run.end_time_s=1e-3",
        ],
    );
    let r = common::run_case(&case, 2);
    let n = 20000.0 / edge.powi(3);
    let theory = collision_rate(n, d, 0.1, contact_g0(phi));
    let c = r.sim.counts.collisions as f64;
    let ratio = c / (edge.powi(3) * r.sim.time) / theory;
    let tol = 3.0 / c.sqrt();
    eprintln!("dt 1e-4 s: {c} collisions, measured/theory {ratio:.4} (tolerance {tol:.4})");
    assert!((ratio - 1.0).abs() <= tol, "ratio {ratio}, tolerance {tol}");
}

/// docs/model.md section 8, convergence: halving dt leaves f_c unchanged within
/// statistics, for the default `langevin` motion and `trajectory` detection.
#[test]
fn halving_dt_leaves_f_c_unchanged() {
    let rate = |dt: &str| {
        let case = common::case(
            "cases/paper/baseline.toml",
            &[
                "particles.count=10000",
                "particles.diameter_m=9e-6",
                &format!("run.dt_s={dt}"),
            ],
        );
        let r = common::run_case(&case, 2);
        (r.sim.counts.collisions as f64, r.sim.time)
    };
    let (c1, t1) = rate("5e-6");
    let (c2, t2) = rate("2.5e-6");
    assert_eq!(t1, t2);
    let tol = 3.0 * (1.0 / c1 + 1.0 / c2).sqrt();
    eprintln!(
        "collisions at dt and dt/2: {c1} and {c2}, relative difference {:.4} (tolerance {tol:.4})",
        c2 / c1 - 1.0
    );
    assert!((c2 / c1 - 1.0).abs() <= tol, "{c1} vs {c2}");
}
