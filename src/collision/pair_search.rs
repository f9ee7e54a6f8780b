//! The broad and narrow phase of trajectory detection (docs/model.md section 5):
//! every pair that can touch within the step, found through the cell list and
//! tested by exact swept-sphere intersection, and the re-test of a particle
//! whose path changed during the step.

use crate::collision::cells::CellGrid;
use crate::collision::contact_queue::{Candidate, ContactQueue};
use crate::collision::detection::swept_contact;
use crate::fluid::path::Path;
use crate::periodic::{PeriodicBox, Vec3};
use rayon::prelude::*;

/// Work is split into this many chunks for the parallel stages, independent
/// of the thread count, so results never depend on it.
const CHUNKS: usize = 64;
/// Trajectory cells per particle when the contact reach allows cells that
/// small: fewer cells cost less memory traffic, more cells fewer pair tests.
pub const CELLS_PER_PARTICLE: f64 = 4.0;

/// The step moves particles so far that pairs within `needed` m may touch,
/// more than half the box edge: minimum images stop being unique.
#[derive(Debug, Clone, Copy)]
pub struct ReachTooLong {
    pub needed: f64,
    pub largest_extent: f64,
}

/// The pair search's scratch, reused every step.
#[derive(Debug)]
pub struct PairSearch {
    /// Start-of-step position and reach (radius + |step displacement|) of
    /// each particle, m: all the inner loop of the search reads.
    near: Vec<(Vec3, f64)>,
    chunk_candidates: Vec<Vec<Candidate>>,
    /// Largest distance of each path from its start-of-step position, m.
    extent: Vec<f64>,
    d_max: f64,
    ext_max: f64,
}

impl Default for PairSearch {
    fn default() -> Self {
        PairSearch {
            near: Vec::new(),
            chunk_candidates: (0..CHUNKS).map(|_| Vec::new()).collect(),
            extent: Vec::new(),
            d_max: 0.0,
            ext_max: 0.0,
        }
    }
}

/// Cells per edge for `n` particles at a contact reach the box allows.
pub fn cells_for_count(n: usize) -> usize {
    ((CELLS_PER_PARTICLE * n as f64).cbrt().floor() as usize).max(1)
}

/// Cells per edge for a contact reach of `needed` m among `count` particles:
/// `current` while large enough and within a factor 1.25 of the preferred
/// count, else the preferred count.
fn choose_cells(current: usize, needed: f64, count: usize, edge: f64) -> usize {
    let largest = (edge / needed).floor() as usize;
    let preferred = largest.min(cells_for_count(count)).max(1);
    let near_preferred = 4 * preferred <= 5 * current && 4 * current <= 5 * preferred;
    if current <= largest && near_preferred {
        current
    } else {
        preferred
    }
}

impl PairSearch {
    /// Cells at least as large as the largest contact distance plus the
    /// largest relative displacement in the step, so no pair that can touch
    /// is missed, but no more than CELLS_PER_PARTICLE: the row-wise stencil
    /// makes empty cells cheap. Reads the extents the step stored in
    /// `extents_mut`. `current` is the cells per edge of the grid storage is
    /// sorted by (0: none): it is kept while large enough and within a
    /// factor 1.25 of the preferred count, since each change of grid re-sorts
    /// all of storage (merges lower the count a little every step).
    pub fn cells_per_edge(
        &mut self,
        diameter: &[f64],
        edge: f64,
        current: usize,
    ) -> Result<usize, ReachTooLong> {
        (self.d_max, self.ext_max) = diameter
            .par_iter()
            .zip(self.extent.par_iter())
            .map(|(&d, &e)| (d, e))
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        let needed = (self.d_max + 2.0 * self.ext_max) * (1.0 + 1e-9);
        if 2.0 * needed >= edge {
            return Err(ReachTooLong {
                needed,
                largest_extent: self.ext_max,
            });
        }
        Ok(choose_cells(current, needed, diameter.len(), edge))
    }

    /// The cells per edge to sort storage by at the end of this step, for
    /// `count` survivors: `current`, unless this step's reach (with 2 % to
    /// spare for the next step's) no longer fits its cells. A grid that
    /// becomes too fine is then replaced here, where a re-sort moves the
    /// particles only, rather than at the next step's cell stage, where it
    /// would also move their paths. Before any trajectory step, `current`.
    pub fn cells_for_next_step(&self, current: usize, count: usize, edge: f64) -> usize {
        let needed = (self.d_max + 2.0 * self.ext_max) * 1.02;
        if current == 0 || needed == 0.0 || 2.0 * needed >= edge {
            return current;
        }
        choose_cells(current, needed, count, edge)
    }

    /// Every pair in neighbouring cells, tested over the whole step, in
    /// parallel over fixed chunks of cells. The inner loops read, in cell
    /// order for cache locality, only a position and a reach (radius plus step
    /// displacement): pairs farther apart than their reaches cannot touch, which
    /// rejects almost all of them before the swept-sphere test.
    #[allow(clippy::too_many_arguments)]
    pub fn find(
        &mut self,
        pos: &[Vec3],
        diameter: &[f64],
        paths: &[Path],
        grid: &CellGrid,
        bx: &PeriodicBox,
        dt: f64,
        queue: &mut ContactQueue,
    ) {
        // Storage is in the grid's cell order (the step sorts it), so a cell's
        // particles are a contiguous run of storage slots.
        debug_assert!(grid
            .order()
            .iter()
            .enumerate()
            .all(|(k, &i)| i as usize == k));
        pos.par_iter()
            .zip(diameter.par_iter().zip(self.extent.par_iter()))
            .map(|(&x, (&d, &e))| (x, 0.5 * d + e))
            .collect_into_vec(&mut self.near);
        let near = &self.near;
        // Slots a and b, b's position seen from a's cell: r from a to b.
        let test = |a: usize, b: usize, r: Vec3, out: &mut Vec<Candidate>| {
            let w = paths[b].disp - paths[a].disp;
            if let Some(s) = swept_contact(&r, &w, 0.5 * (diameter[a] + diameter[b])) {
                out.push(Candidate {
                    t: s * dt,
                    i: a.min(b) as u32,
                    j: a.max(b) as u32,
                    vi: 0,
                    vj: 0,
                });
            }
        };
        let small_grid = grid.cells_per_edge() < 3;
        let rows = grid.row_count();
        let chunk = rows.div_ceil(CHUNKS).max(1);
        self.chunk_candidates
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, out)| {
                out.clear();
                if small_grid {
                    // Fewer than 3 cells an edge: the half stencil would repeat cells,
                    // so visit each particle's unique neighbours instead.
                    let slots =
                        grid.cell_count().min(k * chunk)..grid.cell_count().min((k + 1) * chunk);
                    for c in slots {
                        for a in grid.cell_range(c) {
                            grid.for_each_near(grid.coords_of(a), 1, |b| {
                                let b = b as usize;
                                if b > a {
                                    test(a, b, bx.min_image(&pos[a], &pos[b]), out);
                                }
                            });
                        }
                    }
                    return;
                }
                for row in (k * chunk)..((k + 1) * chunk).min(rows) {
                    grid.for_each_half_stencil_in_row(row, |a, slots, shift| {
                        let (xa, ra) = near[a];
                        let xa = xa - shift;
                        let first = slots.start;
                        for (k, &(xb, rb)) in near[slots].iter().enumerate() {
                            let r = xb - xa;
                            let reach = ra + rb;
                            if r.norm_squared() <= reach * reach {
                                test(a, first + k, r, out);
                            }
                        }
                    });
                }
            });
        for out in &self.chunk_candidates {
            queue.extend(out);
        }
    }

    /// Where the step stores each particle's extent: the largest distance of
    /// its path from its start-of-step position, m (the step's paths give it).
    pub fn extents_mut(&mut self) -> &mut Vec<f64> {
        &mut self.extent
    }

    /// Particle `k` has a new path (and possibly a new diameter `d`).
    pub fn path_changed(&mut self, k: usize, path: &Path, d: f64) {
        self.extent[k] = path.extent();
        self.near[k].1 = 0.5 * d + self.extent[k];
        self.ext_max = self.ext_max.max(self.extent[k]);
        self.d_max = self.d_max.max(d);
    }

    /// Tests particle `a`'s new path, from time `t` on, against every particle
    /// that can reach it before the end of the step.
    #[allow(clippy::too_many_arguments)]
    pub fn retest(
        &self,
        a: usize,
        t: f64,
        dt: f64,
        pos: &[Vec3],
        diameter: &[f64],
        paths: &[Path],
        alive: &[bool],
        grid: &CellGrid,
        bx: &PeriodicBox,
        queue: &mut ContactQueue,
    ) {
        let pa = paths[a];
        let ext_a = self.extent[a];
        let reach = ext_a + self.ext_max + 0.5 * (diameter[a] + self.d_max);
        let layers = (reach / grid.cell_edge()).ceil() as usize;
        let (oa, wa) = (pa.offset_at(t, dt), pa.remaining_from(t, dt));
        // The reach of a (radius + extent), with a margin for round-off: the
        // test against it only rejects pairs that cannot touch.
        let reach_a = (0.5 * diameter[a] + ext_a) * (1.0 + 1e-12);
        let near = &self.near;
        grid.for_each_near(grid.coords_of(a), layers, |j| {
            let j = j as usize;
            // Each path stays within its extent of its start-of-step position;
            // `near` is one read for both the position and the reach.
            let (xj, reach_j) = near[j];
            let home = bx.min_image(&pos[a], &xj);
            let far = reach_a + reach_j * (1.0 + 1e-12);
            if home.norm_squared() > far * far || j == a || !alive[j] {
                return;
            }
            let contact = 0.5 * (diameter[a] + diameter[j]);
            let q = paths[j];
            let r = home + q.offset_at(t, dt) - oa;
            let w = q.remaining_from(t, dt) - wa;
            if let Some(s) = swept_contact(&r, &w, contact) {
                queue.push(t + s * (dt - t), a, j);
            }
        });
    }
}
