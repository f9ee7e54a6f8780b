//! The broad and narrow phase of trajectory detection (docs/model.md section 5):
//! every pair that can touch within the step, found through the cell list,
//! ruled out by the swept-sphere test of the secants widened by the paths'
//! bows, and otherwise resolved on the exact curved paths
//! (`curved_contact`); and the re-test of a particle whose path changed
//! during the step.

use crate::collision::cells::{CellGrid, FORWARD_NEIGHBOURS};
use crate::collision::contact_queue::{Candidate, ContactQueue};
use crate::collision::curved_contact::{first_contact, Mover};
use crate::collision::detection::within_reach;
use crate::fluid::path::Path;
use crate::periodic::{nearest_image, PeriodicBox, Vec3};
use crate::storage::PASS_CHUNK;
use rayon::prelude::*;
use wide::{f32x4, CmpLe};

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

/// Slots tested at once by the broad phase: a range of slots from the cell
/// list holds 0-2 particles most of the time, and testing a fixed number of
/// them without a branch per slot costs less than the mispredicted loop exits.
const LANES: usize = 4;

/// What the broad phase and the re-test read of each particle: its
/// start-of-step position and reach (radius + largest distance from the
/// start over the step) in single precision, as one 16-byte entry, so that
/// LANES neighbouring slots are one 64-byte read and one vector test. The
/// array has LANES slots of padding so that a full-width read from any slot
/// stays in bounds.
#[derive(Debug, Default)]
struct Reaches {
    near: Vec<[f32; 4]>,
    /// 1e-6 of the box edge, m.
    margin: f64,
}

impl Reaches {
    /// Fills the entries for positions `pos` in a box of edge `edge`.
    fn fill(&mut self, pos: &[Vec3], diameter: &[f64], extent: &[f64], edge: f64) {
        self.margin = 1e-6 * edge;
        let n = pos.len();
        self.near.resize(n + LANES, [0.0; 4]);
        let margin = self.margin;
        self.near[..n]
            .par_chunks_mut(PASS_CHUNK)
            .zip(
                pos.par_chunks(PASS_CHUNK)
                    .zip(diameter.par_chunks(PASS_CHUNK)),
            )
            .zip(extent.par_chunks(PASS_CHUNK))
            .for_each(|((near, (pos, diameter)), extent)| {
                for ((q, p), (&d, &e)) in near.iter_mut().zip(pos).zip(diameter.iter().zip(extent))
                {
                    *q = [p.x as f32, p.y as f32, p.z as f32, reach(d, e, margin)];
                }
            });
    }

    /// Bit k is set when slot `from + k` (below `to`) lies within its reach
    /// plus `reach` of `x`: one vector test of LANES slots.
    #[inline(always)]
    fn hits(&self, from: usize, to: usize, x: [f32; 3], reach: f32) -> u32 {
        let lanes: &[[f32; 4]; LANES] = self.near[from..from + LANES].try_into().unwrap();
        let [bx, by, bz, br] = f32x4::transpose(lanes.map(f32x4::new));
        let dx = bx - f32x4::splat(x[0]);
        let dy = by - f32x4::splat(x[1]);
        let dz = bz - f32x4::splat(x[2]);
        let s = br + f32x4::splat(reach);
        let inside = (dx * dx + dy * dy + dz * dz).cmp_le(s * s);
        let valid = (1u32 << (to - from).min(LANES)) - 1;
        inside.move_mask() as u32 & valid
    }

    /// Whether slots `a` and `b` lie within their reaches of each other plus
    /// `extra`, the nearest images across the periodic faces of a box of
    /// edge `edge`.
    #[inline(always)]
    fn near_pair(&self, a: usize, b: usize, edge: f32, extra: f32) -> bool {
        let (p, q) = (self.near[a], self.near[b]);
        let half = 0.5 * edge;
        let d = |k: usize| nearest_image(q[k] - p[k], edge, half);
        let (dx, dy, dz, s) = (d(0), d(1), d(2), p[3] + q[3] + extra);
        dx * dx + dy * dy + dz * dz <= s * s
    }
}

/// The reach of a particle of diameter `d` whose path stays within `e` of
/// its start, enlarged by 1e-5 of itself and by `margin`, 1e-6 of the box
/// edge. That exceeds the single-precision round-off of a coordinate
/// difference (a few 1e-7 of the edge) and of the squared distance: the tests
/// on `Reaches` then pass every pair the double-precision ones would, and
/// reject only pairs that cannot touch. The exact test decides the rest.
fn reach(d: f64, e: f64, margin: f64) -> f32 {
    ((0.5 * d + e) * (1.0 + 1e-5) + margin) as f32
}

/// What a path does not store of a particle's motion, by storage slot: its
/// velocity at the start of its path, fluid velocity seen and relaxation
/// time.
#[derive(Debug, Clone, Copy)]
pub struct Motion<'a> {
    pub vel: &'a [Vec3],
    pub us: &'a [Vec3],
    pub tau: &'a [f64],
}

impl Motion<'_> {
    fn mover(&self, k: usize, path: &Path) -> Mover {
        Mover {
            path: *path,
            v0: self.vel[k],
            us: self.us[k],
            tau: self.tau[k],
        }
    }
}

/// The pair search's scratch, reused every step.
///
/// A pair's separation changes by the difference of the two displacements,
/// which in a smooth flow is far smaller than either. So each particle's
/// extent is measured from its block's *reference* motion (the mean end
/// offset of the particles of a block of BLOCK^3 cells, reached linearly over
/// the step): if the references of neighbouring blocks differ by at most
/// `spread`, a pair in neighbouring cells (so in the same or neighbouring
/// blocks) can only touch if its start separation is within the two radii,
/// the two relative extents and `spread`. Each extent holds half
/// of `spread`, so the reach of a pair is still the sum of two reaches, and
/// cells can be as small as the relative motion allows, not the absolute.
#[derive(Debug)]
pub struct PairSearch {
    reaches: Reaches,
    chunk_candidates: Vec<Vec<Candidate>>,
    /// Each path's largest distance from its block's reference motion plus
    /// half the spread (or, with `relative` false, from its start), m.
    extent: Vec<f64>,
    blocks: Blocks,
    /// Whether the extents are relative to the blocks' references.
    relative: bool,
    /// The largest difference of the references of neighbouring blocks, m.
    spread: f64,
    d_max: f64,
    ext_max: f64,
}

impl Default for PairSearch {
    fn default() -> Self {
        PairSearch {
            reaches: Reaches::default(),
            chunk_candidates: (0..CHUNKS).map(|_| Vec::new()).collect(),
            extent: Vec::new(),
            blocks: Blocks::default(),
            relative: false,
            spread: 0.0,
            d_max: 0.0,
            ext_max: 0.0,
        }
    }
}

/// Cells per edge of a block, the unit of reference motion: large enough
/// that the blocks are few (their references and spread cost little to
/// find), small enough that a smooth flow varies little across one. In a
/// correlated run the relative displacement over a step is about
/// |grad u| dt of the separation (0.05-0.3 at dt = 1e-3 s at the baseline),
/// so the spread grows with the block: 2 cut the correlated baseline's step
/// by half (cells and pairs together), 1 and 4 by less (measured at
/// dt = 1e-3 s, N = 5e4 and 2.5e5). 3 takes 10 % fewer instructions than 2
/// (callgrind, 50 steps) but more wall time: its wider reach sends more
/// pairs to the narrow phase (cells and pairs 2.8-3.8 s against 2.4-3.4 s
/// over 10,000 collisions of the correlated baseline at dt = 1e-3 s).
const BLOCK: usize = 2;

/// The blocks of cells of one grid, each with its reference motion.
#[derive(Debug, Default)]
struct Blocks {
    /// Cells per edge of the grid the map is for (0: none yet).
    grid_n: usize,
    /// Blocks per edge.
    n: usize,
    /// Each cell's block.
    of_cell: Vec<u32>,
    /// Each block's reference end offset, m (NaN for an empty block).
    reference: Vec<Vec3>,
}

impl Blocks {
    /// Maps the cells of `grid` to blocks of BLOCK^3 cells (fewer at the far
    /// faces), once per grid size.
    fn map(&mut self, grid: &CellGrid) {
        let g = grid.cells_per_edge();
        if self.grid_n == g {
            return;
        }
        self.grid_n = g;
        self.n = g.div_ceil(BLOCK);
        let nb = self.n;
        self.of_cell = (0..g * g * g)
            .map(|c| {
                let (x, y, z) = (c / (g * g) / BLOCK, (c / g) % g / BLOCK, c % g / BLOCK);
                ((x * nb + y) * nb + z) as u32
            })
            .collect();
    }

    /// Each block's mean end offset over its particles' `paths` (storage in
    /// the grid's cell order), summed cell by cell in a fixed order, plane
    /// by plane of blocks. An empty block's reference is NaN, which the
    /// spread's f64::max passes over.
    fn measure(&mut self, paths: &[Path], grid: &CellGrid) {
        let (g, nb) = (self.grid_n, self.n);
        self.reference.resize(nb * nb * nb, Vec3::zeros());
        self.reference
            .par_chunks_mut(nb * nb)
            .enumerate()
            .for_each(|(bx, reference)| {
                let xs = bx * BLOCK..((bx + 1) * BLOCK).min(g);
                for by in 0..nb {
                    let ys = by * BLOCK..((by + 1) * BLOCK).min(g);
                    for bz in 0..nb {
                        let (z0, z1) = (bz * BLOCK, ((bz + 1) * BLOCK).min(g));
                        let (mut sum, mut n) = (Vec3::zeros(), 0u32);
                        for x in xs.clone() {
                            for y in ys.clone() {
                                // A row of cells along z is one range of slots.
                                let row = (x * g + y) * g;
                                let (from, to) = (
                                    grid.cell_range(row + z0).start,
                                    grid.cell_range(row + z1 - 1).end,
                                );
                                for q in &paths[from..to] {
                                    sum += q.off0 + q.disp;
                                }
                                n += (to - from) as u32;
                            }
                        }
                        reference[by * nb + bz] = if n > 0 {
                            sum / n as f64
                        } else {
                            Vec3::repeat(f64::NAN)
                        };
                    }
                }
            });
    }

    /// The largest difference of the references of two non-empty blocks
    /// that are periodic neighbours (or one block), m (0 with no pair).
    fn spread(&self) -> f64 {
        // The forward neighbours only: the difference is symmetric.
        let n = self.n;
        let wrap = |v: isize| {
            let m = n as isize;
            (if v < 0 {
                v + m
            } else if v >= m {
                v - m
            } else {
                v
            }) as usize
        };
        // Plane by plane, a row of blocks against each neighbouring row, on
        // squared distances (sqrt is monotonic, so the largest is the same
        // to the bit): a tenth of the step went here while it was a pass per
        // block with its 13 wrapped neighbour indices.
        let refs = &self.reference;
        let largest_sq = (0..n)
            .into_par_iter()
            .map(|x| {
                let mut largest: f64 = 0.0;
                for y in 0..n {
                    let row = (x * n + y) * n;
                    for d in FORWARD_NEIGHBOURS {
                        let other = (wrap(x as isize + d[0]) * n + wrap(y as isize + d[1])) * n;
                        // Empty blocks hold NaN, which max passes over.
                        let (a, o) = (&refs[row..row + n], &refs[other..other + n]);
                        let sq = |p: &Vec3, q: &Vec3| (p - q).norm_squared();
                        // Block z against block z + d[2]: the row's interior
                        // without wrapping, then the end that wraps.
                        largest = match d[2] {
                            0 => a.iter().zip(o).fold(largest, |m, (p, q)| m.max(sq(p, q))),
                            1 => a[..n - 1]
                                .iter()
                                .zip(&o[1..])
                                .fold(largest.max(sq(&a[n - 1], &o[0])), |m, (p, q)| {
                                    m.max(sq(p, q))
                                }),
                            _ => a[1..]
                                .iter()
                                .zip(&o[..n - 1])
                                .fold(largest.max(sq(&a[0], &o[n - 1])), |m, (p, q)| {
                                    m.max(sq(p, q))
                                }),
                        };
                    }
                }
                largest
            })
            .reduce(|| 0.0, f64::max);
        largest_sq.sqrt()
    }

    /// The reference end offset of slot `k`'s block.
    fn of(&self, grid: &CellGrid, k: usize) -> Vec3 {
        self.reference[self.of_cell[grid.cell_of(k)] as usize]
    }
}

/// A bound on the largest distance of `path` from the reference motion that
/// reaches offset `d` at the end of a step of length `dt`, linearly from the
/// start: the chord and the reference are both linear in time, so their
/// difference is largest at an end, and the curve is within its bow of the
/// chord.
fn relative_extent(path: &Path, d: Vec3, dt: f64) -> f64 {
    let start = path.off0 - d * (path.t0 / dt);
    let end = path.off0 + path.disp - d;
    start.norm().max(end.norm()) + path.bow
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
        let needed = self.needed_reach(diameter);
        if 2.0 * needed >= edge {
            return Err(ReachTooLong {
                needed,
                largest_extent: self.ext_max,
            });
        }
        Ok(choose_cells(current, needed, diameter.len(), edge))
    }

    /// The cell edge the extents need: the largest diameter plus twice the
    /// largest extent (with a hair to spare), m.
    pub fn needed_reach(&mut self, diameter: &[f64]) -> f64 {
        (self.d_max, self.ext_max) = diameter
            .par_chunks(PASS_CHUNK)
            .zip(self.extent.par_chunks(PASS_CHUNK))
            .map(|(d, e)| {
                let d = d.iter().fold(0.0, |a: f64, &b| a.max(b));
                (d, e.iter().fold(0.0, |a: f64, &b| a.max(b)))
            })
            .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
        (self.d_max + 2.0 * self.ext_max) * (1.0 + 1e-9)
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
    /// rejects almost all of them before the swept-sphere test. `motion`
    /// gives each particle's motion on its exact path (`Motion`).
    #[allow(clippy::too_many_arguments)]
    pub fn find(
        &mut self,
        pos: &[Vec3],
        diameter: &[f64],
        paths: &[Path],
        motion: Motion,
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
        self.reaches.fill(pos, diameter, &self.extent, bx.edge);
        let reaches = &self.reaches;
        // Slots a and b, b's position seen from a's cell: r from a to b. The
        // secants widened by the bows rule out almost every pair; the rest
        // are resolved on the curves.
        let test = |a: usize, b: usize, r: Vec3, out: &mut Vec<Candidate>| {
            let (pa, pb) = (&paths[a], &paths[b]);
            let contact = 0.5 * (diameter[a] + diameter[b]);
            let w = pb.disp - pa.disp;
            if within_reach(&r, &w, contact + pa.bow + pb.bow).is_none() {
                return;
            }
            let (ma, mb) = (motion.mover(a, pa), motion.mover(b, pb));
            if let Some(t) = first_contact(r, &ma, &mb, contact, 0.0, dt) {
                out.push(Candidate {
                    t,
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
                            // Storage is in cell order: entries are slots.
                            grid.for_each_entry_near(grid.coords_of(a), 1, |b| {
                                if b > a {
                                    test(a, b, bx.min_image(&pos[a], &pos[b]), out);
                                }
                            });
                        }
                    }
                    return;
                }
                for row in (k * chunk)..((k + 1) * chunk).min(rows) {
                    grid.for_each_half_stencil_in_row(row, |a, ranges| {
                        let [xa0, xa1, xa2, ra] = reaches.near[a];
                        let xa = [xa0, xa1, xa2];
                        for &(from, to, shift) in ranges {
                            let s = shift.map(|c| c as f32);
                            let x = [xa[0] - s.x, xa[1] - s.y, xa[2] - s.z];
                            // At least one pass, so that an empty range costs no branch.
                            let mut base = from;
                            loop {
                                let mut hits = reaches.hits(base, to, x, ra);
                                while hits != 0 {
                                    let b = base + hits.trailing_zeros() as usize;
                                    hits &= hits - 1;
                                    test(a, b, pos[b] - (pos[a] - shift), out);
                                }
                                base += LANES;
                                if base >= to {
                                    break;
                                }
                            }
                        }
                    });
                }
            });
        for out in &self.chunk_candidates {
            queue.extend(out);
        }
    }

    /// Where the step stores each particle's absolute extent: the largest
    /// distance of its path from its start-of-step position, m (the step's
    /// paths give it; `relative_extents` replaces them).
    pub fn extents_mut(&mut self) -> &mut Vec<f64> {
        self.relative = false;
        self.spread = 0.0;
        &mut self.extent
    }

    /// Measures each particle's extent from its block's reference motion in
    /// `grid` (storage in its cell order), for the paths at the start of the
    /// step.
    pub fn relative_extents(&mut self, paths: &[Path], grid: &CellGrid, dt: f64) {
        self.blocks.map(grid);
        self.blocks.measure(paths, grid);
        self.spread = self.blocks.spread();
        self.relative = true;
        let (blocks, half) = (&self.blocks, 0.5 * self.spread);
        self.extent
            .par_chunks_mut(PASS_CHUNK)
            .enumerate()
            .for_each(|(c, e)| {
                for (i, e) in e.iter_mut().enumerate() {
                    let k = c * PASS_CHUNK + i;
                    *e = relative_extent(&paths[k], blocks.of(grid, k), dt) + half;
                }
            });
    }

    /// Puts back absolute extents (distance from the start-of-step position).
    pub fn absolute_extents(&mut self, paths: &[Path]) {
        self.relative = false;
        self.spread = 0.0;
        self.extent
            .par_iter_mut()
            .zip(paths.par_iter())
            .for_each(|(e, p)| *e = p.extent());
    }

    /// Particle `k` (slot `k` of `grid`) has a new path (and possibly a new
    /// diameter `d`).
    pub fn path_changed(&mut self, k: usize, path: &Path, d: f64, grid: &CellGrid, dt: f64) {
        self.extent[k] = if self.relative {
            relative_extent(path, self.blocks.of(grid, k), dt) + 0.5 * self.spread
        } else {
            path.extent()
        };
        self.reaches.near[k][3] = reach(d, self.extent[k], self.reaches.margin);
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
        motion: Motion,
        alive: &[bool],
        grid: &CellGrid,
        bx: &PeriodicBox,
        queue: &mut ContactQueue,
    ) {
        let ma = motion.mover(a, &paths[a]);
        let ext_a = self.extent[a];
        let reach = ext_a + self.ext_max + 0.5 * (diameter[a] + self.d_max);
        // References L cells apart differ by up to L spreads, the reaches
        // hold one: L layers cover a pair when reach + (L - 1) spread <= L h.
        let (h, spread) = (grid.cell_edge(), self.spread);
        let layers = ((reach - spread) / (h - spread)).ceil().max(1.0) as usize;
        let extra = ((layers - 1) as f64 * spread * (1.0 + 1e-5)) as f32;
        let reaches = &self.reaches;
        let edge = bx.edge as f32;
        // Storage is in the grid's cell order (the step sorts it before the
        // pair search), so an entry of the cell list is a storage slot.
        grid.for_each_entry_near(grid.coords_of(a), layers, |j| {
            // Each path stays within its extent of its start-of-step position.
            if !reaches.near_pair(a, j, edge, extra) || j == a || !alive[j] {
                return;
            }
            let home = bx.min_image(&pos[a], &pos[j]);
            let contact = 0.5 * (diameter[a] + diameter[j]);
            let mj = motion.mover(j, &paths[j]);
            if let Some(tc) = first_contact(home, &ma, &mj, contact, t, dt) {
                queue.push(tc, a, j);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn block_spread_is_the_largest_neighbour_difference() {
        // Against every pair of periodic neighbours (26 a block) by brute
        // force, with some blocks empty, for 1 to 5 blocks an edge.
        let mut rng = crate::rng::stream(4, crate::rng::Purpose::Placement, 0, 0);
        for n in 1..=5usize {
            let mut blocks = Blocks {
                n,
                ..Blocks::default()
            };
            for _ in 0..n * n * n {
                let empty = rng.gen::<f64>() < 0.3;
                blocks.reference.push(if empty {
                    Vec3::repeat(f64::NAN)
                } else {
                    Vec3::new(rng.gen(), rng.gen(), rng.gen())
                });
            }
            let mut largest: f64 = 0.0;
            let at = |c: [usize; 3]| (c[0] * n + c[1]) * n + c[2];
            for b in 0..n * n * n {
                let c = [b / (n * n), (b / n) % n, b % n];
                for d in 0..27 {
                    let o = [d / 9, (d / 3) % 3, d % 3].map(|k| k + n - 1);
                    let o = at([0, 1, 2].map(|k| (c[k] + o[k]) % n));
                    let occupied = |k: usize| !blocks.reference[k].x.is_nan();
                    if occupied(b) && occupied(o) {
                        largest = largest.max((blocks.reference[b] - blocks.reference[o]).norm());
                    }
                }
            }
            assert_eq!(blocks.spread(), largest, "{n} blocks an edge");
        }
    }

    #[test]
    fn single_precision_test_keeps_every_pair_within_reach() {
        // Pairs whose distance is their reach sum to the last bits, anywhere
        // in boxes of several sizes, across the periodic faces too: the
        // single-precision test must pass every one the exact test passes.
        let mut rng = crate::rng::stream(3, crate::rng::Purpose::Placement, 0, 0);
        for edge in [1e-4, 1e-3, 1e-2] {
            let n = 2000;
            let mut pos = Vec::new();
            let mut diameter = Vec::new();
            let mut extent = Vec::new();
            let mut shifts = Vec::new();
            for _ in 0..n / 2 {
                let d1 = rng.gen_range(1e-7..1e-5) * edge / 1e-3;
                let d2 = rng.gen_range(1e-7..1e-5) * edge / 1e-3;
                let (e1, e2) = (rng.gen_range(0.0..d1), rng.gen_range(0.0..d2));
                let sum = 0.5 * (d1 + d2) + e1 + e2;
                let a = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * edge;
                let mut unit = || rng.gen_range(-1.0..1.0);
                let dir = Vec3::new(unit(), unit(), unit()).normalize();
                let b = a + dir * sum * (1.0 - 1e-12);
                // b wrapped into the box, and the image shift that undoes it.
                let wrapped = b.map(|c| c.rem_euclid(edge));
                pos.extend([a, wrapped]);
                diameter.extend([d1, d2]);
                extent.extend([e1, e2]);
                shifts.push(wrapped - b);
            }
            let mut r = Reaches::default();
            r.fill(&pos, &diameter, &extent, edge);
            for (k, shift) in shifts.iter().enumerate() {
                let (a, b) = (2 * k, 2 * k + 1);
                let s = shift.map(|c| c as f32);
                let [x, y, z, reach] = r.near[a];
                let x = [x + s.x, y + s.y, z + s.z];
                assert_eq!(r.hits(b, b + 1, x, reach), 1, "edge {edge}, pair {k}");
                assert!(r.near_pair(a, b, edge as f32, 0.0), "edge {edge}, pair {k}");
            }
            // Lanes past `to` never count.
            assert_eq!(r.hits(0, 0, [0.0; 3], f32::MAX), 0);
        }
    }
}
