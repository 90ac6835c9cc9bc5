//! Uniform grid (spatial hash) over the corridor's x–y plane for neighbour queries.
//!
//! Rebuilt every step with a counting sort (no per-step allocation once warm). A query visits
//! the cells overlapping the square of half-width `reach` around a point; every item whose
//! horizontal offset is within `reach` on both axes is visited, so a caller that filters by
//! true distance ≤ `reach` gets exactly the brute-force answer. Items outside the grid are
//! clamped into the border cells, which keeps that guarantee.

/// What a grid item is; ordered so that ties between kinds are broken the same everywhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum ItemKind {
    Uav,
    Ball,
    Pillar,
}

/// One item: a position and what it is.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Item {
    pub pos: [f32; 3],
    pub kind: ItemKind,
    pub index: u32,
}

#[derive(Clone, Debug, Default)]
pub(crate) struct Grid {
    origin: [f32; 2],
    inv_cell_m: f32,
    nx: usize,
    ny: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `items` for cell `c`.
    cell_start: Vec<u32>,
    items: Vec<Item>,
    staging: Vec<(u32, Item)>,
}

impl Grid {
    /// A grid covering `[min, max]` (x–y) with square cells of side `cell_m`.
    pub fn new(min: [f32; 2], max: [f32; 2], cell_m: f32) -> Self {
        let nx = (((max[0] - min[0]) / cell_m).ceil() as usize).max(1);
        let ny = (((max[1] - min[1]) / cell_m).ceil() as usize).max(1);
        Grid {
            origin: min,
            inv_cell_m: 1.0 / cell_m,
            nx,
            ny,
            cell_start: vec![0; nx * ny + 1],
            items: Vec::new(),
            staging: Vec::new(),
        }
    }

    #[inline]
    fn cell_coord(&self, v: f32, axis: usize, n: usize) -> usize {
        // Truncation is floor for non-negative values; `as` maps NaN and negatives to 0.
        let c = (v - self.origin[axis]) * self.inv_cell_m;
        (c as usize).min(n - 1)
    }

    /// Starts a rebuild; follow with [`Grid::push`] calls and one [`Grid::finish`].
    pub fn clear(&mut self) {
        self.staging.clear();
    }

    #[inline]
    pub fn push(&mut self, item: Item) {
        let cx = self.cell_coord(item.pos[0], 0, self.nx);
        let cy = self.cell_coord(item.pos[1], 1, self.ny);
        self.staging.push(((cy * self.nx + cx) as u32, item));
    }

    /// Sorts the staged items into cells (stable: insertion order within a cell).
    pub fn finish(&mut self) {
        self.cell_start.iter_mut().for_each(|c| *c = 0);
        for (c, _) in &self.staging {
            self.cell_start[*c as usize + 1] += 1;
        }
        for c in 1..self.cell_start.len() {
            self.cell_start[c] += self.cell_start[c - 1];
        }
        let dummy = Item {
            pos: [0.0; 3],
            kind: ItemKind::Uav,
            index: 0,
        };
        self.items.clear();
        self.items.resize(self.staging.len(), dummy);
        // cell_start is used as the write cursor, then restored.
        for (c, item) in &self.staging {
            let slot = &mut self.cell_start[*c as usize];
            self.items[*slot as usize] = *item;
            *slot += 1;
        }
        for c in (1..self.cell_start.len()).rev() {
            self.cell_start[c] = self.cell_start[c - 1];
        }
        self.cell_start[0] = 0;
    }

    /// Calls `f` for every item in the cells overlapping the square `centre ± reach` (x–y).
    #[inline(always)]
    pub fn for_each_near(&self, centre: [f32; 3], reach: f32, mut f: impl FnMut(&Item)) {
        let x0 = self.cell_coord(centre[0] - reach, 0, self.nx);
        let x1 = self.cell_coord(centre[0] + reach, 0, self.nx);
        let y0 = self.cell_coord(centre[1] - reach, 1, self.ny);
        let y1 = self.cell_coord(centre[1] + reach, 1, self.ny);
        for cy in y0..=y1 {
            let row = cy * self.nx;
            let start = self.cell_start[row + x0] as usize;
            let end = self.cell_start[row + x1 + 1] as usize;
            // Cells of one row are contiguous, so the row's range is one slice.
            for item in &self.items[start..end] {
                f(item);
            }
        }
    }

    /// Every item, in cell order.
    #[cfg(test)]
    pub fn items(&self) -> &[Item] {
        &self.items
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn query_finds_everything_within_reach() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut g = Grid::new([0.0, -6.0], [40.0, 6.0], 2.75);
        for _ in 0..20 {
            g.clear();
            let pts: Vec<[f32; 3]> = (0..200)
                .map(|_| {
                    [
                        rng.random_range(-1.0..41.0),
                        rng.random_range(-7.0..7.0),
                        rng.random_range(0.0..6.0),
                    ]
                })
                .collect();
            for (i, p) in pts.iter().enumerate() {
                g.push(Item {
                    pos: *p,
                    kind: ItemKind::Uav,
                    index: i as u32,
                });
            }
            g.finish();
            assert_eq!(g.items().len(), pts.len());
            let c = [
                rng.random_range(0.0..40.0),
                rng.random_range(-6.0..6.0),
                3.0,
            ];
            let reach = 5.5;
            let mut found: Vec<u32> = Vec::new();
            g.for_each_near(c, reach, |it| {
                let d = [it.pos[0] - c[0], it.pos[1] - c[1]];
                if (d[0] * d[0] + d[1] * d[1]).sqrt() <= reach {
                    found.push(it.index);
                }
            });
            found.sort();
            let want: Vec<u32> = (0..pts.len() as u32)
                .filter(|&i| {
                    let p = pts[i as usize];
                    let d = [p[0] - c[0], p[1] - c[1]];
                    (d[0] * d[0] + d[1] * d[1]).sqrt() <= reach
                })
                .collect();
            assert_eq!(found, want);
        }
    }
}
