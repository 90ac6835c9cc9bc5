//! The world as the per-step passes read it ([`World`], borrowed from the env), and the
//! per-step neighbour lists ([`Neighbours`]) that the collision checks and sensing share.

use crate::config::ScenarioConfig;
use crate::geometry::{dot, sub, V3};
use crate::grid::{LegacyCells, UavGrid, XIndex};
use crate::world::Ball;

/// The world at one instant, with its broad phases.
#[derive(Clone, Copy, Debug)]
pub(crate) struct World<'a> {
    pub config: &'a ScenarioConfig,
    pub pos: &'a [V3],
    pub vel: &'a [V3],
    /// UAVs in the world now.
    pub alive: &'a [bool],
    pub balls: &'a [Ball],
    pub pillars: &'a [[f32; 2]],
    /// The UAVs that were in the world when the grid was last built (a superset of `alive`).
    pub uav_grid: &'a UavGrid,
    /// Balls by x (rebuilt with the grid).
    pub balls_by_x: &'a XIndex,
    /// Pillars by x.
    pub pillars_by_x: &'a XIndex,
    /// The former UAV grid's columns (minimum-separation rule).
    pub legacy_cells: &'a LegacyCells,
}

/// Per UAV, every other UAV of the grid within a radius of its own choosing, with the squared
/// centre distance (computed as `dot(pos[k] − pos[i])`, like every other distance to it);
/// and the pairs `i < k` closer than a common `pair_reach`, for the collision checks.
#[derive(Clone, Debug, Default)]
pub(crate) struct Neighbours {
    /// Lists of all UAVs back to back; only `..len` is meaningful (the rest is room to write
    /// into without a branch per item).
    entries: Vec<(u32, f32)>,
    len: usize,
    /// UAV `i`'s list is `entries[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    radius: Vec<f32>,
    /// Pairs `(i, k)`, `i < k`, with `d2 ≤ pair_reach²`, by `i`; only `..pairs_len`.
    pairs: Vec<(u32, u32)>,
    pairs_len: usize,
}

impl Neighbours {
    /// Gathers, for every UAV `i` in the world, the other UAVs of the grid `k` with
    /// `d2 ≤ radius(i)²` (the lists of other UAVs are empty), and the pairs closer than
    /// `pair_reach`, which must not exceed any `radius(i)`.
    pub fn gather(&mut self, w: World<'_>, pair_reach: f32, radius: impl Fn(usize) -> f32) {
        let n = w.pos.len();
        let room = w.uav_grid.len();
        self.len = 0;
        self.start.clear();
        self.radius.clear();
        self.radius.resize(n, 0.0);
        for i in 0..n {
            self.start.push(self.len as u32);
            if !w.alive[i] {
                continue;
            }
            let r = radius(i);
            debug_assert!(r >= pair_reach);
            self.radius[i] = r;
            let r2 = r * r;
            let p = w.pos[i];
            let me = i as u32;
            // Room for every item of the grid, so the writes below cannot run out.
            if self.entries.len() < self.len + room {
                self.entries.resize(self.len + room, (0, 0.0));
            }
            let mut len = self.len;
            let entries = &mut self.entries[..];
            w.uav_grid.for_each_run_in_ball(p, r, |run| {
                // Write every item, keep those within reach: no branch per item.
                for it in run {
                    let d = sub(it.pos, p);
                    let d2 = dot(d, d);
                    entries[len] = (it.index, d2);
                    len += usize::from((d2 <= r2) & (it.index != me));
                }
            });
            self.len = len;
        }
        self.start.push(self.len as u32);
        // The close pairs, from the (short) lists.
        let pair2 = pair_reach * pair_reach;
        if self.pairs.len() < self.len {
            self.pairs.resize(self.len, (0, 0));
        }
        let mut m = 0;
        for i in 0..n {
            let (s, e) = (self.start[i] as usize, self.start[i + 1] as usize);
            let me = i as u32;
            for &(k, d2) in &self.entries[s..e] {
                self.pairs[m] = (me, k);
                m += usize::from((d2 <= pair2) & (k > me));
            }
        }
        self.pairs_len = m;
    }

    /// UAV `i`'s list and its radius: every other UAV of the grid whose squared distance is
    /// at most `radius²` (as computed in f32) is in the list, and no other.
    #[inline]
    pub fn of(&self, i: usize) -> (&[(u32, f32)], f32) {
        let (s, e) = (self.start[i] as usize, self.start[i + 1] as usize);
        (&self.entries[s..e], self.radius[i])
    }

    /// Every pair `(i, k)`, `i < k`, whose squared distance is at most `pair_reach²`, by `i`.
    #[inline]
    pub fn close_pairs(&self) -> &[(u32, u32)] {
        &self.pairs[..self.pairs_len]
    }
}
