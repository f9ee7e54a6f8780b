//! The outcome of a contact applied to the state of the step (docs/model.md
//! section 6): the paper's eq. (1) draw, the critical-velocity test of
//! eq. (2)-(3), a merge or a friction collision, and its record.

use crate::collision::outcome::{friction_collision, merge, Contact, CriticalDiameter};
use crate::fluid::path::Path;
use crate::fluid::MergedParticle;
use crate::periodic::Vec3;
use crate::rng::{stream, Purpose};
use crate::simulation::{toward, CollisionEvent, DetectionMode, Outcome, Simulation};
use rand::Rng;
use std::f64::consts::PI;

impl Simulation {
    /// The outcome of the contact of storage indices i < j at time t, found
    /// on the exact paths of the step, at the particles' positions and
    /// velocities at that moment, so restitution means e wherever in the step
    /// the contact falls.
    pub(crate) fn resolve_contact(&mut self, i: usize, j: usize, t: f64) {
        if self.settings.ghost {
            self.ghost_contact(i, j, t);
            return;
        }
        let dt = self.settings.dt;
        let (oi, oj) = (self.offset_at(i, t), self.offset_at(j, t));
        let r = self
            .settings
            .bx
            .min_image(&self.particles.pos[i], &self.particles.pos[j])
            + oj
            - oi;
        let (vi, vj) = (self.velocity_at(i, t), self.velocity_at(j, t));
        let (di, dj) = (self.particles.diameter[i], self.particles.diameter[j]);
        let (id_i, id_j) = (self.particles.id[i], self.particles.id[j]);
        let n = r.normalize();
        let contact = Contact {
            n,
            v1: vi,
            v2: vj,
            m1: self.settings.material.mass(di),
            m2: self.settings.material.mass(dj),
        };
        let u = contact.normal_speed();
        if u <= 0.0 || !n.iter().all(|c| c.is_finite()) {
            // The secants meet but the particles themselves are not approaching
            // (or touch at round-off): no collision; the pair passes.
            self.encounters.insert(i, j);
            self.counts.touches_without_approach += 1;
            return;
        }
        if self.settings.detection == DetectionMode::Paper {
            // eq. (1) as printed, drawn once per encounter:
            // P_c = (pi/4)(d1 + d2)^2 |V1 - V2| n_p dt, n_p = N_p / V_box.
            let n_p = self.n_alive as f64 / self.settings.bx.volume();
            let p_c = PI / 4.0 * (di + dj).powi(2) * (vi - vj).norm() * n_p * dt;
            let (a, b) = (id_i as u64, id_j as u64);
            let mut rng = stream(
                self.settings.seed,
                Purpose::PaperProbability,
                a << 32 | b,
                self.step ^ t.to_bits(),
            );
            self.counts.paper_draws += 1;
            if rng.gen::<f64>() >= p_c {
                self.counts.paper_rejected_contacts += 1;
                self.encounters.insert(i, j);
                return;
            }
        }
        let v_cr = self.critical_velocity(di, dj);
        if self.settings.agglomeration && u <= v_cr {
            self.merge_pair(i, j, t, &contact, v_cr);
        } else {
            let rebound = friction_collision(
                &contact,
                self.settings.material.restitution,
                self.settings.material.friction,
            );
            self.record(i, j, t, &contact, v_cr, rebound.regime.into(), None);
            for (k, v) in [(i, rebound.v1), (j, rebound.v2)] {
                let (us, tau) = (self.toward_of(k), self.tau[k]);
                self.paths[k] = Path::start(t, self.offset_at(k, t), v, us, tau, dt);
                self.particles.vel[k] = v;
                self.queue.invalidate(k);
                self.search
                    .path_changed(k, &self.paths[k], self.particles.diameter[k], dt);
            }
            // A rebound without normal separation (e = 0 with sliding) leaves
            // the pair touching: an encounter until apart, so that it is not
            // taken for a new contact at the same instant.
            if r.dot(&(rebound.v2 - rebound.v1)) <= 0.0 {
                self.encounters.insert(i, j);
            }
            self.retest(i, t);
            self.retest(j, t);
        }
    }

    /// Particle k's own velocity at time t into the step. In trajectory
    /// modes a particle's velocity in storage is its velocity at the start of
    /// its current path.
    fn velocity_at(&self, k: usize, t: f64) -> Vec3 {
        let p = &self.particles;
        self.paths[k].velocity_at(t, p.vel[k], self.toward_of(k), self.tau[k])
    }

    /// What particle k relaxes toward over the step.
    fn toward_of(&self, k: usize) -> Vec3 {
        toward(&self.settings.forces, &self.target, &self.particles.us)[k]
    }

    /// Particle k's offset from its start-of-step position at time t into
    /// the step, on its exact path.
    fn offset_at(&self, k: usize, t: f64) -> Vec3 {
        let p = &self.particles;
        let dt = self.settings.dt;
        self.paths[k]
            .offset_at(t, dt, p.vel[k], self.toward_of(k), self.tau[k])
            .0
    }

    fn critical_velocity(&self, d1: f64, d2: f64) -> f64 {
        match self.settings.critical_diameter {
            CriticalDiameter::DomainMean => self
                .settings
                .material
                .critical_velocity_eq2(self.mean_diameter()),
            CriticalDiameter::Pair => self.settings.material.critical_velocity_pair(d1, d2),
        }
    }

    /// Counts and logs one collision of storage indices i and j at `t` into
    /// the step; `merged` names the survivor and its new diameter.
    #[allow(clippy::too_many_arguments)]
    fn record(
        &mut self,
        i: usize,
        j: usize,
        t: f64,
        c: &Contact,
        v_cr: f64,
        outcome: Outcome,
        merged: Option<(usize, f64)>,
    ) {
        let k = &mut self.counts;
        k.collisions += 1;
        match outcome {
            Outcome::Agglomeration => k.agglomerations += 1,
            Outcome::FrictionSliding => {
                k.friction_collisions += 1;
                k.friction_sliding += 1;
            }
            Outcome::FrictionNonSliding => {
                k.friction_collisions += 1;
                k.friction_non_sliding += 1;
            }
            Outcome::Ghost => k.ghost_contacts += 1,
        }
        let p = &self.particles;
        self.events.push(CollisionEvent {
            time: self.time + t,
            step: self.step,
            id1: p.id[i],
            id2: p.id[j],
            d1: p.diameter[i],
            d2: p.diameter[j],
            normal_velocity: c.normal_speed(),
            tangential_velocity: c.tangential_speed(),
            critical_velocity: v_cr,
            outcome,
            survivor: merged.map(|(a, _)| p.id[a]),
            diameter_after: merged.map_or(f64::NAN, |(_, d)| d),
        });
    }

    /// The survivor of a merge first: the larger particle, or for equal
    /// diameters the lower id (docs/model.md section 6).
    fn survivor_first(&self, i: usize, j: usize) -> (usize, usize) {
        let p = &self.particles;
        let (di, dj) = (p.diameter[i], p.diameter[j]);
        if di > dj || (di == dj && p.id[i] < p.id[j]) {
            (i, j)
        } else {
            (j, i)
        }
    }

    /// Eq. (3) satisfied: the larger particle (equal: the lower id) absorbs the other.
    fn merge_pair(&mut self, i: usize, j: usize, t: f64, c: &Contact, v_cr: f64) {
        let dt = self.settings.dt;
        let p = &self.particles;
        let (di, dj) = (p.diameter[i], p.diameter[j]);
        let (a, b) = self.survivor_first(i, j);
        let (va, vb) = (self.velocity_at(a, t), self.velocity_at(b, t));
        let (oa, ob) = (self.offset_at(a, t), self.offset_at(b, t));
        let r_ab = self.settings.bx.min_image(&p.pos[a], &p.pos[b]) + ob - oa;
        let m = merge(p.diameter[a], p.diameter[b], &va, &vb, &r_ab);
        let position = p.pos[a] + oa + m.offset_from_1;
        let survivor_seen = p.us[a];
        self.record(
            i,
            j,
            t,
            c,
            v_cr,
            Outcome::Agglomeration,
            Some((a, m.diameter)),
        );
        // What the merged particle sees is the motion model's to say (docs/correlated.md
        // section 5); under langevin the survivor keeps its own fluid velocity seen.
        let (us, tau) = self.fluid.merged(&MergedParticle {
            position,
            velocity: m.velocity,
            diameter_m: m.diameter,
            survivor_seen,
        });
        let mut velocity = m.velocity;
        let forces = self.settings.forces;
        let target = if forces.active() {
            let id = self.particles.id[a];
            let target = forces.merged(self.step, t, dt, id, m.diameter, tau, us, &mut velocity);
            self.target[a] = target;
            target
        } else {
            us
        };
        self.paths[a] = Path::start(t, oa + m.offset_from_1, velocity, target, tau, dt);
        self.particles.diameter[a] = m.diameter;
        self.particles.vel[a] = velocity;
        self.particles.us[a] = us;
        self.tau[a] = tau;
        self.alive[b] = false;
        self.queue.invalidate(a);
        self.sum_d += m.diameter - di - dj;
        self.n_alive -= 1;
        self.search.path_changed(a, &self.paths[a], m.diameter, dt);
        self.retest(a, t);
    }

    /// `collision.ghost`: a contact is counted when two surfaces meet from
    /// outside, and nothing else happens; a pair that starts the step already
    /// overlapping (passing through, or placed so) is in an encounter already
    /// counted, or one that never began as a contact.
    fn ghost_contact(&mut self, i: usize, j: usize, t: f64) {
        let p = &self.particles;
        let contact = 0.5 * (p.diameter[i] + p.diameter[j]);
        if t == 0.0 && self.settings.bx.min_image(&p.pos[i], &p.pos[j]).norm() < contact {
            return;
        }
        // Recorded like a collision (events.csv), so that the contacts of a
        // ghost run can be split by the pair's sizes and speeds afterwards.
        let contact = Contact {
            n: (self.settings.bx.min_image(&p.pos[i], &p.pos[j]) + self.offset_at(j, t)
                - self.offset_at(i, t))
            .normalize(),
            v1: self.velocity_at(i, t),
            v2: self.velocity_at(j, t),
            m1: self.settings.material.mass(p.diameter[i]),
            m2: self.settings.material.mass(p.diameter[j]),
        };
        let v_cr = self.critical_velocity(p.diameter[i], p.diameter[j]);
        self.record(i, j, t, &contact, v_cr, Outcome::Ghost, None);
    }

    pub(crate) fn stochastic_outcome(&mut self, i: usize, j: usize, n: Vec3) {
        let p = &self.particles;
        let (di, dj) = (p.diameter[i], p.diameter[j]);
        let contact = Contact {
            n,
            v1: p.vel[i],
            v2: p.vel[j],
            m1: self.settings.material.mass(di),
            m2: self.settings.material.mass(dj),
        };
        let v_cr = self.critical_velocity(di, dj);
        if self.settings.agglomeration && contact.normal_speed() <= v_cr {
            let (a, b) = self.survivor_first(i, j);
            let r_ab = self.settings.bx.min_image(&p.pos[a], &p.pos[b]);
            let m = merge(p.diameter[a], p.diameter[b], &p.vel[a], &p.vel[b], &r_ab);
            let pos = self.settings.bx.wrap(p.pos[a] + m.offset_from_1);
            let dt = self.settings.dt;
            self.record(
                i,
                j,
                dt,
                &contact,
                v_cr,
                Outcome::Agglomeration,
                Some((a, m.diameter)),
            );
            let q = &mut self.particles;
            q.pos[a] = pos;
            q.vel[a] = m.velocity;
            q.diameter[a] = m.diameter;
            self.alive[b] = false;
            self.sum_d += m.diameter - di - dj;
            self.n_alive -= 1;
        } else {
            let rebound = friction_collision(
                &contact,
                self.settings.material.restitution,
                self.settings.material.friction,
            );
            let dt = self.settings.dt;
            self.record(i, j, dt, &contact, v_cr, rebound.regime.into(), None);
            self.particles.vel[i] = rebound.v1;
            self.particles.vel[j] = rebound.v2;
        }
    }
}
