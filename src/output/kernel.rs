//! The collision kernel of a ghost run (`summary.json`'s `kernel`,
//! docs/dns.md section 8): the counted kernel Gamma_12 = N_c V / (N_1 N_2 t)
//! (N(N-1)/2 pairs for like sizes) with its exact Poisson interval, and the
//! kinematic one, 2 pi R^2 <|w_r|> g(R), from the pairs in a thin shell
//! R <= r < R + dR sampled at regular times, per size pair and pooled.
//!
//! The sampler is kept with the run (and in its checkpoints); its counts
//! are exact integers and sums taken in a fixed order, so the block is the
//! same for any thread count and after a resume.

use crate::collision::shell_pairs::{ShellPairs, ShellSpec, Tag};
use crate::input::config::{Case, Detection, KernelSpec};
use crate::periodic::Vec3;
use crate::physics::kinetic::{mean_relative_speed, saffman_turner_constant};
use crate::physics::uncertainty::{poisson_ci95, t95};
use crate::run::RunResult;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::f64::consts::PI;

/// Batches in time of the shell samples.
pub const TIME_BATCHES: usize = 20;
/// Groups of pairs, by the sum of the two ids modulo this.
pub const PAIR_GROUPS: usize = 20;
/// The most distinct initial diameters a kernel is given for, per size pair.
pub const MAX_CLASSES: usize = 4;

/// Shell pairs over some samples: their count and the sum of their |w_r|, m/s.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct Acc {
    pairs: u64,
    sum_abs_wr: f64,
}

/// The default sampling interval keeps at least this many samples in the window.
pub const MIN_SAMPLES: u64 = 100;

/// The first step sampled: the first at or after `kernel.start_time_s`, and not step 0.
fn first_step_of(spec: &KernelSpec, dt: f64) -> u64 {
    ((spec.start_time_s / dt * (1.0 - 1e-12)).ceil() as u64).max(1)
}

/// The speed at which pairs near contact approach or part, which sets how
/// long one stays in the shell, for the default sampling interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReferenceSpeed {
    /// The smallest eddies' shear (eps/nu)^1/2, 1/s: times the contact
    /// distance (`correlated`, `dns`).
    Shear(f64),
    /// A velocity scale, m/s (`langevin`, `ballistic`: the per-component std).
    Speed(f64),
    /// None known (`still`): every step.
    None,
}

/// What a ghost run accumulates for its kernel as it goes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct KernelSampler {
    /// Why there is no kernel (the block then holds only this note).
    skipped: Option<String>,
    spec: KernelSpec,
    /// Distinct initial diameters, ascending, m, and how many of each.
    diameters_m: Vec<f64>,
    counts: Vec<u64>,
    /// Each id's size class.
    class_of_id: Vec<u8>,
    /// The real number density the rate is set at, per m^3, and where it came from.
    number_density_per_m3: f64,
    density_source: String,
    /// Steps between samples, the first step sampled, the samples planned
    /// and taken, and the batches they fall in.
    every: u64,
    first_step: u64,
    planned: u64,
    taken: u64,
    batches: usize,
    /// Samples in each time batch.
    batch_samples: Vec<u64>,
    /// [batch][pair kind], flattened.
    batch_acc: Vec<Acc>,
    /// [pair kind][group] over every sample, flattened.
    group_acc: Vec<Acc>,
    #[serde(skip)]
    scratch: ShellPairs,
    #[serde(skip)]
    tags: Vec<Tag>,
    #[serde(skip)]
    shell: Option<ShellSpec>,
}

impl KernelSampler {
    /// The sampler of a run of `case` (its box edge final) with initial
    /// diameters `diameters` by id, or None when the run is not a ghost run
    /// (a sampler that only says why, where a kernel has no meaning).
    /// `number_density` is the case's real number density, per m^3 (taken
    /// before `dns` replaces the box edge). Fails, naming the key, where the
    /// shells do not fit the box.
    pub fn for_run(
        case: &Case,
        diameters: &[f64],
        number_density: (f64, String),
        reference: ReferenceSpeed,
    ) -> Result<Option<KernelSampler>, String> {
        if !case.collision.ghost {
            return Ok(None);
        }
        let spec = case.kernel.unwrap_or_default();
        let mut distinct = diameters.to_vec();
        distinct.sort_by(f64::total_cmp);
        distinct.dedup();
        let skipped = if case.collision.detection != Detection::Trajectory {
            Some(format!(
                "no kernel: ghost contacts are counted on the exact paths of trajectory detection only, and this \
                 run has collision.detection = {:?}",
                format!("{:?}", case.collision.detection).to_lowercase()
            ))
        } else if distinct.len() > MAX_CLASSES {
            Some(format!(
                "no kernel: the run has {} distinct initial diameters; the kernel is given per size pair for at \
                 most {MAX_CLASSES} (e.g. one or two size classes, not a lognormal population)",
                distinct.len()
            ))
        } else {
            None
        };
        let class_of_id: Vec<u8> = if skipped.is_none() {
            diameters
                .iter()
                .map(|d| distinct.partition_point(|x| x < d) as u8)
                .collect()
        } else {
            Vec::new()
        };
        let mut counts = vec![0u64; distinct.len()];
        for &c in &class_of_id {
            counts[c as usize] += 1;
        }
        let dt = case.run.dt_s;
        let steps = case.steps();
        // By default the steps a pair at the reference speed takes to cross
        // the shell of the smallest contact distance: samples closer than
        // that see the same pairs again.
        let every = if spec.sample_interval_s > 0.0 {
            ((spec.sample_interval_s / dt).round() as u64).max(1)
        } else {
            let r_min = distinct.first().copied().unwrap_or(0.0);
            let speed = match reference {
                ReferenceSpeed::Shear(s) => s * r_min,
                ReferenceSpeed::Speed(v) => v,
                ReferenceSpeed::None => f64::INFINITY,
            };
            let crossing = spec.shell_width_over_r * r_min / speed;
            let k = (crossing / dt).floor();
            // ... but at least MIN_SAMPLES samples where the window has that many steps.
            let window_steps = steps.saturating_sub(first_step_of(&spec, dt)) + 1;
            let most = (window_steps / MIN_SAMPLES).max(1);
            if k.is_finite() && k >= 1.0 {
                (k as u64).min(most)
            } else {
                1
            }
        };
        let first_step = first_step_of(&spec, dt);
        let planned = if steps >= first_step {
            (steps - first_step) / every + 1
        } else {
            0
        };
        let batches = (planned as usize).clamp(1, TIME_BATCHES);
        let mut s = KernelSampler {
            skipped,
            spec,
            diameters_m: distinct,
            counts,
            class_of_id,
            number_density_per_m3: number_density.0,
            density_source: number_density.1,
            every,
            first_step,
            planned,
            taken: 0,
            batches,
            batch_samples: vec![0; batches],
            batch_acc: Vec::new(),
            group_acc: Vec::new(),
            scratch: ShellPairs::default(),
            tags: Vec::new(),
            shell: None,
        };
        if s.skipped.is_none() {
            let shell = s.shell_spec();
            let kinds = shell.pair_kinds();
            s.batch_acc = vec![Acc::default(); batches * kinds];
            s.group_acc = vec![Acc::default(); kinds * PAIR_GROUPS];
            let edge = case.domain.edge_m;
            if ShellPairs::cells_per_edge(diameters.len(), edge, shell.reach_m()).is_none() {
                return Err(format!(
                    "key `kernel.shell_width_over_r` = {}: the shell reaches {:.4e} m (the largest contact distance \
                     times 1 + dR/R), more than a third of the box edge {edge:e} m: expected a thinner shell or \
                     smaller particles",
                    spec.shell_width_over_r,
                    shell.reach_m()
                ));
            }
        }
        Ok(Some(s))
    }

    fn shell_spec(&self) -> ShellSpec {
        let c = self.diameters_m.len();
        let mut contact_m = vec![0.0; c * (c + 1) / 2];
        let mut spec = ShellSpec {
            classes: c,
            contact_m: Vec::new(),
            width_fraction: self.spec.shell_width_over_r,
            groups: PAIR_GROUPS,
        };
        for a in 0..c {
            for b in a..c {
                contact_m[spec.pair_index(a, b)] =
                    0.5 * (self.diameters_m[a] + self.diameters_m[b]);
            }
        }
        spec.contact_m = contact_m;
        spec
    }

    /// After step `step`: counts the shell pairs when it is a sampling step.
    pub fn after_step(&mut self, step: u64, id: &[u32], pos: &[Vec3], vel: &[Vec3], edge: f64) {
        if self.skipped.is_some()
            || step < self.first_step
            || !(step - self.first_step).is_multiple_of(self.every)
            || self.taken >= self.planned
        {
            return;
        }
        let groups = PAIR_GROUPS as u32;
        self.tags.clear();
        self.tags.extend(id.iter().map(|&i| Tag {
            class: self.class_of_id[i as usize],
            group: (i % groups) as u16,
        }));
        if self.shell.is_none() {
            self.shell = Some(self.shell_spec());
        }
        let shell = self.shell.as_ref().expect("set above");
        let kinds = shell.pair_kinds();
        let tallies = self.scratch.count(pos, vel, &self.tags, edge, shell);
        let batch =
            ((self.taken as usize * self.batches) / self.planned as usize).min(self.batches - 1);
        self.batch_samples[batch] += 1;
        for kind in 0..kinds {
            let b = &mut self.batch_acc[batch * kinds + kind];
            for g in 0..PAIR_GROUPS {
                let t = tallies[kind * PAIR_GROUPS + g];
                b.pairs += t.pairs;
                b.sum_abs_wr += t.sum_abs_wr;
                let a = &mut self.group_acc[kind * PAIR_GROUPS + g];
                a.pairs += t.pairs;
                a.sum_abs_wr += t.sum_abs_wr;
            }
        }
        self.taken += 1;
    }

    /// Pairs of each kind in each group (the sum of the two ids modulo
    /// PAIR_GROUPS), exactly, from the ids' residues per class.
    fn group_pairs(&self, shell: &ShellSpec) -> Vec<f64> {
        let c = self.diameters_m.len();
        let g = PAIR_GROUPS;
        let mut residues = vec![0u64; c * g];
        let mut self_pairs = vec![0u64; c * g];
        for (id, &k) in self.class_of_id.iter().enumerate() {
            residues[k as usize * g + id % g] += 1;
            self_pairs[k as usize * g + (2 * id) % g] += 1;
        }
        let mut out = vec![0.0; shell.pair_kinds() * g];
        for a in 0..c {
            for b in a..c {
                let kind = shell.pair_index(a, b);
                for grp in 0..g {
                    let mut p: u64 = (0..g)
                        .map(|j| residues[a * g + j] * residues[b * g + (grp + g - j) % g])
                        .sum();
                    if a == b {
                        p = (p - self_pairs[a * g + grp]) / 2;
                    }
                    out[kind * g + grp] = p as f64;
                }
            }
        }
        out
    }
}

/// The standard error of the mean of `x` (its sample standard deviation
/// over sqrt(n)); None for fewer than two values.
fn standard_error(x: &[f64]) -> Option<(f64, usize)> {
    let n = x.len();
    if n < 2 {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    Some(((var / n as f64).sqrt(), n))
}

/// The lag-1 autocorrelation of `x` (0 where it does not vary).
fn lag_one(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let var: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    let cov: f64 = x.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    if var > 0.0 {
        cov / var
    } else {
        0.0
    }
}

/// The 95 % t-interval about `estimate`, the wider of two batch-means
/// intervals: of the values `a` (time batches) and of `b` (pair groups);
/// None with fewer than two values in both or a non-finite estimate. The
/// time batches are merged into 10, 5 and 4 consecutive ones while their
/// means stay correlated from one to the next (lag-1 autocorrelation above
/// 2/sqrt(batches); a negative one only makes the interval wider than it
/// need be): swings of the flow that last several batches make
/// neighbouring batches alike, and batches are only independent when they
/// outlast the swings.
fn wider_interval(estimate: f64, a: &[f64], b: &[f64]) -> Option<[f64; 2]> {
    let half_width = |x: &[f64]| standard_error(x).map(|(se, n)| t95(n - 1) * se);
    let mut time = None;
    for m in [1, 2, 4, 5] {
        let merged: Vec<f64> = a
            .chunks_exact(m)
            .map(|c| c.iter().sum::<f64>() / m as f64)
            .collect();
        if merged.len() < 2 {
            break;
        }
        time = half_width(&merged);
        if lag_one(&merged) < 2.0 / (merged.len() as f64).sqrt() {
            break;
        }
    }
    let half = match (time, half_width(b)) {
        (Some(a), Some(b)) => a.max(b),
        (Some(h), None) | (None, Some(h)) => h,
        (None, None) => return None,
    };
    estimate
        .is_finite()
        .then_some([estimate - half, estimate + half])
}

/// g, <|w_r|> and the kinematic kernel of the kinds `kinds` pooled, from
/// their shell pairs `acc` over `samples` samples, with `pairs` pairs of
/// each kind (the expected shell pairs of a uniform distribution are
/// pairs x shell volume / V). Pooled over kinds: g is the ratio of the
/// pair counts to the expected ones, the kinematic kernel the pair-weighted
/// mean of the kinds'.
struct Shell<'a> {
    contact_m: &'a [f64],
    shell_volume_m3: &'a [f64],
    volume_m3: f64,
}

impl Shell<'_> {
    fn estimate(&self, kinds: &[usize], acc: &[Acc], pairs: &[f64], samples: f64) -> [f64; 3] {
        let (mut found, mut expected, mut sum_wr, mut kin, mut all_pairs) =
            (0.0, 0.0, 0.0, 0.0, 0.0);
        for &k in kinds {
            let e = pairs[k] * self.shell_volume_m3[k] / self.volume_m3;
            found += acc[k].pairs as f64;
            expected += samples * e;
            sum_wr += acc[k].sum_abs_wr;
            if pairs[k] > 0.0 {
                kin += pairs[k] * 2.0 * PI * self.contact_m[k].powi(2) * acc[k].sum_abs_wr
                    / (samples * e);
            }
            all_pairs += pairs[k];
        }
        let wr = if found > 0.0 {
            sum_wr / found
        } else {
            f64::NAN
        };
        [found / expected, wr, kin / all_pairs]
    }
}

/// `summary.json`'s `kernel` block, or None for a run that is not a ghost run.
pub fn summary(r: &RunResult) -> Option<Value> {
    let s = r.kernel.as_ref()?;
    if let Some(why) = &s.skipped {
        return Some(json!({ "note": why }));
    }
    let shell_spec = s.shell_spec();
    let kinds = shell_spec.pair_kinds();
    let c = s.diameters_m.len();
    let volume = r.case.domain.edge_m.powi(3);
    let f = s.spec.shell_width_over_r;
    let contact: Vec<f64> = shell_spec.contact_m.clone();
    let shell_volume: Vec<f64> = contact
        .iter()
        .map(|&big_r| 4.0 / 3.0 * PI * big_r.powi(3) * ((1.0 + f).powi(3) - 1.0))
        .collect();
    let shell = Shell {
        contact_m: &contact,
        shell_volume_m3: &shell_volume,
        volume_m3: volume,
    };
    // Pairs of each kind.
    let mut pairs = vec![0.0; kinds];
    let mut class_pair = vec![(0, 0); kinds];
    for a in 0..c {
        for b in a..c {
            let k = shell_spec.pair_index(a, b);
            let (na, nb) = (s.counts[a] as f64, s.counts[b] as f64);
            pairs[k] = if a == b {
                0.5 * na * (na - 1.0)
            } else {
                na * nb
            };
            class_pair[k] = (a, b);
        }
    }
    // Contacts of each kind in the window.
    let start = s.spec.start_time_s;
    let window = r.sim.time - start;
    if window <= 0.0 || s.taken == 0 {
        return Some(json!({ "note": format!(
            "no kernel: the run ended at {:e} s, before its window began (kernel.start_time_s = {start:e} s, {} shell \
             samples); run.stop_at_collisions or run.end_time_s ends it too early",
            r.sim.time, s.taken
        )}));
    }
    let mut contacts = vec![0u64; kinds];
    // The same in equal time batches of the window and in the pair groups.
    let mut contacts_by_batch = vec![0u64; kinds * TIME_BATCHES];
    let mut contacts_by_group = vec![0u64; kinds * PAIR_GROUPS];
    for e in r.sim.events.iter().filter(|e| e.time >= start) {
        let (a, b) = (
            s.class_of_id[e.id1 as usize] as usize,
            s.class_of_id[e.id2 as usize] as usize,
        );
        let kind = shell_spec.pair_index(a, b);
        contacts[kind] += 1;
        let batch =
            (((e.time - start) / window * TIME_BATCHES as f64) as usize).min(TIME_BATCHES - 1);
        contacts_by_batch[kind * TIME_BATCHES + batch] += 1;
        let g = (e.id1 as usize % PAIR_GROUPS + e.id2 as usize % PAIR_GROUPS) % PAIR_GROUPS;
        contacts_by_group[kind * PAIR_GROUPS + g] += 1;
    }
    let group_pairs = s.group_pairs(&shell_spec);
    let nu = r.resolved.settings.gas.kinematic_viscosity_m2_s;
    let run_means = match &r.sim.fluid {
        crate::fluid::FluidModel::Dns(m) => m.window_means(),
        _ => None,
    };
    let (eps, eps_source) = match (&r.resolved.dns, run_means) {
        (Some(_), Some(m)) => (
            m.epsilon_m2_s3,
            "the dns field's own dissipation over the window (the mean of its particle steps)",
        ),
        (Some(d), None) => (
            d.epsilon_m2_s3,
            "the dns field's own dissipation (dns.epsilon_m2_s3)",
        ),
        (None, _) => (
            r.resolved.turbulence.epsilon_m2_s3,
            "the case's turbulence.epsilon_m2_s3",
        ),
    };
    let sigma = r.resolved.settings.motion.velocity_std();
    let n_all: f64 = s.counts.iter().sum::<u64>() as f64;
    let density = |a: usize| s.number_density_per_m3 * s.counts[a] as f64 / n_all;

    // One block for a set of kinds (one size pair, or all pooled).
    let block = |set: &[usize]| -> serde_json::Map<String, Value> {
        let p: f64 = set.iter().map(|&k| pairs[k]).sum();
        let n_c: u64 = set.iter().map(|&k| contacts[k]).sum();
        let per_contact = volume / (p * window);
        let gamma = n_c as f64 * per_contact;
        let gamma_ci = poisson_ci95(n_c).map(|v| v * per_contact);
        // Batch means of the counted kernel: contacts of clustered particles
        // come in bursts, which the Poisson interval does not see.
        let batch_gamma: Vec<f64> = (0..TIME_BATCHES)
            .map(|b| {
                let c: u64 = set
                    .iter()
                    .map(|&k| contacts_by_batch[k * TIME_BATCHES + b])
                    .sum();
                c as f64 * volume / (p * window / TIME_BATCHES as f64)
            })
            .collect();
        let group_gamma: Vec<f64> = (0..PAIR_GROUPS)
            .filter_map(|g| {
                let c: u64 = set
                    .iter()
                    .map(|&k| contacts_by_group[k * PAIR_GROUPS + g])
                    .sum();
                let pg: f64 = set.iter().map(|&k| group_pairs[k * PAIR_GROUPS + g]).sum();
                (pg > 0.0).then(|| c as f64 * volume / (pg * window))
            })
            .collect();
        let gamma_batch_ci = wider_interval(gamma, &batch_gamma, &group_gamma);
        // Shell estimates over the whole window, in time batches and in pair groups.
        let total: Vec<Acc> = (0..kinds)
            .map(|k| {
                (0..s.batches).fold(Acc::default(), |a, b| {
                    let x = s.batch_acc[b * kinds + k];
                    Acc {
                        pairs: a.pairs + x.pairs,
                        sum_abs_wr: a.sum_abs_wr + x.sum_abs_wr,
                    }
                })
            })
            .collect();
        let m = s.taken as f64;
        let est = shell.estimate(set, &total, &pairs, m);
        let mut by_time: [Vec<f64>; 3] = Default::default();
        for b in 0..s.batches {
            let mb = s.batch_samples[b];
            if mb == 0 {
                continue;
            }
            let e = shell.estimate(
                set,
                &s.batch_acc[b * kinds..(b + 1) * kinds],
                &pairs,
                mb as f64,
            );
            for q in 0..3 {
                if e[q].is_finite() {
                    by_time[q].push(e[q]);
                }
            }
        }
        let mut by_group: [Vec<f64>; 3] = Default::default();
        for g in 0..PAIR_GROUPS {
            let acc: Vec<Acc> = (0..kinds)
                .map(|k| s.group_acc[k * PAIR_GROUPS + g])
                .collect();
            let gp: Vec<f64> = (0..kinds)
                .map(|k| group_pairs[k * PAIR_GROUPS + g])
                .collect();
            if set.iter().all(|&k| gp[k] == 0.0) {
                continue;
            }
            let e = shell.estimate(set, &acc, &gp, m);
            for q in 0..3 {
                if e[q].is_finite() {
                    by_group[q].push(e[q]);
                }
            }
        }
        let interval = |q: usize| wider_interval(est[q], &by_time[q], &by_group[q]);
        let shell_pairs: u64 = set.iter().map(|&k| total[k].pairs).sum();
        // Saffman-Turner and kinetic theory, pair-weighted over the set.
        let weighted =
            |f: &dyn Fn(f64) -> f64| set.iter().map(|&k| pairs[k] * f(contact[k])).sum::<f64>() / p;
        let st = weighted(&|big_r| saffman_turner_constant() * big_r.powi(3) * (eps / nu).sqrt());
        let kinetic = weighted(&|big_r| PI * big_r * big_r * mean_relative_speed(sigma));
        // The rate is the sum over size pairs of n_a n_b Gamma_ab (n^2/2 for like).
        let rate_pooled: f64 = set
            .iter()
            .map(|&k| {
                let (a, b) = class_pair[k];
                let w = if a == b {
                    0.5 * density(a) * density(a)
                } else {
                    density(a) * density(b)
                };
                w * contacts[k] as f64 * volume / (pairs[k] * window)
            })
            .sum();
        let rate_ci = if set.len() == 1 {
            let (a, b) = class_pair[set[0]];
            let w = if a == b {
                0.5 * density(a) * density(a)
            } else {
                density(a) * density(b)
            };
            Some(gamma_ci.map(|v| v * w))
        } else {
            None
        };
        let mut m = serde_json::Map::new();
        let mut put = |k: &str, v: Value| {
            m.insert(k.to_string(), v);
        };
        put("contacts", json!(n_c));
        put("pair_count", json!(p));
        put("gamma_m3_s", json!(gamma));
        put("gamma_m3_s_ci95", json!(gamma_ci));
        put("gamma_m3_s_batch_ci95", json!(gamma_batch_ci));
        put("shell_pairs_sampled", json!(shell_pairs));
        put("g_contact", json!(est[0]));
        put("g_contact_ci95", json!(interval(0)));
        put("mean_abs_radial_velocity_m_s", json!(est[1]));
        put("mean_abs_radial_velocity_m_s_ci95", json!(interval(1)));
        put("kinematic_gamma_m3_s", json!(est[2]));
        put("kinematic_gamma_m3_s_ci95", json!(interval(2)));
        put("kinematic_over_counted", json!(est[2] / gamma));
        put("saffman_turner_gamma_m3_s", json!(st));
        put("gamma_over_saffman_turner", json!(gamma / st));
        put(
            "gamma_over_saffman_turner_ci95",
            json!(gamma_ci.map(|v| v / st)),
        );
        put("kinematic_gamma_over_saffman_turner", json!(est[2] / st));
        if sigma > 0.0 {
            put("kinetic_theory_gamma_m3_s", json!(kinetic));
            put("gamma_over_kinetic_theory", json!(gamma / kinetic));
        }
        put("rate_at_case_density_per_m3_s", json!(rate_pooled));
        if let Some(ci) = rate_ci {
            put("rate_at_case_density_per_m3_s_ci95", json!(ci));
        }
        m
    };

    let all: Vec<usize> = (0..kinds).collect();
    let mut out = block(&all);
    if kinds > 1 {
        let list: Vec<Value> = all
            .iter()
            .map(|&k| {
                let (a, b) = class_pair[k];
                let mut m = serde_json::Map::new();
                m.insert("diameter_1_m".into(), json!(s.diameters_m[a]));
                m.insert("diameter_2_m".into(), json!(s.diameters_m[b]));
                m.insert("contact_distance_m".into(), json!(contact[k]));
                m.insert("count_1".into(), json!(s.counts[a]));
                m.insert("count_2".into(), json!(s.counts[b]));
                m.extend(block(&[k]));
                Value::Object(m)
            })
            .collect();
        out.insert("pairs".into(), Value::Array(list));
    } else {
        out.insert("contact_distance_m".into(), json!(contact[0]));
    }
    let mut put = |k: &str, v: Value| {
        out.insert(k.to_string(), v);
    };
    put("shell_width_over_r", json!(f));
    put(
        "sample_interval_s",
        json!(s.every as f64 * r.resolved.settings.dt),
    );
    put("samples", json!(s.taken));
    put("start_time_s", json!(start));
    put("window_s", json!(window));
    put("number_density_per_m3", json!(s.number_density_per_m3));
    put("saffman_turner_epsilon_m2_s3", json!(eps));
    put(
        "note",
        json!(format!(
            "ghost contacts and shell pairs from kernel.start_time_s to the end ({window:.6e} s). gamma_m3_s = N_c V / \
             (pairs t), pairs N1 N2 (N(N-1)/2 for like sizes), exact Poisson 95 % interval (gamma_m3_s_batch_ci95: the batch-means interval of \
             the counted kernel, as for the shell numbers below, which sees contacts that come in bursts); g_contact = shell pairs \
             R <= r < R (1 + {f}) over those of a uniform distribution (pairs x shell volume / V, per sample), \
             mean_abs_radial_velocity_m_s = <|w_r|> of those pairs, kinematic_gamma_m3_s = 2 pi R^2 <|w_r|> g \
             (spherical formulation); their 95 % intervals are t-intervals of batch means, the wider of {TIME_BATCHES} \
             batches in time (merged into 10, 5 or 4 consecutive ones while their lag-1 autocorrelation exceeds \
             2/sqrt(batches): slow swings of the flow) and {PAIR_GROUPS} groups of pairs (by the sum of the two ids modulo \
             {PAIR_GROUPS}); swings as long as a quarter of the window or more are not seen: compare longer windows or seeds; \
             Saffman-Turner (8 pi/15)^1/2 R^3 (eps/nu)^1/2 at {eps_source}; kinetic theory pi R^2 4 sigma/pi^1/2 at \
             the motion's per-component velocity std sigma = {sigma:e} m/s; rate_at_case_density_per_m3_s = \
             n1 n2 Gamma (n^2/2 Gamma for like sizes) at number_density_per_m3 ({}), split by the classes' counts; \
             with several sizes the top-level numbers pool all size pairs (pair-weighted means; g weighted by the \
             expected shell pairs) and pairs gives each",
            s.density_source
        )),
    );
    Some(Value::Object(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pair counts of the groups are those of a loop over every pair.
    #[test]
    fn group_pairs_are_exact() {
        let case = crate::input::config::Case::from_toml_str(
            "[particles]\ncount = 37\ndiameter_m = 1e-5\nplacement = \"poisson\"\n[particles.second]\ncount = 23\n\
             diameter_m = 2e-5\n[domain]\nedge_m = 1e-3\n[gas]\nvelocity_m_s = 2.0\ntemperature_k = 293.15\n\
             [run]\ndt_s = 1e-5\nend_time_s = 1e-4\n[collision]\nghost = true\n",
            "test",
            &[],
        )
        .unwrap();
        let d: Vec<f64> = (0..60).map(|i| if i < 37 { 1e-5 } else { 2e-5 }).collect();
        let s = KernelSampler::for_run(&case, &d, (1.0, String::new()), ReferenceSpeed::None)
            .unwrap()
            .unwrap();
        let shell = s.shell_spec();
        let got = s.group_pairs(&shell);
        let mut want = vec![0.0; got.len()];
        for i in 0..60 {
            for j in i + 1..60 {
                let kind = shell.pair_index(s.class_of_id[i] as usize, s.class_of_id[j] as usize);
                want[kind * PAIR_GROUPS + (i % PAIR_GROUPS + j % PAIR_GROUPS) % PAIR_GROUPS] += 1.0;
            }
        }
        assert_eq!(got, want);
        assert_eq!(got.iter().sum::<f64>(), 60.0 * 59.0 / 2.0);
        assert_eq!(s.counts, vec![37, 23]);
    }

    #[test]
    fn slow_swings_widen_the_batch_interval() {
        // Twenty batches in four runs of five alike (a swing lasting a
        // quarter of the window): lag-1 autocorrelation 0.65 at 20 batches
        // (above 2/sqrt(20)), 0.375 at 10 (under 2/sqrt(10)), so the ten
        // means 1, 1, 1.5, 2, 2, ..., +-t_9 sd/10^1/2.
        let a: Vec<f64> = (0..20)
            .map(|b| if (b / 5) % 2 == 0 { 1.0 } else { 2.0 })
            .collect();
        assert!((lag_one(&a) - 0.65).abs() < 1e-12);
        let [lo, hi] = wider_interval(1.5, &a, &[]).unwrap();
        let ten = [1.0, 1.0, 1.5, 2.0, 2.0, 1.0, 1.0, 1.5, 2.0, 2.0];
        assert!((lag_one(&ten) - 0.375).abs() < 1e-12);
        let (se, n) = standard_error(&ten).unwrap();
        assert_eq!(n, 10);
        assert!(((hi - lo) / 2.0 - 2.262 * se).abs() < 1e-9, "{lo} {hi}");
        let (se20, _) = standard_error(&a).unwrap();
        assert!(2.262 * se > 1.4 * 2.093 * se20);
        // Alternating batches (no slow swing; lag-1 -0.95, which merging
        // would average away): the 20-batch interval stands.
        let a: Vec<f64> = (0..20)
            .map(|b| if b % 2 == 0 { 1.0 } else { 2.0 })
            .collect();
        let [lo, hi] = wider_interval(1.5, &a, &[]).unwrap();
        let sd = (20.0f64 * 0.25 / 19.0).sqrt();
        assert!(
            ((hi - lo) / 2.0 - 2.093 * sd / 20f64.sqrt()).abs() < 1e-9,
            "{lo} {hi}"
        );
        // The pair groups' interval where it is the wider.
        let b = [0.0, 3.0, 0.0, 3.0];
        let [lo, _] = wider_interval(1.5, &a, &b).unwrap();
        assert!((1.5 - lo - 3.182 * 3f64.sqrt() / 2.0).abs() < 1e-9);
    }
}
