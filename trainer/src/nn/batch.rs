//! A batch of agent inputs laid out for the batched DSRNet forward.
//!
//! own: (B, D_OWN); entities: (B, k_pad, D_ENT) with kinds (B, k_pad) as
//! `EntityKind::index()` and a presence mask (B, k_pad). `k_pad` is the largest entity count
//! in the batch (at most `MAX_ENTITIES`), so tokens per agent are `k_pad + 1` with the own
//! token first; absent rows are zero and masked out.

use dsrnet_runtime::{Features, D_ENT, D_OWN, MAX_ENTITIES};

/// Agent inputs of a whole batch, row-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AgentBatch {
    n_agents: usize,
    k_pad: usize,
    /// Own features, (B, D_OWN).
    pub own: Vec<f32>,
    /// Entity rows, (B, k_pad, D_ENT); absent rows zero.
    pub entities: Vec<f32>,
    /// Entity kind indices, (B, k_pad); absent rows 0.
    pub kinds: Vec<u8>,
    /// Entity presence, (B, k_pad).
    pub mask: Vec<bool>,
}

/// A feature set holds more entity rows than the batch was padded for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct TooManyEntities {
    /// Entities in the rejected feature set.
    pub n_entities: usize,
    /// The batch's padding.
    pub k_pad: usize,
}

impl core::fmt::Display for TooManyEntities {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "feature set has {} entities; the batch is padded to {}",
            self.n_entities, self.k_pad
        )
    }
}

impl std::error::Error for TooManyEntities {}

impl AgentBatch {
    /// A batch of the given feature sets, padded to their largest entity count.
    pub fn from_features(features: &[Features]) -> Self {
        let mut batch = AgentBatch::default();
        batch.refill(features);
        batch
    }

    /// An empty batch padded to `k_pad` entities (capped at `MAX_ENTITIES`), for [`AgentBatch::push`].
    pub fn with_k_pad(k_pad: usize, capacity: usize) -> Self {
        let k_pad = k_pad.min(MAX_ENTITIES);
        AgentBatch {
            n_agents: 0,
            k_pad,
            own: Vec::with_capacity(capacity * D_OWN),
            entities: Vec::with_capacity(capacity * k_pad * D_ENT),
            kinds: Vec::with_capacity(capacity * k_pad),
            mask: Vec::with_capacity(capacity * k_pad),
        }
    }

    /// Replaces the contents with `features`, reusing the allocations.
    pub fn refill(&mut self, features: &[Features]) {
        let k_pad = features
            .iter()
            .map(|f| f.n_entities.min(MAX_ENTITIES))
            .max()
            .unwrap_or(0);
        self.clear(k_pad);
        for f in features {
            self.push_unchecked(f);
        }
    }

    /// Removes every agent and sets the padding to `k_pad` (capped at `MAX_ENTITIES`).
    pub fn clear(&mut self, k_pad: usize) {
        self.n_agents = 0;
        self.k_pad = k_pad.min(MAX_ENTITIES);
        self.own.clear();
        self.entities.clear();
        self.kinds.clear();
        self.mask.clear();
    }

    /// Appends one agent; fails when it has more entities than `k_pad`.
    pub fn push(&mut self, f: &Features) -> Result<(), TooManyEntities> {
        if f.n_entities > self.k_pad {
            return Err(TooManyEntities {
                n_entities: f.n_entities,
                k_pad: self.k_pad,
            });
        }
        self.push_unchecked(f);
        Ok(())
    }

    fn push_unchecked(&mut self, f: &Features) {
        let n = f.n_entities.min(self.k_pad);
        self.own.extend_from_slice(&f.own);
        for j in 0..self.k_pad {
            if j < n {
                self.entities.extend_from_slice(&f.entities[j]);
                self.kinds.push(f.kinds[j].index() as u8);
                self.mask.push(true);
            } else {
                self.entities.extend_from_slice(&[0.0; D_ENT]);
                self.kinds.push(0);
                self.mask.push(false);
            }
        }
        self.n_agents += 1;
    }

    /// Replaces the contents with a copy of `other`, reusing the allocations.
    pub fn copy_from(&mut self, other: &AgentBatch) {
        self.clear(other.k_pad);
        self.n_agents = other.n_agents;
        self.own.extend_from_slice(&other.own);
        self.entities.extend_from_slice(&other.entities);
        self.kinds.extend_from_slice(&other.kinds);
        self.mask.extend_from_slice(&other.mask);
    }

    /// Appends rows `rows` of `other`, which must have this batch's padding (the rows keep
    /// their padded layout, so a network computes on them exactly what it computes on them
    /// in `other`).
    ///
    /// # Panics
    /// When the paddings differ or `rows` is out of `other`'s range.
    pub fn extend_rows(&mut self, other: &AgentBatch, rows: core::ops::Range<usize>) {
        assert_eq!(self.k_pad, other.k_pad, "rows keep their padding");
        assert!(rows.end <= other.n_agents, "rows within the batch");
        let k = self.k_pad;
        let (a, b) = (rows.start, rows.end);
        self.own.extend_from_slice(&other.own[a * D_OWN..b * D_OWN]);
        self.entities
            .extend_from_slice(&other.entities[a * k * D_ENT..b * k * D_ENT]);
        self.kinds.extend_from_slice(&other.kinds[a * k..b * k]);
        self.mask.extend_from_slice(&other.mask[a * k..b * k]);
        self.n_agents += b - a;
    }

    /// Number of agents B.
    pub fn n_agents(&self) -> usize {
        self.n_agents
    }

    /// Entity rows per agent.
    pub fn k_pad(&self) -> usize {
        self.k_pad
    }

    /// Tokens per agent (`k_pad + 1`: the own token first).
    pub fn n_tokens(&self) -> usize {
        self.k_pad + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dsrnet_runtime::EntityKind;

    #[test]
    fn pads_to_the_largest_entity_count_and_masks_the_rest() {
        let mut a = Features {
            n_entities: 2,
            ..Features::default()
        };
        a.entities[0][0] = 1.0;
        a.entities[1][0] = 2.0;
        a.kinds[1] = EntityKind::Obstacle;
        a.own[3] = 0.5;
        let b = Features::default();
        let batch = AgentBatch::from_features(&[a, b]);
        assert_eq!((batch.n_agents(), batch.k_pad()), (2, 2));
        assert_eq!(batch.mask, vec![true, true, false, false]);
        assert_eq!(batch.kinds, vec![0, 1, 0, 0]);
        assert_eq!(batch.entities[D_ENT], 2.0);
        assert_eq!(batch.own[3], 0.5);
        let mut fixed = AgentBatch::with_k_pad(1, 2);
        assert!(fixed.push(&batch_features_with(2)).is_err());
        assert!(fixed.push(&batch_features_with(1)).is_ok());
    }

    fn batch_features_with(n: usize) -> Features {
        Features {
            n_entities: n,
            ..Features::default()
        }
    }
}
