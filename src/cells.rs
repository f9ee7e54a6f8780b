//! Cell list over the periodic box: particles sorted by cell with a counting
//! sort (no per-step allocation once grown), and neighbour-cell iteration that
//! wraps across the periodic faces and never visits a cell twice (MODEL.md section 5).

use crate::periodic::Vec3;

#[derive(Debug, Default)]
pub struct CellGrid {
    /// Cells per box edge.
    n: usize,
    /// Cell edge, m.
    h: f64,
    /// `start[c]..start[c + 1]` indexes `items` for cell c.
    start: Vec<u32>,
    /// Particle indices, grouped by cell, ascending within a cell.
    items: Vec<u32>,
    /// Cell of each particle.
    cell_of: Vec<u32>,
}

impl CellGrid {
    /// Sorts `positions` (wrapped into [0, edge)) into `n`^3 cells.
    pub fn build(&mut self, positions: &[Vec3], n: usize, edge: f64) {
        let n = n.max(1);
        self.n = n;
        self.h = edge / n as f64;
        let cells = n * n * n;
        self.start.clear();
        self.start.resize(cells + 1, 0);
        self.cell_of.clear();
        let inv_h = 1.0 / self.h;
        for x in positions {
            let c = self.flat(self.coords_scaled(x, inv_h));
            self.cell_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(positions.len(), 0);
        // Fill cursor per cell reuses the counts: walk particles in index order so
        // each cell's list is ascending, which fixes the pair order for any thread count.
        let mut cursor: Vec<u32> = self.start[..cells].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut cursor[c as usize];
            self.items[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    pub fn cells_per_edge(&self) -> usize {
        self.n
    }

    pub fn cell_edge(&self) -> f64 {
        self.h
    }

    pub fn cell_count(&self) -> usize {
        self.n * self.n * self.n
    }

    fn coords_scaled(&self, x: &Vec3, inv_h: f64) -> [usize; 3] {
        let n = self.n;
        [0, 1, 2].map(|k| ((x[k] * inv_h) as usize).min(n - 1))
    }

    fn flat(&self, c: [usize; 3]) -> usize {
        (c[0] * self.n + c[1]) * self.n + c[2]
    }

    /// The particles of flat cell index `c`.
    pub fn cell(&self, c: usize) -> &[u32] {
        &self.items[self.cell_range(c)]
    }

    /// Where cell `c`'s particles lie in the cell-ordered list.
    pub fn cell_range(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c] as usize..self.start[c + 1] as usize
    }

    /// Coordinates of particle `i`'s cell.
    pub fn coords_of(&self, i: usize) -> [usize; 3] {
        self.coords_of_cell(self.cell_of[i] as usize)
    }

    fn coords_of_cell(&self, c: usize) -> [usize; 3] {
        let n = self.n;
        [c / (n * n), (c / n) % n, c % n]
    }

    /// The 13 neighbour cells of flat cell `c` that come after it in a fixed
    /// half stencil, each with the image shift to add to a position in that cell
    /// so that it is seen from cell `c` across any periodic face. Together with
    /// the pairs inside `c`, visiting these finds every pair of neighbouring cells
    /// exactly once. Needs at least 3 cells per edge.
    pub fn half_stencil(&self, c: usize) -> [(usize, Vec3); 13] {
        debug_assert!(self.n >= 3);
        let n = self.n;
        let edge = self.h * n as f64;
        let [x, y, z] = [c / (n * n), (c / n) % n, c % n];
        let step = |c: usize, d: i32| -> (usize, f64) {
            match d {
                -1 if c == 0 => (n - 1, -edge),
                -1 => (c - 1, 0.0),
                1 if c == n - 1 => (0, edge),
                1 => (c + 1, 0.0),
                _ => (c, 0.0),
            }
        };
        let mut out = [(0usize, Vec3::zeros()); 13];
        for (k, d) in HALF_STENCIL.iter().enumerate() {
            let (cx, sx) = step(x, d[0]);
            let (cy, sy) = step(y, d[1]);
            let (cz, sz) = step(z, d[2]);
            out[k] = ((cx * n + cy) * n + cz, Vec3::new(sx, sy, sz));
        }
        out
    }

    /// Calls `f` for every particle in the cells within `layers` cells of
    /// `centre` on each axis, periodic, each cell once.
    pub fn for_each_near(&self, centre: [usize; 3], layers: usize, mut f: impl FnMut(u32)) {
        let n = self.n;
        let span = |c: usize| -> (usize, usize) {
            if 2 * layers + 1 >= n {
                (0, n)
            } else {
                ((c + n - layers) % n, 2 * layers + 1)
            }
        };
        let (x0, nx) = span(centre[0]);
        let (y0, ny) = span(centre[1]);
        let (z0, nz) = span(centre[2]);
        for dx in 0..nx {
            let x = (x0 + dx) % n;
            for dy in 0..ny {
                let y = (y0 + dy) % n;
                let row = (x * n + y) * n;
                for dz in 0..nz {
                    let z = (z0 + dz) % n;
                    for &j in self.cell(row + z) {
                        f(j);
                    }
                }
            }
        }
    }
}

/// Offsets of the half stencil: the 13 of the 26 neighbours lexicographically
/// after (0, 0, 0).
const HALF_STENCIL: [[i32; 3]; 13] = [
    [0, 0, 1],
    [0, 1, -1],
    [0, 1, 0],
    [0, 1, 1],
    [1, -1, -1],
    [1, -1, 0],
    [1, -1, 1],
    [1, 0, -1],
    [1, 0, 0],
    [1, 0, 1],
    [1, 1, -1],
    [1, 1, 0],
    [1, 1, 1],
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_wrap_and_are_unique() {
        let edge = 1.0;
        let pts: Vec<Vec3> = (0..64)
            .map(|i| {
                let (a, b, c) = (i % 4, (i / 4) % 4, i / 16);
                Vec3::new(a as f64 + 0.5, b as f64 + 0.5, c as f64 + 0.5) * 0.25
            })
            .collect();
        let mut g = CellGrid::default();
        g.build(&pts, 4, edge);
        // A corner cell's 27 neighbours wrap across all three faces.
        let mut seen = Vec::new();
        g.for_each_near(g.coords_of(0), 1, |j| seen.push(j));
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), 27);
        // More layers than the grid holds: every particle exactly once.
        let mut all = Vec::new();
        g.for_each_near(g.coords_of(5), 3, |j| all.push(j));
        assert_eq!(all.len(), 64);
        all.sort();
        all.dedup();
        assert_eq!(all.len(), 64);
    }

    #[test]
    fn half_stencil_covers_each_neighbour_pair_once() {
        let n = 5;
        let pts: Vec<Vec3> = Vec::new();
        let mut g = CellGrid::default();
        g.build(&pts, n, 1.0);
        let mut pairs = std::collections::HashSet::new();
        for c in 0..g.cell_count() {
            for (nc, shift) in g.half_stencil(c) {
                assert!(pairs.insert((c.min(nc), c.max(nc))), "pair {c}-{nc} twice");
                // The shift is non-zero exactly on the axes that wrapped.
                let (a, b) = (g.coords_of_cell(c), g.coords_of_cell(nc));
                for k in 0..3 {
                    let wrapped = (a[k] as i64 - b[k] as i64).abs() > 1;
                    assert_eq!(wrapped, shift[k] != 0.0);
                }
            }
        }
        assert_eq!(pairs.len(), g.cell_count() * 13);
    }
}
