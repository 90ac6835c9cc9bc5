//! Broad phases for the per-step neighbour queries, rebuilt every step without allocating
//! once warm. Each query visits a superset of the items within its radius (inflated by a
//! relative 1e-5 plus 1e-4 m against rounding), so a caller that filters by true distance gets
//! exactly the brute-force answer.
//!
//! - [`UavGrid`]: 3-D cells for the UAVs, sized to the swarm. A query visits the cells that
//!   meet a ball, one contiguous slice per (y, z) row of cells, so its cost follows the ball's
//!   volume rather than the crowd's. Items outside the box are clamped into the border
//!   cells, which the queries treat as reaching to infinity.
//! - [`XIndex`]: items sorted by x, for the few obstacles (the corridor is long in x).
//! - [`LegacyCells`]: the 2.75 m x–y columns of the former UAV grid, kept only because the
//!   minimum-separation metric depends on them (see `collide`).

/// Inflates a query radius against rounding in the cell arithmetic.
#[inline(always)]
fn inflate(radius: f32) -> f32 {
    radius * (1.0 + 1e-5) + 1e-4
}

/// `floor(v)` clamped to `0..=max` (NaN → 0) for a cell coordinate `v`.
#[inline(always)]
fn cell_index(v: f32, max: f32) -> usize {
    // `max(0.0)` also maps NaN to 0; the value is then in `0..=max`, a small integer range.
    v.max(0.0).min(max) as u32 as usize
}

/// One UAV in a [`UavGrid`]: its centre and index.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Point {
    pub pos: [f32; 3],
    pub index: u32,
}

/// A 3-D grid of UAV centres over the corridor box; cell `(x, y, z)` is at
/// `(z · ny + y) · nx + x`, so a row of cells along x is one contiguous slice of items. A query
/// costs per row of cells it meets and per item in them; the sides may differ per axis (the
/// env uses cubes, which measured best).
#[derive(Clone, Debug, Default)]
pub(crate) struct UavGrid {
    origin: [f32; 3],
    cell_m: [f32; 3],
    inv_cell_m: [f32; 3],
    dims: [usize; 3],
    /// `dims − 1` as floats (the largest cell coordinate per axis).
    max_coord: [f32; 3],
    /// `cell_start[c]..cell_start[c + 1]` indexes `items` for cell `c`.
    cell_start: Vec<u32>,
    items: Vec<Point>,
    staging: Vec<(u32, Point)>,
}

impl UavGrid {
    /// A grid covering the box `[min, max]` with cells of sides `cell_m` (x, y, z).
    pub fn new(min: [f32; 3], max: [f32; 3], cell_m: [f32; 3]) -> Self {
        let dims: [usize; 3] =
            core::array::from_fn(|a| (((max[a] - min[a]) / cell_m[a]).ceil() as usize).max(1));
        let cells: usize = dims.iter().product();
        UavGrid {
            origin: min,
            cell_m,
            inv_cell_m: core::array::from_fn(|a| 1.0 / cell_m[a]),
            dims,
            max_coord: core::array::from_fn(|a| (dims[a] - 1) as f32),
            cell_start: vec![0; cells + 1],
            items: Vec::new(),
            staging: Vec::new(),
        }
    }

    /// The cell's longest side, metres.
    pub fn cell_m(&self) -> f32 {
        self.cell_m.iter().fold(0.0f32, |m, c| m.max(*c))
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    #[inline(always)]
    fn coord(&self, v: f32, axis: usize) -> usize {
        cell_index(
            (v - self.origin[axis]) * self.inv_cell_m[axis],
            self.max_coord[axis],
        )
    }

    /// Squared distance along `axis` from `v` to cell `c`'s slab (0 inside); the border cells
    /// reach to infinity.
    #[inline(always)]
    fn gap2(&self, v: f32, c: usize, axis: usize) -> f32 {
        let lo = self.origin[axis] + c as f32 * self.cell_m[axis];
        let below = if c > 0 { lo - v } else { 0.0 };
        let above = if c + 1 < self.dims[axis] {
            v - (lo + self.cell_m[axis])
        } else {
            0.0
        };
        let g = below.max(above).max(0.0);
        g * g
    }

    /// Rebuilds the grid from `(index, centre)` pairs (stable: insertion order within a cell).
    pub fn rebuild(&mut self, points: impl Iterator<Item = (u32, [f32; 3])>) {
        self.staging.clear();
        let [nx, ny, _] = self.dims;
        for (index, pos) in points {
            let c =
                (self.coord(pos[2], 2) * ny + self.coord(pos[1], 1)) * nx + self.coord(pos[0], 0);
            self.staging.push((c as u32, Point { pos, index }));
        }
        self.cell_start.iter_mut().for_each(|c| *c = 0);
        for (c, _) in &self.staging {
            self.cell_start[*c as usize + 1] += 1;
        }
        for c in 1..self.cell_start.len() {
            self.cell_start[c] += self.cell_start[c - 1];
        }
        self.items.clear();
        self.items.resize(self.staging.len(), Point::default());
        // cell_start is used as the write cursor, then restored.
        for (c, p) in &self.staging {
            let slot = &mut self.cell_start[*c as usize];
            self.items[*slot as usize] = *p;
            *slot += 1;
        }
        for c in (1..self.cell_start.len()).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
    }

    /// Calls `f` for every item in the cells that meet the ball `centre ± radius` (inflated),
    /// which includes every item within `radius` of `centre`. Rows of cells are visited by z,
    /// then y, then x; items in a cell in insertion order.
    #[inline(always)]
    pub fn for_each_in_ball(&self, centre: [f32; 3], radius: f32, mut f: impl FnMut(&Point)) {
        self.for_each_run_in_ball(centre, radius, |run| run.iter().for_each(&mut f));
    }

    /// [`UavGrid::for_each_in_ball`] by runs: calls `f` with the items of consecutive cells
    /// of one row at a time (so the caller can process them without a branch per item).
    #[inline(always)]
    pub fn for_each_run_in_ball(&self, centre: [f32; 3], radius: f32, mut f: impl FnMut(&[Point])) {
        if self.cell_start.len() == 2 {
            // One cell: everything.
            f(&self.items);
            return;
        }
        let r = inflate(radius);
        let r2 = r * r;
        let [nx, ny, _] = self.dims;
        let x0 = self.coord(centre[0] - r, 0);
        let x1 = self.coord(centre[0] + r, 0);
        let (y0, y1) = (self.coord(centre[1] - r, 1), self.coord(centre[1] + r, 1));
        let (z0, z1) = (self.coord(centre[2] - r, 2), self.coord(centre[2] + r, 2));
        // Rows are trimmed to the ball only when they span several cells: for a coarse grid
        // the bounding box is as good and cheaper.
        let trim = x1 - x0 >= 2;
        for cz in z0..=z1 {
            let dz2 = self.gap2(centre[2], cz, 2);
            for cy in y0..=y1 {
                let dyz2 = dz2 + self.gap2(centre[1], cy, 1);
                if dyz2 > r2 {
                    continue;
                }
                let (a, b) = if trim {
                    let rx = (r2 - dyz2).sqrt();
                    (self.coord(centre[0] - rx, 0), self.coord(centre[0] + rx, 0))
                } else {
                    (x0, x1)
                };
                let row = (cz * ny + cy) * nx;
                let start = self.cell_start[row + a] as usize;
                let end = self.cell_start[row + b + 1] as usize;
                f(&self.items[start..end]);
            }
        }
    }

    /// Every item, in cell order.
    #[cfg(test)]
    pub fn items(&self) -> &[Point] {
        &self.items
    }
}

/// Items sorted by x (ties by id), for the obstacles.
#[derive(Clone, Debug, Default)]
pub(crate) struct XIndex {
    entries: Vec<(f32, u32)>,
}

impl XIndex {
    /// Rebuilds from the items' x coordinates; item `k` gets id `k`.
    pub fn rebuild(&mut self, xs: impl Iterator<Item = f32>) {
        self.entries.clear();
        self.entries
            .extend(xs.enumerate().map(|(k, x)| (x, k as u32)));
        self.entries
            .sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }

    /// Calls `f` with the id of every item whose x is within `reach` (inflated) of `x`, in x
    /// order.
    #[inline(always)]
    pub fn for_each_near(&self, x: f32, reach: f32, mut f: impl FnMut(usize)) {
        let r = inflate(reach);
        let (lo, hi) = (x - r, x + r);
        let start = self.entries.partition_point(|e| e.0 < lo);
        for &(ex, id) in &self.entries[start..] {
            if ex > hi {
                break;
            }
            f(id as usize);
        }
    }
}

/// The x–y cells of the former UAV grid: `nx × ny` square columns of side `cell_m` from
/// `origin`, with coordinates computed exactly as that grid did.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LegacyCells {
    origin: [f32; 2],
    inv_cell_m: f32,
    nx: usize,
    ny: usize,
}

impl LegacyCells {
    /// Columns covering `[min, max]` (x–y) with side `cell_m`.
    pub fn new(min: [f32; 2], max: [f32; 2], cell_m: f32) -> Self {
        LegacyCells {
            origin: min,
            inv_cell_m: 1.0 / cell_m,
            nx: (((max[0] - min[0]) / cell_m).ceil() as usize).max(1),
            ny: (((max[1] - min[1]) / cell_m).ceil() as usize).max(1),
        }
    }

    #[inline]
    fn coord(&self, v: f32, axis: usize, n: usize) -> usize {
        // Truncation is floor for non-negative values; `as` maps NaN and negatives to 0.
        let c = (v - self.origin[axis]) * self.inv_cell_m;
        (c as usize).min(n - 1)
    }

    /// The `(x, y)` column of a position.
    #[inline]
    pub fn cell_of(&self, pos: [f32; 3]) -> [usize; 2] {
        [
            self.coord(pos[0], 0, self.nx),
            self.coord(pos[1], 1, self.ny),
        ]
    }

    /// The columns `[[x0, x1], [y0, y1]]` (inclusive) that the former grid visited for the
    /// square `centre ± reach`.
    #[inline]
    pub fn cell_range(&self, centre: [f32; 3], reach: f32) -> [[usize; 2]; 2] {
        [
            [
                self.coord(centre[0] - reach, 0, self.nx),
                self.coord(centre[0] + reach, 0, self.nx),
            ],
            [
                self.coord(centre[1] - reach, 1, self.ny),
                self.coord(centre[1] + reach, 1, self.ny),
            ],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
        (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f32>().sqrt()
    }

    #[test]
    fn ball_query_finds_everything_within_the_radius() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for cell_m in [
            [0.5f32; 3],
            [0.9; 3],
            [2.0; 3],
            [5.2; 3],
            [0.3, 1.1, 0.8],
            [50.0; 3],
        ] {
            let mut g = UavGrid::new([0.0, -6.0, 0.0], [40.0, 6.0, 6.0], cell_m);
            for _ in 0..20 {
                // Some points outside the box, to exercise the clamped border cells.
                let pts: Vec<[f32; 3]> = (0..300)
                    .map(|_| {
                        [
                            rng.random_range(-1.0..41.0),
                            rng.random_range(-7.0..7.0),
                            rng.random_range(-1.0..7.0),
                        ]
                    })
                    .collect();
                g.rebuild(pts.iter().enumerate().map(|(i, p)| (i as u32, *p)));
                assert_eq!(g.items().len(), pts.len());
                for _ in 0..20 {
                    let c = pts[rng.random_range(0..pts.len())];
                    let radius = rng.random_range(0.0..6.0);
                    let mut found: Vec<u32> = Vec::new();
                    g.for_each_in_ball(c, radius, |it| {
                        if dist(it.pos, c) <= radius {
                            found.push(it.index);
                        }
                    });
                    found.sort();
                    let want: Vec<u32> = (0..pts.len() as u32)
                        .filter(|&i| dist(pts[i as usize], c) <= radius)
                        .collect();
                    assert_eq!(found, want, "cell {cell_m:?} radius {radius}");
                }
            }
        }
    }

    #[test]
    fn x_index_finds_everything_within_reach() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut ix = XIndex::default();
        for _ in 0..50 {
            let xs: Vec<f32> = (0..20).map(|_| rng.random_range(0.0..40.0)).collect();
            ix.rebuild(xs.iter().copied());
            let x = rng.random_range(-2.0..42.0);
            let reach = rng.random_range(0.0..8.0);
            let mut found = Vec::new();
            ix.for_each_near(x, reach, |k| found.push(k));
            found.sort();
            let want: Vec<usize> = (0..xs.len())
                .filter(|&k| (xs[k] - x).abs() <= reach)
                .collect();
            assert!(
                want.iter().all(|k| found.contains(k)),
                "{want:?} ⊄ {found:?}"
            );
        }
    }
}
