//! Pairs in a thin shell outside contact, R <= r < R (1 + f), counted
//! through a cell list of their own (docs/dns.md section 8): the radial
//! distribution function at contact g(R) and the radial relative velocity
//! of the pairs there, for the kinematic form of the collision kernel.
//!
//! The cells are at least R_max (1 + f) wide, so every shell pair lies in
//! the same or a neighbouring cell, and each unordered pair of neighbouring
//! cells is visited once (the 13 forward neighbours; at least 3 cells an
//! edge). The cells are split into a fixed number of chunks, each summed in
//! a fixed order into its own tally, and the tallies are added in chunk
//! order: the result is the same bit for bit for any thread count. Every
//! buffer is kept between calls and only grows: no allocation per sample
//! once the first has sized them.

use crate::collision::cells::FORWARD_NEIGHBOURS;
use crate::periodic::Vec3;
use rayon::prelude::*;

/// Chunks of cells summed in parallel, independent of the thread count.
const CHUNKS: usize = 64;

/// Shell pairs of one kind (a size pair and a group of pairs): how many, and
/// the sum of their |w_r|, m/s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tally {
    pub pairs: u64,
    pub sum_abs_wr: f64,
}

/// What a particle is for the count: its size class and its group.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tag {
    pub class: u8,
    /// The particle's id modulo the number of groups; a pair's group is the
    /// sum of its particles' modulo the number of groups.
    pub group: u16,
}

/// The shells to count: the contact distance of each size pair, the shell
/// width as a fraction of it, and how pairs are grouped.
#[derive(Debug, Clone)]
pub struct ShellSpec {
    /// Size classes (at most 255).
    pub classes: usize,
    /// Contact distance R = r_a + r_b of classes a <= b, m, at `pair_index(a, b)`.
    pub contact_m: Vec<f64>,
    /// dR / R, dimensionless.
    pub width_fraction: f64,
    /// Groups of pairs (at least 1).
    pub groups: usize,
}

impl ShellSpec {
    /// Unordered size pairs.
    pub fn pair_kinds(&self) -> usize {
        self.classes * (self.classes + 1) / 2
    }

    /// The index of the size pair of classes a and b (either order).
    pub fn pair_index(&self, a: usize, b: usize) -> usize {
        let (a, b) = (a.min(b), a.max(b));
        // Row a of the upper triangle starts after rows 0..a.
        a * self.classes - a * (a.saturating_sub(1)) / 2 - a + b
    }

    /// The shell's outer radius, largest over size pairs, m.
    pub fn reach_m(&self) -> f64 {
        self.contact_m.iter().cloned().fold(0.0, f64::max) * (1.0 + self.width_fraction)
    }
}

/// The counter's scratch, reused for every sample.
#[derive(Debug, Default)]
pub struct ShellPairs {
    /// Cells per edge and the cell edge, m.
    n: usize,
    h: f64,
    /// Cell of each particle (storage order).
    cell_of: Vec<u32>,
    /// `start[c]..start[c + 1]`: cell c's particles in the gathered arrays.
    start: Vec<u32>,
    /// The particles gathered in cell order.
    pos: Vec<Vec3>,
    vel: Vec<Vec3>,
    tag: Vec<Tag>,
    /// One tally per chunk, size pair and group.
    chunk_tallies: Vec<Vec<Tally>>,
    /// Their sum, in chunk order.
    total: Vec<Tally>,
}

/// A clone is fresh scratch: a copy of a run's record (a checkpoint) need
/// not carry the buffers of the last sample.
impl Clone for ShellPairs {
    fn clone(&self) -> Self {
        ShellPairs::default()
    }
}

impl ShellPairs {
    /// Cells per edge for `count` particles in a box of `edge` m whose
    /// shells reach `reach` m: cells at least `reach` wide, about one
    /// particle a cell, at least 3 an edge. None when the box holds fewer
    /// than 3 cells of that width (the config's checks rule it out).
    pub fn cells_per_edge(count: usize, edge: f64, reach: f64) -> Option<usize> {
        let widest = (edge / reach).floor();
        if widest.is_nan() || widest < 3.0 {
            return None;
        }
        let fill = (count as f64).cbrt().floor().max(3.0);
        Some(widest.min(fill).min(1024.0) as usize)
    }

    /// Counts the shell pairs of particles at `pos` (wrapped into the box
    /// of edge `edge`) with velocities `vel` and tags `tag`, and returns
    /// the tallies, at `spec.pair_index(a, b) * spec.groups + group`.
    pub fn count(
        &mut self,
        pos: &[Vec3],
        vel: &[Vec3],
        tag: &[Tag],
        edge: f64,
        spec: &ShellSpec,
    ) -> &[Tally] {
        let kinds = spec.pair_kinds() * spec.groups;
        let n = Self::cells_per_edge(pos.len(), edge, spec.reach_m())
            .expect("the case's checks keep 3 shell cells an edge");
        self.n = n;
        self.h = edge / n as f64;
        self.sort(pos, vel, tag);
        if self.chunk_tallies.len() != CHUNKS {
            self.chunk_tallies = (0..CHUNKS).map(|_| Vec::new()).collect();
        }
        let cells = n * n * n;
        let per_chunk = cells.div_ceil(CHUNKS);
        let mut tallies = std::mem::take(&mut self.chunk_tallies);
        let this = &*self;
        tallies.par_iter_mut().enumerate().for_each(|(k, t)| {
            t.clear();
            t.resize(kinds, Tally::default());
            let from = (k * per_chunk).min(cells);
            let to = ((k + 1) * per_chunk).min(cells);
            for c in from..to {
                this.count_cell(c, edge, spec, t);
            }
        });
        self.chunk_tallies = tallies;
        self.total.clear();
        self.total.resize(kinds, Tally::default());
        for t in &self.chunk_tallies {
            for (s, x) in self.total.iter_mut().zip(t) {
                s.pairs += x.pairs;
                s.sum_abs_wr += x.sum_abs_wr;
            }
        }
        &self.total
    }

    /// Counting sort of the particles into cells, gathered in cell order
    /// (ascending storage index within a cell).
    fn sort(&mut self, pos: &[Vec3], vel: &[Vec3], tag: &[Tag]) {
        let n = self.n;
        let inv_h = 1.0 / self.h;
        let top = n as i64 - 1;
        let cell = |x: &Vec3| {
            let c = |v: f64| ((v * inv_h) as i64).clamp(0, top) as usize;
            ((c(x.x) * n + c(x.y)) * n + c(x.z)) as u32
        };
        self.cell_of.clear();
        self.cell_of.extend(pos.iter().map(cell));
        let cells = n * n * n;
        self.start.clear();
        self.start.resize(cells + 2, 0);
        for &c in &self.cell_of {
            self.start[c as usize + 2] += 1;
        }
        for c in 2..cells + 2 {
            self.start[c] += self.start[c - 1];
        }
        // start[c + 1] is where cell c begins; the fill advances it to where
        // cell c + 1 begins.
        let count = pos.len();
        self.pos.resize(count, Vec3::zeros());
        self.vel.resize(count, Vec3::zeros());
        self.tag.resize(count, Tag::default());
        for (i, &c) in self.cell_of.iter().enumerate() {
            let at = &mut self.start[c as usize + 1];
            let k = *at as usize;
            *at += 1;
            self.pos[k] = pos[i];
            self.vel[k] = vel[i];
            self.tag[k] = tag[i];
        }
    }

    /// The shell pairs of cell `c` with itself and its forward neighbours,
    /// added to `t`.
    fn count_cell(&self, c: usize, edge: f64, spec: &ShellSpec, t: &mut [Tally]) {
        let n = self.n;
        let (own_from, own_to) = (self.start[c] as usize, self.start[c + 1] as usize);
        if own_from == own_to {
            return;
        }
        let coords = [c / (n * n), (c / n) % n, c % n];
        let groups = spec.groups;
        let f2 = (1.0 + spec.width_fraction).powi(2);
        let mut test = |a: usize, b: usize, shift: &Vec3| {
            let r = self.pos[b] + shift - self.pos[a];
            let r2 = r.norm_squared();
            let (ta, tb) = (self.tag[a], self.tag[b]);
            let kind = spec.pair_index(ta.class as usize, tb.class as usize);
            let big_r = spec.contact_m[kind];
            let inner = big_r * big_r;
            if r2 < inner || r2 >= inner * f2 {
                return;
            }
            let wr = (self.vel[b] - self.vel[a]).dot(&r) / r2.sqrt();
            let group = (ta.group as usize + tb.group as usize) % groups;
            let slot = &mut t[kind * groups + group];
            slot.pairs += 1;
            slot.sum_abs_wr += wr.abs();
        };
        let zero = Vec3::zeros();
        for a in own_from..own_to {
            for b in a + 1..own_to {
                test(a, b, &zero);
            }
        }
        for d in FORWARD_NEIGHBOURS {
            let mut shift = Vec3::zeros();
            let mut other = [0usize; 3];
            for k in 0..3 {
                let v = coords[k] as isize + d[k];
                (other[k], shift[k]) = if v < 0 {
                    (n - 1, -edge)
                } else if v >= n as isize {
                    (0, edge)
                } else {
                    (v as usize, 0.0)
                };
            }
            let o = (other[0] * n + other[1]) * n + other[2];
            let (from, to) = (self.start[o] as usize, self.start[o + 1] as usize);
            for a in own_from..own_to {
                for b in from..to {
                    test(a, b, &shift);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn random_state(count: usize, edge: f64, seed: u64) -> (Vec<Vec3>, Vec<Vec3>, Vec<Tag>) {
        let mut rng = crate::rng::stream(seed, crate::rng::Purpose::Placement, 0, 0);
        let pos = (0..count)
            .map(|_| Vec3::new(rng.gen(), rng.gen(), rng.gen()) * edge)
            .collect();
        let vel = (0..count)
            .map(|_| Vec3::new(rng.gen(), rng.gen(), rng.gen()) - Vec3::repeat(0.5))
            .collect();
        let tag = (0..count)
            .map(|i| Tag {
                class: (i % 2) as u8,
                group: (i % 5) as u16,
            })
            .collect();
        (pos, vel, tag)
    }

    /// The same tallies as a loop over every pair with the minimum image.
    #[test]
    fn shell_pairs_are_those_of_all_pairs() {
        let edge = 1.0;
        let spec = ShellSpec {
            classes: 2,
            contact_m: vec![0.05, 0.07, 0.09],
            width_fraction: 0.25,
            groups: 5,
        };
        for count in [10, 400, 3000] {
            let (pos, vel, tag) = random_state(count, edge, count as u64);
            let mut s = ShellPairs::default();
            let got = s.count(&pos, &vel, &tag, edge, &spec).to_vec();
            let mut want = vec![Tally::default(); got.len()];
            for i in 0..count {
                for j in i + 1..count {
                    let mut r = pos[j] - pos[i];
                    r.iter_mut().for_each(|c| *c -= edge * (*c / edge).round());
                    let kind = spec.pair_index(tag[i].class as usize, tag[j].class as usize);
                    let big_r = spec.contact_m[kind];
                    let d = r.norm();
                    if d >= big_r && d < big_r * 1.25 {
                        let g = (tag[i].group + tag[j].group) as usize % 5;
                        let w = &mut want[kind * 5 + g];
                        w.pairs += 1;
                        w.sum_abs_wr += ((vel[j] - vel[i]).dot(&r) / d).abs();
                    }
                }
            }
            let pairs: u64 = want.iter().map(|w| w.pairs).sum();
            assert!(count < 1000 || pairs > 100, "{pairs} shell pairs");
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(g.pairs, w.pairs);
                assert!((g.sum_abs_wr - w.sum_abs_wr).abs() <= 1e-12 * w.sum_abs_wr.max(1.0));
            }
        }
    }

    #[test]
    fn pair_indices_cover_the_upper_triangle_once() {
        for classes in 1..6 {
            let spec = ShellSpec {
                classes,
                contact_m: vec![],
                width_fraction: 0.1,
                groups: 1,
            };
            let mut seen = vec![0; spec.pair_kinds()];
            for a in 0..classes {
                for b in a..classes {
                    assert_eq!(spec.pair_index(a, b), spec.pair_index(b, a));
                    seen[spec.pair_index(a, b)] += 1;
                }
            }
            assert!(seen.iter().all(|&s| s == 1), "{classes}: {seen:?}");
        }
    }

    #[test]
    fn the_tallies_do_not_depend_on_the_thread_count() {
        let spec = ShellSpec {
            classes: 2,
            contact_m: vec![0.01, 0.012, 0.014],
            width_fraction: 0.2,
            groups: 20,
        };
        let (pos, vel, tag) = random_state(20000, 1.0, 9);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                ShellPairs::default()
                    .count(&pos, &vel, &tag, 1.0, &spec)
                    .to_vec()
            })
        };
        let one = run(1);
        let three = run(3);
        assert!(one.iter().map(|t| t.pairs).sum::<u64>() > 1000);
        assert_eq!(one, three);
    }
}
