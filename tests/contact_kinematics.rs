//! Collisions at the velocity of contact (docs/model.md sections 4-6): one
//! collision per encounter whatever the step, restitution that means e
//! wherever in the step the contact falls, eq. (1) drawn once per encounter,
//! and a merged particle that keeps a fluid velocity seen of full variance.

mod common;

use common::{case, run_case};
use sootpath::input::config::Case;
use sootpath::physics::drag::relaxation_time;
use sootpath::physics::gas::Gas;
use std::collections::HashSet;
use std::path::Path;

const D: f64 = 5e-6;
const T: f64 = 293.15;

/// A case of the particles in `rows` (x, y, z, vx, vy, vz, d) in a box of
/// edge `edge`, with the fluid at rest (tiny given k and epsilon).
fn state_case(dir: &Path, rows: &[[f64; 7]], edge: f64, extra: &str) -> Case {
    let mut csv = String::from("x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,diameter_m\n");
    for r in rows {
        let cells: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    std::fs::write(dir.join("state.csv"), csv).unwrap();
    let text = format!(
        "version = 1\n[particles]\ninitial_state_file = \"state.csv\"\n[domain]\nedge_m = {edge:e}\n\
         [gas]\nvelocity_m_s = 2.0\ntemperature_k = {T}\n\
         [turbulence]\nsource = \"given\"\nk_m2_s2 = 1e-20\nepsilon_m2_s3 = 1e-20\n{extra}"
    );
    let path = dir.join("case.toml");
    std::fs::write(&path, text).unwrap();
    Case::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"))
}

/// Relaxation time of a 5 um particle at slip `v`, as the step computes it.
fn tau(v: f64) -> f64 {
    relaxation_time(D, 2250.0, v, &Gas::air(T, 101325.0))
}

#[test]
fn a_slow_head_on_pair_collides_once_at_a_long_step() {
    // dt = 2e-4 s is about 1.1 tau_p: before the velocities of contact were
    // used, this pair collided 14 times at one instant.
    let dir = tempfile::tempdir().unwrap();
    let rows = [
        [4e-5, 5e-5, 5e-5, 0.05, 0.0, 0.0, D],
        [6e-5, 5e-5, 5e-5, -0.05, 0.0, 0.0, D],
    ];
    let c = state_case(
        dir.path(),
        &rows,
        1e-4,
        "[run]\ndt_s = 2e-4\nend_time_s = 2e-3\n[collision]\nagglomeration = false\n",
    );
    let r = run_case(&c, 1);
    assert_eq!(r.sim.counts.collisions, 1, "{:?}", r.sim.counts);
    // Contacts are exact on the paths at any dt / tau_p: a step past tau_p
    // is no longer warned about (T_L is far longer here; the one warning is
    // that a single collision gives no precise f_c).
    assert!(
        r.resolved
            .warnings
            .iter()
            .all(|w| !w.contains("tau_p") && !w.contains("run.dt_s")),
        "{:?}",
        r.resolved.warnings
    );
    // Friction collisions lose energy and the pair ends apart.
    let p = &r.sim.particles;
    assert!(r.sim.settings.bx.min_image(&p.pos[0], &p.pos[1]).norm() > D);
}

#[test]
fn restitution_means_e_wherever_the_contact_falls() {
    let v = 0.1; // each particle's speed towards the other, m/s
    let e = 0.5;
    for dt_over_tau in [0.28, 1.0] {
        for f in [0.02, 0.25, 0.5, 0.75, 0.98] {
            let tau = tau(v);
            let dt = dt_over_tau * tau;
            // On the exact paths the gap closes by 2 v tau (1 - e^{-t/tau}) by
            // time t: the gap that closes at f of the step.
            let gap = 2.0 * v * tau * (1.0 - (-f * dt / tau).exp());
            let (c, h) = (5e-5, 0.5 * (D + gap));
            let dir = tempfile::tempdir().unwrap();
            let rows = [
                [c - h, c, c, v, 0.0, 0.0, D],
                [c + h, c, c, -v, 0.0, 0.0, D],
            ];
            let extra = format!(
                "[run]\ndt_s = {dt:e}\nend_time_s = {dt:e}\n[collision]\nagglomeration = false\nrestitution = {e}\n"
            );
            let r = run_case(&state_case(dir.path(), &rows, 1e-4, &extra), 1);
            assert_eq!(r.sim.events.len(), 1, "dt/tau {dt_over_tau}, f {f}");
            let ev = r.sim.events[0];
            let tc = ev.time;
            assert!(
                (tc / dt - f).abs() < 1e-6,
                "contact at {} of the step, wanted {f}",
                tc / dt
            );
            // Before contact: each particle decays from v as exp(-t/tau).
            let before = 2.0 * v * (-tc / tau).exp();
            assert!(
                (ev.normal_velocity / before - 1.0).abs() < 1e-6,
                "{} vs {before}",
                ev.normal_velocity
            );
            // After: the end-of-step velocities decayed from the contact on.
            let p = &r.sim.particles;
            let (i, j) = if p.id[0] == 0 { (0, 1) } else { (1, 0) };
            let closing_end = p.vel[i].x - p.vel[j].x;
            let after = closing_end * ((dt - tc) / tau).exp();
            let ratio = -after / ev.normal_velocity;
            assert!(
                (ratio / e - 1.0).abs() < 0.01,
                "dt = {dt_over_tau} tau_p, contact at {f} of the step: restitution acts as {ratio}, not {e}"
            );
            // Kinetic energy at contact does not rise.
            assert!(after.abs() <= ev.normal_velocity);
        }
    }
}

#[test]
fn a_dilute_box_at_a_long_step_never_repeats_a_pair_at_one_instant() {
    // 20000 particles in a 1 cm box at dt = 2e-4 s, agglomeration off: this
    // aborted after a million contacts of one pair before.
    let c = case(
        "cases/paper/baseline.toml",
        &[
            "particles.count=20000",
            "domain.edge_m=1e-2",
            "run.dt_s=2e-4",
            "run.end_time_s=2e-3",
            "collision.agglomeration=false",
        ],
    );
    let r = run_case(&c, 2);
    let mut seen = HashSet::new();
    for e in &r.sim.events {
        let key = (e.id1.min(e.id2), e.id1.max(e.id2), e.time.to_bits());
        assert!(
            seen.insert(key),
            "pair {:?} twice at t = {}",
            (e.id1, e.id2),
            e.time
        );
    }
    assert_eq!(r.sim.counts.agglomerations, 0);
}

#[test]
fn paper_mode_draws_once_per_encounter() {
    // Two particles pass through each other (eq. (1)'s P_c ~ 3e-5 turns the
    // contact down) and meet again once per box crossing of their relative
    // motion: 0.2 m/s in a 1e-4 m box, first contact at 7.5e-5 s, then every
    // 5e-4 s, so 4 encounters in 2e-3 s, each about 50 steps long.
    let dir = tempfile::tempdir().unwrap();
    let rows = [
        [4e-5, 5e-5, 5e-5, 0.1, 0.0, 0.0, D],
        [6e-5, 5e-5, 5e-5, -0.1, 0.0, 0.0, D],
    ];
    let extra = "[run]\ndt_s = 1e-6\nend_time_s = 2e-3\n\
                 [motion]\nmodel = \"ballistic\"\nvelocity_std_m_s = 0.1\n\
                 [collision]\ndetection = \"paper\"\n";
    let r = run_case(&state_case(dir.path(), &rows, 1e-4, extra), 1);
    let k = r.sim.counts;
    assert_eq!(k.paper_draws, 4, "{k:?}");
    assert_eq!(k.paper_rejected_contacts, 4, "{k:?}");
    assert_eq!(k.collisions, 0);
}

#[test]
fn a_merged_particle_keeps_a_fluid_velocity_seen_of_full_variance() {
    // 2197 pairs, far apart, each touching and closing at 0.02 m/s (below
    // v_cr = 0.075 m/s), so every pair merges in the first step whatever its
    // fluid velocities seen (dt = 0.03 tau_p: the fluid barely moves them).
    // Under langevin each part's fluid velocity seen has variance u'^2; a
    // mass-weighted mean of the two independent parts would give u'^2/2.
    let (edge, n) = (1e-3, 13);
    let h = edge / n as f64;
    let mut rows = Vec::new();
    for k in 0..n * n * n {
        let x = [k / (n * n), k / n % n, k % n].map(|c| (c as f64 + 0.3) * h);
        rows.push([x[0], x[1], x[2], 0.01, 0.0, 0.0, D]);
        rows.push([x[0] + D + 5e-8, x[1], x[2], -0.01, 0.0, 0.0, D]);
    }
    let dir = tempfile::tempdir().unwrap();
    let base = case("cases/paper/baseline.toml", &[]);
    let mut c = state_case(
        dir.path(),
        &rows,
        edge,
        "[run]\ndt_s = 5e-6\nend_time_s = 5e-6\n",
    );
    c.turbulence = base.turbulence.clone();
    let r = run_case(&c, 2);
    assert_eq!(
        r.sim.counts.agglomerations,
        (n * n * n) as u64,
        "{:?}",
        r.sim.counts
    );
    let u2 = r.resolved.turbulence.u_rms_m_s.powi(2);
    let us = &r.sim.particles.us;
    let components = 3 * us.len();
    let ratio = us.iter().map(|u| u.norm_squared()).sum::<f64>() / components as f64 / u2;
    // 4.5 standard errors of a variance estimated from normal components.
    let tol = 4.5 * (2.0 / components as f64).sqrt();
    assert!(
        (ratio - 1.0).abs() < tol,
        "merged particles see <u_s^2>/u'^2 = {ratio} (tolerance {tol})"
    );
}

#[test]
fn initial_state_file_errors_name_the_file_and_what_was_expected() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("state.csv"),
        "x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,diameter_m\n4e-5,5e-5,5e-5,0,0,0,5e-6\n4.2e-5,5e-5,5e-5,0,0,0,5e-6\n",
    )
    .unwrap();
    let path = dir.path().join("case.toml");
    let base =
        "version = 1\n[domain]\nedge_m = 1e-4\n[gas]\nvelocity_m_s = 2.0\ntemperature_k = 293.15\n\
                [run]\ndt_s = 1e-6\nend_time_s = 1e-5\n";
    std::fs::write(
        &path,
        format!("{base}[particles]\ninitial_state_file = \"state.csv\"\n"),
    )
    .unwrap();
    let e = Case::load(&path, &[]).unwrap_err().to_string();
    assert!(e.contains("state.csv") && e.contains("overlap"), "{e}");
    std::fs::write(
        &path,
        format!("{base}[particles]\ninitial_state_file = \"state.csv\"\ncount = 2\n"),
    )
    .unwrap();
    let e = Case::load(&path, &[]).unwrap_err().to_string();
    assert!(
        e.contains("particles.count") && e.contains("one or the other"),
        "{e}"
    );
    std::fs::write(&path, format!("{base}[particles]\ndiameter_m = 5e-6\n")).unwrap();
    let e = Case::load(&path, &[]).unwrap_err().to_string();
    assert!(
        e.contains("particles.count") && e.contains("missing"),
        "{e}"
    );
}

#[test]
fn a_head_on_pair_meets_at_the_exact_time_and_speed_at_a_step_past_tau_p() {
    // Two 5 um particles 15 um apart (centres), 0.05 m/s each towards the
    // other, in still gas. On the exact paths (Stokes drag with the slip
    // correction of the step's start) they meet at
    // t = -tau ln(1 - (15 - 5) um / (2 v tau)), closing at 2 v e^{-t/tau}.
    let v = 0.05;
    let t_p = tau(v);
    let exact_t = -t_p * (1.0 - 10e-6 / (2.0 * v * t_p)).ln();
    let exact_u = 2.0 * v * (-exact_t / t_p).exp();
    let rows = [
        [4.25e-5, 5e-5, 5e-5, v, 0.0, 0.0, D],
        [5.75e-5, 5e-5, 5e-5, -v, 0.0, 0.0, D],
    ];
    let contact_at = |dt: f64| {
        let dir = tempfile::tempdir().unwrap();
        let extra = format!(
            "[run]\ndt_s = {dt:e}\nend_time_s = {:e}\n[collision]\nagglomeration = false\n",
            dt * (1.0 + (4.0 * t_p / dt).ceil())
        );
        let r = run_case(&state_case(dir.path(), &rows, 1e-4, &extra), 1);
        assert_eq!(r.sim.events.len(), 1, "dt {dt}");
        (r.sim.events[0].time, r.sim.events[0].normal_velocity)
    };
    // The fine step re-evaluates the slip correction every step, the long
    // one holds it from the start: they differ by less than that correction
    // (under 1 % at this slip Reynolds number of 0.02).
    let (t_fine, u_fine) = contact_at(t_p / 64.0);
    for dt in [1.12 * t_p, 3.0 * t_p] {
        let (t, u) = contact_at(dt);
        assert!(
            (t / exact_t - 1.0).abs() < 1e-6,
            "dt {dt}: contact at {t}, exact {exact_t}"
        );
        assert!(
            (u / exact_u - 1.0).abs() < 1e-6,
            "dt {dt}: speed {u}, exact {exact_u}"
        );
        assert!(
            (t / t_fine - 1.0).abs() < 0.01,
            "dt {dt}: {t} against {t_fine} at tau_p/64"
        );
        assert!(
            (u / u_fine - 1.0).abs() < 0.01,
            "dt {dt}: {u} against {u_fine} at tau_p/64"
        );
    }
}

#[test]
fn the_step_limit_is_the_flows() {
    // The baseline (T_L = 0.131 s, tau_eta = 0.0219 s, tau_p = 1.8e-4 s).
    let warned = |o: &[&str]| -> Vec<String> {
        let c = case("cases/paper/baseline.toml", o);
        sootpath::run::resolve(&c).unwrap().warnings
    };
    // Eleven tau_p (0.015 T_L, 0.09 tau_eta): no warning.
    let long = "run.end_time_s=0.1";
    assert!(warned(&["run.dt_s=2e-3", long]).is_empty());
    assert!(warned(&["run.dt_s=2e-3", long, "motion.model=\"correlated\""]).is_empty());
    // Past 0.05 T_L under langevin, past 0.1 tau_eta under correlated.
    let w = warned(&["run.dt_s=1e-2", long]);
    assert!(w.iter().any(|w| w.contains("0.05 T_L")), "{w:?}");
    let w = warned(&["run.dt_s=2.5e-3", long, "motion.model=\"correlated\""]);
    assert!(w.iter().any(|w| w.contains("0.1 tau_eta")), "{w:?}");
}
