//! The `correlated` motion model in runs (docs/correlated.md sections 4-6):
//! ghost contacts once per encounter, the differential-inertia drift kernel,
//! tracers that move with the field, and ghost tracers at Saffman-Turner's
//! scale rather than kinetic theory's. The many-seed tolerances are in
//! validation/saffman-turner.

mod common;

use common::{case, run_case};
use sootpath::fluid::Drag;
use sootpath::input::config::Case;
use sootpath::particles::Particles;
use sootpath::periodic::Vec3;
use sootpath::run::resolve;
use sootpath::simulation::Simulation;
use std::f64::consts::PI;

const BASELINE: &str = "cases/paper/baseline.toml";

/// The field off, the box acceleration frozen at (2, 0, 0) m/s^2, ghosts:
/// particles drift at their terminal velocity -tau_p a_b.
fn drift(extra: &[&str]) -> Case {
    let mut o = vec![
        "motion.model=\"correlated\"",
        "motion.field_scale=0",
        "motion.box_acceleration_m_s2=[2.0, 0.0, 0.0]",
        "collision.ghost=true",
    ];
    o.extend_from_slice(extra);
    case(BASELINE, &o)
}

/// Two particles, a 9 um one `gap` m ahead of a 5 um one along x.
fn pair(gap: f64) -> Particles {
    let x0 = Vec3::new(2e-4, 5e-4, 5e-4);
    Particles {
        id: vec![0, 1],
        pos: vec![x0, x0 + Vec3::new(gap, 0.0, 0.0)],
        vel: vec![Vec3::zeros(); 2],
        us: vec![Vec3::zeros(); 2],
        diameter: vec![5e-6, 9e-6],
    }
}

fn run_pair(gap: f64) -> Simulation {
    // 0.05 s: the pair (7.8e-4 m/s apart) meets and passes through once.
    let c = drift(&["run.dt_s=1e-4", "run.end_time_s=0.05"]);
    let mut sim = Simulation::new(resolve(&c).unwrap().settings, pair(gap));
    for _ in 0..c.steps() {
        sim.advance().unwrap();
    }
    sim
}

#[test]
fn a_ghost_pair_is_counted_once_per_encounter() {
    // The larger particle drifts faster in -x and runs through the smaller one.
    let sim = run_pair(2e-5);
    assert_eq!(sim.counts.ghost_contacts, 1);
    assert_eq!(sim.counts.collisions, 1);
    assert_eq!(
        sim.counts.agglomerations + sim.counts.friction_collisions,
        0
    );
    assert_eq!(sim.particles.len(), 2);
    let rel = sim.particles.vel[1] - sim.particles.vel[0];
    assert!(rel.x < 0.0 && rel.y == 0.0 && rel.z == 0.0, "{rel}");
    // Overlapping at t = 0 is no contact: the pair separates without one.
    assert_eq!(run_pair(3e-6).counts.ghost_contacts, 0);
}

#[test]
fn differential_inertia_against_the_drift_kernel() {
    // docs/correlated.md section 6: n1 n2 V pi R^2 |dtau a| t, here with 5e4 +
    // 5e4 particles over 5e-3 s (4 x 10 times the documented point: about
    // 1500, Poisson sd 2.6 %); equal sizes: none.
    let c = drift(&[
        "particles.count=50000",
        "particles.second.count=50000",
        "particles.second.diameter_m=9e-6",
        "particles.placement=\"poisson\"",
        "run.dt_s=5e-5",
        "run.end_time_s=5e-3",
    ]);
    let r = run_case(&c, 2);
    let gas = r.resolved.settings.gas;
    let drag = Drag {
        gas,
        density_kg_m3: c.particles.density_kg_m3,
    };
    let a = 2.0;
    // At terminal drift the slip is tau_p |a_b| (as the model sets it).
    let tau = |d: f64| drag.tau(d, drag.tau(d, 0.0) * a);
    let (t5, t9) = (tau(5e-6), tau(9e-6));
    assert!((t5 / 1.781e-4 - 1.0).abs() < 2e-3 && (t9 / 5.687e-4 - 1.0).abs() < 2e-3);
    let v = 1e-9;
    let expect = 5e4 * 5e4 / v * PI * 7e-6f64.powi(2) * (t9 - t5) * a * 5e-3;
    let got = r.sim.counts.ghost_contacts as f64;
    assert!(
        (got / expect - 1.0).abs() < 4.0 / expect.sqrt(),
        "{got} vs {expect}"
    );
    let same = drift(&[
        "particles.count=20000",
        "particles.placement=\"poisson\"",
        "run.dt_s=5e-5",
        "run.end_time_s=5e-3",
    ]);
    assert_eq!(run_case(&same, 2).sim.counts.ghost_contacts, 0);
}

#[test]
fn tracers_move_with_the_fluid() {
    let c = case(
        BASELINE,
        &[
            "motion.model=\"correlated\"",
            "motion.tracer=true",
            "collision.ghost=true",
            "particles.count=2000",
            "run.end_time_s=5e-6",
        ],
    );
    let settings = resolve(&c).unwrap().settings;
    let bx = settings.bx;
    let p0 = Particles::place(2000, 5e-6, &bx, 1).unwrap();
    let mut sim = Simulation::new(settings, p0.clone());
    let v0 = sim.particles.vel.clone();
    sim.advance().unwrap();
    let p = &sim.particles;
    let rms = (v0.iter().map(|v| v.norm_squared()).sum::<f64>() / v0.len() as f64).sqrt();
    // rms |u_f| = (0.6 eps/nu)^1/2 / k0 = 5.6 mm/s within a realisation's scatter.
    assert!(rms > 2e-3 && rms < 1e-2, "{rms}");
    for k in 0..p.len() {
        // The step may re-sort storage: find the particle by id (= its index in p0).
        let i = p.id[k] as usize;
        // v(0) = u_f(x(0)), and over the step the tracer moves at the u_f it sees.
        assert_eq!(p.us[k], v0[i]);
        assert_eq!(p.vel[k], v0[i]);
        let moved = bx.min_image(&p0.pos[i], &p.pos[k]);
        assert!((moved - v0[i] * 5e-6).norm() < 1e-18, "{k}");
    }
}

#[test]
fn ghost_tracers_collide_at_saffman_turner_not_kinetic_rates() {
    // docs/correlated.md section 6: N = 1e5 ghost tracers of 5 um, Poisson
    // placement, 5e-3 s: 184.3 per run. Two seeds here (about 9 % scatter of
    // the sum); kinetic theory would give about 4e5. The 3.6 % check over 100
    // seeds is validation/saffman-turner.
    let mut total = 0.0;
    let mut theory = 0.0;
    for seed in [1, 2] {
        let c = case(
            BASELINE,
            &[
                "motion.model=\"correlated\"",
                "motion.tracer=true",
                "collision.ghost=true",
                "particles.count=100000",
                "particles.placement=\"poisson\"",
                "run.dt_s=5e-5",
                "run.end_time_s=5e-3",
                &format!("run.seed={seed}"),
            ],
        );
        let r = run_case(&c, 2);
        total += r.sim.counts.ghost_contacts as f64;
        theory += r.resolved.theory.saffman_turner_collisions;
        assert!((r.resolved.theory.saffman_turner_collisions - 184.3).abs() < 0.1);
        assert!(r.resolved.theory.kinetic_collisions > 1e5);
    }
    assert!((total / theory - 1.0).abs() < 0.3, "{total} vs {theory}");
}

#[test]
fn correlated_runs_do_not_depend_on_thread_count() {
    // The field and a_b are drawn once per run and evaluated per particle, so
    // every position and velocity is the same bit for bit.
    let c = case(
        BASELINE,
        &[
            "motion.model=\"correlated\"",
            "particles.count=4000",
            "run.end_time_s=1e-4",
        ],
    );
    let (a, b) = (run_case(&c, 1), run_case(&c, 3));
    assert_eq!(a.sim.particles.id, b.sim.particles.id);
    assert_eq!(a.sim.particles.pos, b.sim.particles.pos);
    assert_eq!(a.sim.particles.vel, b.sim.particles.vel);
    assert_eq!(a.sim.counts, b.sim.counts);
    assert_eq!(a.resolved.field, b.resolved.field);
    // The particles did move with the field.
    let moved = a.sim.particles.vel.iter().map(|v| v.norm()).sum::<f64>();
    assert!(moved > 0.0);
}

#[test]
fn box_acceleration_is_critically_damped_where_t_l_and_s_a_cannot_both_hold() {
    // 2 m/s at 500 C: T_L s_a/(2u') = 0.516 < 1, so the box process keeps
    // s_a and takes the integral time 2u'/s_a = 0.20715 s instead of
    // T_L = 0.10684 s, and says so; at 3 m/s and 20 C (1.153) both hold.
    let w = |extra: &str| {
        let c = case(BASELINE, &["motion.model=\"correlated\"", extra]);
        resolve(&c).unwrap().warnings
    };
    let hot = w("gas.temperature_k=773.15");
    assert!(
        hot.iter().any(|s| s.contains("critically damped")
            && s.contains("= 0.516 < 1")
            && s.contains("T_L = 1.0684e-1 s")
            && s.contains("2 u'/s_a = 2.0715e-1 s")),
        "{hot:?}"
    );
    // At 3 m/s both hold; at the baseline (0.986) the integral time is
    // 1.4 % over T_L: neither warns.
    for quiet in [w("gas.velocity_m_s=3.0"), w("gas.velocity_m_s=2.0")] {
        assert!(
            !quiet.iter().any(|s| s.contains("critically damped")),
            "{quiet:?}"
        );
    }
}
