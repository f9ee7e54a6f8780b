//! Sommerfeld's partner correlation in `stochastic` detection
//! (docs/correlated.md section 7). With `ballistic` motion and elastic
//! frictionless collisions every velocity stays Maxwellian with the same
//! per-component std sigma, and the draw's partner R v_i + (1 - R^2)^1/2 sigma xi
//! has that std too, so the draw's relative velocity is Gaussian with
//! variance 2 sigma^2 (1 - R) per component: its mean speed, and with it the
//! collision rate, is kinetic theory's times (1 - R)^1/2 exactly.

mod common;
use sootpath::physics::kinetic::collision_rate;
use sootpath::simulation::sommerfeld_correlation;
use std::f64::consts::PI;

#[test]
fn sommerfeld_rate_is_kinetic_times_root_one_minus_r() {
    let (n_particles, d, phi, sigma) = (20000.0, 1e-5_f64, 0.03, 0.1);
    let edge = (n_particles * PI / 6.0 * d.powi(3) / phi).cbrt();
    let case = common::case(
        "validation/kinetic-theory/case.toml",
        &[
            &format!("domain.edge_m={edge}"),
            "collision.detection=\"stochastic\"",
            "collision.partner_correlation=\"sommerfeld\"",
        ],
    );
    let resolved = sootpath::run::resolve(&case).unwrap();
    let r = sommerfeld_correlation(resolved.stokes.lagrangian);
    assert!(
        r > 0.2 && r < 0.95,
        "R = {r}: the check needs a clear effect"
    );
    let run = common::run_case(&case, 2);
    let c = run.sim.counts;
    let n = n_particles / edge.powi(3);
    let expected = collision_rate(n, d, sigma, 1.0) * (1.0 - r).sqrt();
    let (ratio, tol) = common::rate_ratio(&run, edge, expected);
    eprintln!(
        "R {r:.4}: {} collisions, measured/(kinetic (1-R)^1/2) {ratio:.4} (tolerance {tol:.4})",
        c.collisions
    );
    assert!((ratio - 1.0).abs() <= tol, "ratio {ratio}, tolerance {tol}");
    // The summary's theory line is the same number over the run (g_0 aside:
    // the line carries the no-overlap contact value, the point-partner cell
    // model has g_0 = 1; it counts N (N - 1) / 2 pairs, not N^2 / 2).
    let t = resolved.theory;
    let line = t.kinetic_correlated_collisions.unwrap();
    assert!((line / (t.kinetic_collisions * (1.0 - r).sqrt()) - 1.0).abs() < 1e-12);
    let per_run = expected * edge.powi(3) * run.sim.time * (n_particles - 1.0) / n_particles;
    assert!(
        (line / t.contact_g0 / per_run - 1.0).abs() < 1e-9,
        "{line} / {} vs {per_run}",
        t.contact_g0
    );
    // Elastic frictionless outcomes of the real pairs conserve energy exactly.
    let (_, ke1) = run.final_momentum_and_energy();
    assert!((ke1 - run.initial_kinetic_energy).abs() <= 1e-10 * run.initial_kinetic_energy);
}

#[test]
fn none_is_the_default_and_sommerfeld_needs_stochastic() {
    let base = common::case("validation/kinetic-theory/case.toml", &[]);
    let none = common::case(
        "validation/kinetic-theory/case.toml",
        &["collision.partner_correlation=\"none\""],
    );
    assert_eq!(
        base.collision.partner_correlation,
        none.collision.partner_correlation
    );
    let theory = sootpath::run::resolve(&base).unwrap().theory;
    assert_eq!(theory.kinetic_correlated_collisions, None);
    for detection in ["trajectory", "paper"] {
        let o = vec![
            format!("collision.detection=\"{detection}\""),
            "collision.partner_correlation=\"sommerfeld\"".to_string(),
        ];
        let e = sootpath::input::config::Case::load(
            &common::repo("validation/kinetic-theory/case.toml"),
            &o,
        );
        let e = e.unwrap_err().to_string();
        assert!(
            e.contains("collision.partner_correlation") && e.contains("stochastic"),
            "{e}"
        );
    }
}
