//! Gravity and Brownian motion (docs/model.md section 10): the terminal
//! settling velocity and the approach to it, the Brownian velocity variance
//! and mean square displacement at short and long times, the theory counts,
//! and the refusals where a force has no meaning.

mod common;

use sootpath::fluid::forces::Thermal;
use sootpath::particles::Particles;
use sootpath::periodic::Vec3;
use sootpath::physics::brownian::BOLTZMANN_J_K;
use sootpath::physics::drag::relaxation_time;
use sootpath::physics::settling::terminal_speed;
use sootpath::run::resolve;
use sootpath::simulation::Simulation;
use std::f64::consts::PI;

/// The still-gas case: `count` particles of `d` m, ghost contacts, Poisson placement.
fn still(count: usize, d: f64, extra: &[&str]) -> sootpath::input::config::Case {
    let mut o = vec![
        "motion.model=\"still\"".to_string(),
        format!("particles.count={count}"),
        format!("particles.diameter_m={d:e}"),
        "particles.placement=\"poisson\"".to_string(),
        "collision.ghost=true".to_string(),
    ];
    o.extend(extra.iter().map(|s| s.to_string()));
    let o: Vec<&str> = o.iter().map(|s| s.as_str()).collect();
    common::case("cases/paper/baseline.toml", &o)
}

/// Sum of every particle's displacement over the steps so far, unwrapped
/// across the periodic faces (by id).
struct Tracker {
    offset: Vec<Vec3>,
    last: Vec<Vec3>,
}

impl Tracker {
    fn new(sim: &Simulation) -> Tracker {
        let n = sim.particles.len();
        let mut t = Tracker {
            offset: vec![Vec3::zeros(); n],
            last: vec![Vec3::zeros(); n],
        };
        for (k, &id) in sim.particles.id.iter().enumerate() {
            t.last[id as usize] = sim.particles.pos[k];
        }
        t
    }

    fn advance(&mut self, sim: &mut Simulation) {
        sim.advance().unwrap();
        let bx = sim.settings.bx;
        for (k, &id) in sim.particles.id.iter().enumerate() {
            let i = id as usize;
            let x = sim.particles.pos[k];
            self.offset[i] += bx.min_image(&self.last[i], &x);
            self.last[i] = x;
        }
    }

    fn mean_square(&self) -> f64 {
        self.offset.iter().map(|o| o.norm_squared()).sum::<f64>() / self.offset.len() as f64
    }

    fn mean(&self) -> Vec3 {
        self.offset.iter().sum::<Vec3>() / self.offset.len() as f64
    }
}

fn simulation(case: &sootpath::input::config::Case) -> Simulation {
    let settings = resolve(case).unwrap_or_else(|e| panic!("{e}")).settings;
    let n = case.particles.count.unwrap();
    let p = Particles::place_diameters(
        vec![case.particles.diameter_m(); n],
        case.particles.placement,
        &settings.bx,
        case.run.seed,
    )
    .unwrap();
    let mut sim = Simulation::new(settings, p);
    sim.sort_into_cells();
    sim
}

#[test]
fn a_particle_settles_at_its_terminal_velocity_and_approaches_it_exactly() {
    let (d, rho, g) = (6e-6, 2250.0, 9.81);
    let case = still(
        50,
        d,
        &["forces.gravity_m_s2=[0.0, -9.81, 0.0]", "run.dt_s=2e-5"],
    );
    let mut sim = simulation(&case);
    let gas = sim.settings.gas;
    let vt = terminal_speed(d, rho, g, &gas);
    // It starts settling at its terminal velocity (one fixed-point pass of the drag law).
    for v in &sim.particles.vel {
        assert!((v.y / -vt - 1.0).abs() < 1e-5, "{} against {vt}", v.y);
        assert_eq!((v.x, v.z), (0.0, 0.0));
    }
    // From rest, v(t) = v_t (1 - e^{-t/tau}) and the drop is v_t (t - tau (1 - e^{-t/tau})).
    for v in sim.particles.vel.iter_mut() {
        *v = Vec3::zeros();
    }
    let mut tracker = Tracker::new(&sim);
    let steps = 40;
    for _ in 0..steps {
        tracker.advance(&mut sim);
    }
    let t = steps as f64 * 2e-5;
    // The slip grows from 0: tau_p varies by the Schiller-Naumann factor
    // (Re_p = 1e-3 here, a change of 1.3e-3): the tolerance allows it.
    let tau = relaxation_time(d, rho, vt, &gas);
    let e = (-t / tau).exp();
    for v in &sim.particles.vel {
        assert!((v.y / (-vt * (1.0 - e)) - 1.0).abs() < 2e-3, "{}", v.y);
    }
    let drop = tracker.mean().y;
    let expect = -vt * (t - tau * (1.0 - e));
    assert!(
        (drop / expect - 1.0).abs() < 2e-3,
        "{drop} against {expect}"
    );
    assert_eq!(sim.counts.collisions, 0, "equal sizes settle together");
    // About 2.5 mm/s for 6 um soot in air at 20 C (tau_p g).
    assert!((vt - 2.5e-3).abs() < 0.15e-3, "{vt}");
}

#[test]
fn the_brownian_velocity_variance_is_kt_over_m_and_the_displacement_follows_ornstein() {
    let d = 2e-6;
    // Short steps (0.1 tau) then long ones (10 tau).
    for (dt, steps) in [(3e-6, 6), (3e-4, 20)] {
        let case = still(
            3000,
            d,
            &[
                "forces.brownian=true",
                &format!("run.dt_s={dt:e}"),
                "run.seed=7",
            ],
        );
        let mut sim = simulation(&case);
        let gas = sim.settings.gas;
        let th = Thermal {
            temperature_k: gas.temperature_k,
            density_kg_m3: 2250.0,
            seed: 0,
        };
        let s = th.velocity_variance(d);
        let m = 2250.0 * PI / 6.0 * d * d * d;
        assert!((s / (BOLTZMANN_J_K * 293.15 / m) - 1.0).abs() < 1e-12);
        let tau = relaxation_time(d, 2250.0, 0.0, &gas);
        let diff = s * tau;
        let mut tracker = Tracker::new(&sim);
        for _ in 0..steps {
            tracker.advance(&mut sim);
        }
        let n = sim.particles.len() as f64;
        let var = sim
            .particles
            .vel
            .iter()
            .map(|v| v.norm_squared())
            .sum::<f64>()
            / (3.0 * n);
        // The sample variance of 3n normals: standard error (2 / 3n)^1/2.
        let se = (2.0 / (3.0 * n)).sqrt();
        assert!(
            (var / s - 1.0).abs() < 4.0 * se,
            "dt {dt}: {var:e} against {s:e}"
        );
        // Ornstein: <|x|^2> = 6 D (t - tau (1 - e^{-t/tau})) from the equilibrium velocity.
        let t = steps as f64 * dt;
        let msd = 6.0 * diff * (t - tau * (1.0 - (-t / tau).exp()));
        let ratio = tracker.mean_square() / msd;
        assert!((ratio - 1.0).abs() < 4.0 * se, "dt {dt}: msd ratio {ratio}");
        if dt < tau {
            // Short times: ballistic, 3 (k T / m) t^2 to within the curvature.
            assert!((tracker.mean_square() / (3.0 * s * t * t) - 1.0).abs() < 0.25);
        } else {
            // Long times: diffusive, 6 D t less 6 D tau.
            assert!((msd / (6.0 * diff * t) - 1.0).abs() < 0.2);
        }
    }
}

#[test]
fn the_theory_counts_name_each_mechanism_that_is_on() {
    let case = still(
        4000,
        4e-6,
        &[
            "particles.second={ count = 4000, diameter_m = 8e-6 }",
            "forces.gravity_m_s2=[0.0, 0.0, -9.81]",
            "forces.brownian=true",
            "run.dt_s=1e-4",
            "run.end_time_s=1e-2",
        ],
    );
    let r = resolve(&case).unwrap();
    let th = r.theory;
    let gas = r.settings.gas;
    let (v1, v2) = (
        terminal_speed(4e-6, 2250.0, 9.81, &gas),
        terminal_speed(8e-6, 2250.0, 9.81, &gas),
    );
    // Only unlike pairs settle into each other.
    let expect = 4000.0 * 4000.0 * PI * (6e-6f64).powi(2) * (v2 - v1) * 1e-2 / 1e-9;
    let grav = th.gravitational_collisions.unwrap();
    assert!(
        (grav / expect - 1.0).abs() < 1e-12,
        "{grav} against {expect}"
    );
    let (b, steady) = (
        th.brownian_collisions.unwrap(),
        th.brownian_steady_collisions.unwrap(),
    );
    assert!(b > steady && steady > 0.0);
    // Off: nothing reported.
    let off = resolve(&still(100, 4e-6, &[])).unwrap().theory;
    assert_eq!(off.gravitational_collisions, None);
    assert_eq!(off.brownian_collisions, None);
}

#[test]
fn forces_are_refused_where_they_have_no_meaning() {
    let base = common::repo("cases/paper/baseline.toml");
    for (overrides, key, words) in [
        (
            vec![
                "motion.model=\"ballistic\"",
                "motion.velocity_std_m_s=0.1",
                "forces.gravity_m_s2=[0.0, 0.0, -9.81]",
            ],
            "forces.gravity_m_s2",
            "no gas drag",
        ),
        (
            vec![
                "motion.model=\"correlated\"",
                "motion.tracer=true",
                "forces.brownian=true",
            ],
            "forces.brownian",
            "follow the gas exactly",
        ),
        (
            vec!["collision.detection=\"stochastic\"", "forces.brownian=true"],
            "forces.brownian",
            "diffusive",
        ),
        (
            vec![
                "collision.detection=\"stochastic\"",
                "collision.partner_correlation=\"sommerfeld\"",
                "forces.gravity_m_s2=[0.0, 0.0, -9.81]",
            ],
            "forces.gravity_m_s2",
            "mean of its own",
        ),
        (
            vec!["forces.gravity_m_s2=[0.0, nan, -9.81]"],
            "forces.gravity_m_s2",
            "finite",
        ),
        (vec!["forces.drag=true"], "forces", "drag"),
    ] {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let e = sootpath::input::config::Case::load(&base, &o)
            .expect_err(&format!("{overrides:?} was accepted"))
            .to_string();
        assert!(e.contains(key) && e.contains(words), "{overrides:?}: {e}");
    }
    // Gravity with stochastic detection of real partners has a meaning: the
    // relative velocity of the draw carries the settling difference.
    let o = vec![
        "collision.detection=\"stochastic\"".to_string(),
        "forces.gravity_m_s2=[0.0, 0.0, -9.81]".to_string(),
    ];
    sootpath::input::config::Case::load(&base, &o).unwrap();
}

#[test]
fn coarse_brownian_steps_are_warned_of() {
    let r = resolve(&still(
        100,
        2e-6,
        &[
            "forces.brownian=true",
            "run.dt_s=1e-2",
            "run.end_time_s=0.1",
        ],
    ))
    .unwrap();
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("forces.brownian") && w.contains("run.dt_s <=")),
        "{:?}",
        r.warnings
    );
    let r = resolve(&still(
        100,
        2e-6,
        &["forces.brownian=true", "run.dt_s=1e-5"],
    ))
    .unwrap();
    assert!(!r.warnings.iter().any(|w| w.contains("forces.brownian")));
}
