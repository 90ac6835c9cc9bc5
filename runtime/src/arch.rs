//! Network architecture: sizes, capacities, the tensor table it implies, and presets.
//!
//! The runtime works on fixed-capacity buffers, so every size has a ceiling (`MAX_*`); a
//! model file whose architecture exceeds one is rejected at load, never at decide time.

use serde::{Deserialize, Serialize};

use crate::action::ActionSet;
use crate::featurize::{D_ENT, D_OWN, MAX_ENTITIES};
use crate::format::LoadError;

/// Largest supported model width `d`.
pub const MAX_D_MODEL: usize = 128;
/// Largest supported number of attention heads.
pub const MAX_HEADS: usize = 8;
/// Largest supported MLP hidden layer width.
pub const MAX_HIDDEN: usize = 256;
/// Largest supported number of MLP hidden layers.
pub const MAX_MLP_LAYERS: usize = 4;
/// Largest number of tokens attended over: the own token plus every entity.
pub const MAX_TOKENS: usize = MAX_ENTITIES + 1;
/// Largest tensor rank in a model file.
pub const MAX_RANK: usize = 2;
/// Number of tensors that do not depend on the MLP depth (embeddings and attention).
pub(crate) const N_FIXED_TENSORS: usize = 13;
/// Largest number of tensors in a model file.
pub const MAX_TENSORS: usize = N_FIXED_TENSORS + 2 * MAX_MLP_LAYERS + 2;
/// Longest tensor name in a model file, bytes (the longest the format uses, `ent.obstacle.w`,
/// is 14; every `ModelSpec` copy made while loading carries `MAX_TENSORS` names this long).
pub const MAX_TENSOR_NAME_LEN: usize = 16;

/// A tensor shape, outermost dimension first (`[rows, cols]` for a weight matrix).
pub type Shape = heapless::Vec<u32, MAX_RANK>;

/// Names of the tensors that every model has, in file order (see `docs/NETWORK.md`).
const FIXED_TENSOR_NAMES: [&str; N_FIXED_TENSORS] = [
    "own.w",
    "own.b",
    "ent.uav.w",
    "ent.uav.b",
    "ent.obstacle.w",
    "ent.obstacle.b",
    "attn.q.w",
    "attn.q.b",
    "attn.k.w",
    "attn.v.w",
    "attn.v.b",
    "attn.o.w",
    "attn.o.b",
];
const MLP_W_NAMES: [&str; MAX_MLP_LAYERS] = ["mlp.0.w", "mlp.1.w", "mlp.2.w", "mlp.3.w"];
const MLP_B_NAMES: [&str; MAX_MLP_LAYERS] = ["mlp.0.b", "mlp.1.b", "mlp.2.b", "mlp.3.b"];

/// Position of each fixed tensor in [`Architecture::expected_tensors`].
pub(crate) mod id {
    pub const OWN_W: usize = 0;
    pub const OWN_B: usize = 1;
    /// `ent.uav.w`; the obstacle kind follows at `+ 2`.
    pub const ENT_W: usize = 2;
    /// `ent.uav.b`; the obstacle kind follows at `+ 2`.
    pub const ENT_B: usize = 3;
    pub const Q_W: usize = 6;
    pub const Q_B: usize = 7;
    pub const K_W: usize = 8;
    pub const V_W: usize = 9;
    pub const V_B: usize = 10;
    pub const O_W: usize = 11;
    pub const O_B: usize = 12;
    /// `mlp.{i}.w` is at `MLP + 2 i`, `mlp.{i}.b` at `MLP + 2 i + 1`; the head follows the MLP.
    pub const MLP: usize = 13;
}

/// How the attention pools the tokens (`docs/NETWORK.md`).
///
/// In a TOML config it is written `"shared"` or `"per-kind"`. In a `.dsr` file the choice is
/// the format version: version 1 has no such field and is always [`Attention::Shared`];
/// version 2 records it ([`Attention::code`]) after the rest of the spec.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Attention {
    /// One softmax over all tokens, `e_0` and every entity (format version 1).
    #[default]
    Shared,
    /// One softmax per entity kind, over `e_0` and that kind's entities, so a crowd of one
    /// kind cannot drown the other; the two pooled outputs are concatenated, UAVs first, and
    /// `attn.o.w` is `[d, 2d]` (format version 2).
    PerKind,
}

impl Attention {
    /// Number of token pools: 1 for [`Attention::Shared`], 2 for [`Attention::PerKind`].
    pub const fn n_pools(self) -> usize {
        match self {
            Attention::Shared => 1,
            Attention::PerKind => 2,
        }
    }

    /// The value a version-2 spec records: 0 for shared, 1 for per-kind.
    pub const fn code(self) -> u16 {
        match self {
            Attention::Shared => 0,
            Attention::PerKind => 1,
        }
    }

    /// The attention a version-2 spec's `code` names, if any.
    pub const fn from_code(code: u16) -> Option<Self> {
        match code {
            0 => Some(Attention::Shared),
            1 => Some(Attention::PerKind),
            _ => None,
        }
    }

    /// The `.dsr` format version the writer uses: 1 for shared (so those files stay
    /// byte-identical to the files written before per-kind attention existed), 2 otherwise.
    pub const fn format_version(self) -> u16 {
        match self {
            Attention::Shared => 1,
            Attention::PerKind => 2,
        }
    }

    /// The config spelling: `"shared"` or `"per-kind"`.
    pub const fn name(self) -> &'static str {
        match self {
            Attention::Shared => "shared",
            Attention::PerKind => "per-kind",
        }
    }
}

impl core::fmt::Display for Attention {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Sizes of a DSRNet agent network, as recorded in the model file.
///
/// Its serde form is the version-1 spec's architecture, which has no attention field (the
/// attention is skipped and reads back as [`Attention::Shared`]); the format layer writes and
/// reads it itself, as version 2 (`docs/FORMAT.md`). Read it with
/// [`Architecture::attention`], set it with [`Architecture::with_attention`].
///
/// The action set is carried the same way: not in the serde form (the spec records it as
/// `action_set_version`, outside the architecture), read with [`Architecture::action_set`],
/// set with [`Architecture::with_action_set`], which also sets `n_actions`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Architecture {
    /// Token width `d`.
    pub d_model: u16,
    /// Attention heads `H`; must divide `d_model`.
    pub n_heads: u16,
    /// MLP hidden layer widths `h_0 .. h_{L-1}` (1 to [`MAX_MLP_LAYERS`] layers).
    pub mlp_hidden: heapless::Vec<u16, MAX_MLP_LAYERS>,
    /// Own feature size; must equal [`D_OWN`].
    pub d_own: u16,
    /// Entity feature size; must equal [`D_ENT`].
    pub d_ent: u16,
    /// Number of Q-values; must equal the action set's [`ActionSet::len`] (9 or 17).
    pub n_actions: u16,
    /// [`Attention::code`] of the attention. A code rather than the enum, and private so it
    /// only ever holds a valid one: an enum field gives `ModelSpec` a niche, and decoding a
    /// spec then took 1.6 KiB more stack on the Cortex-M7, past its 16 KiB RAM budget.
    #[serde(skip)]
    attention_code: u8,
    /// [`ActionSet::version`] of the action set minus one: 0 for set 1, so the value serde's
    /// skip leaves and every architecture made before set 2 existed agree. A code and
    /// private for the reason `attention_code` is.
    #[serde(skip)]
    action_set_code: u8,
}

/// One tensor an architecture requires: its name and shape.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExpectedTensor {
    /// Name as in `docs/NETWORK.md` (`"attn.q.w"`).
    pub name: &'static str,
    /// Shape, `[rows, cols]` for weights, `[len]` for biases.
    pub shape: Shape,
}

impl ExpectedTensor {
    /// Number of f32 elements.
    pub fn len(&self) -> usize {
        self.shape.iter().map(|&s| s as usize).product()
    }

    /// True when the tensor has no elements (never for a valid architecture).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn shape(dims: &[u32]) -> Shape {
    // Every caller passes rank 1 or 2, within `MAX_RANK`.
    Shape::from_slice(dims).unwrap_or_default()
}

impl Architecture {
    /// An architecture with the runtime's feature sizes and [`ActionSet::V1`]'s actions
    /// (use [`Architecture::with_action_set`] for another set).
    ///
    /// Returns `Err` when more than [`MAX_MLP_LAYERS`] hidden layers are given or a size is
    /// outside the runtime's capacities (see [`Architecture::validate`]).
    pub fn new(d_model: u16, n_heads: u16, mlp_hidden: &[u16]) -> Result<Self, LoadError> {
        let mlp_hidden =
            heapless::Vec::from_slice(mlp_hidden).map_err(|_| LoadError::DimensionOutOfRange {
                field: "mlp layers",
                min: 1,
                max: MAX_MLP_LAYERS as u32,
                found: mlp_hidden.len() as u32,
            })?;
        let arch = Architecture {
            d_model,
            n_heads,
            mlp_hidden,
            d_own: D_OWN as u16,
            d_ent: D_ENT as u16,
            n_actions: ActionSet::V1.len() as u16,
            attention_code: 0,
            action_set_code: 0,
        };
        arch.validate()?;
        Ok(arch)
    }

    /// The reference teacher: d 64, 4 heads, MLP 128, 128 (53,065 parameters).
    pub fn teacher() -> Self {
        Self::preset(64, 4, [128, 128])
    }

    /// The reference student: d 16, 2 heads, MLP 32, 32 (4,057 parameters).
    pub fn student() -> Self {
        Self::preset(16, 2, [32, 32])
    }

    fn preset(d_model: u16, n_heads: u16, mlp: [u16; 2]) -> Self {
        Architecture {
            d_model,
            n_heads,
            mlp_hidden: heapless::Vec::from_slice(&mlp).unwrap_or_default(),
            d_own: D_OWN as u16,
            d_ent: D_ENT as u16,
            n_actions: ActionSet::V1.len() as u16,
            attention_code: 0,
            action_set_code: 0,
        }
    }

    /// The same sizes with `attention` pooling (`Architecture::student().with_attention(..)`).
    pub fn with_attention(mut self, attention: Attention) -> Self {
        self.set_attention(attention);
        self
    }

    /// Sets how the attention pools the tokens.
    pub fn set_attention(&mut self, attention: Attention) {
        // Codes are 0 and 1.
        self.attention_code = attention.code() as u8;
    }

    /// How the attention pools the tokens.
    pub fn attention(&self) -> Attention {
        // Only `set_attention` writes the code, always a valid one.
        Attention::from_code(u16::from(self.attention_code)).unwrap_or_default()
    }

    /// The same sizes choosing from `set`'s actions: `n_actions` becomes `set.len()`
    /// (`Architecture::student().with_action_set(ActionSet::V2)`).
    pub fn with_action_set(mut self, set: ActionSet) -> Self {
        self.set_action_set(set);
        self
    }

    /// Sets the action set and `n_actions` to match it.
    pub fn set_action_set(&mut self, set: ActionSet) {
        self.set_action_set_code(set);
        // 9 or 17.
        self.n_actions = set.len() as u16;
    }

    /// Records `set` without touching `n_actions`: the loader's, which then checks the
    /// file's `n_actions` against it ([`Architecture::validate`]).
    pub(crate) fn set_action_set_code(&mut self, set: ActionSet) {
        // Versions are 1 and 2.
        self.action_set_code = (set.version() - 1) as u8;
    }

    /// The discrete actions the network's Q-values stand for.
    pub fn action_set(&self) -> ActionSet {
        // Only `set_action_set_code` writes the code, always a valid one.
        ActionSet::from_version(u16::from(self.action_set_code) + 1).unwrap_or_default()
    }

    /// Checks the architecture against the runtime: feature sizes, the action count of its
    /// action set, capacities, and that the heads divide the width.
    pub fn validate(&self) -> Result<(), LoadError> {
        let fixed = [("d_own", D_OWN, self.d_own), ("d_ent", D_ENT, self.d_ent)];
        for (field, expected, found) in fixed {
            if usize::from(found) != expected {
                return Err(LoadError::ArchitectureMismatch {
                    field,
                    expected: expected as u32,
                    found: u32::from(found),
                });
            }
        }
        let set = self.action_set();
        if usize::from(self.n_actions) != set.len() {
            return Err(LoadError::ActionCountMismatch {
                action_set_version: set.version(),
                // 9 or 17.
                expected: set.len() as u16,
                found: self.n_actions,
            });
        }
        let in_range = |field: &'static str, max: usize, found: usize| {
            if (1..=max).contains(&found) {
                Ok(())
            } else {
                Err(LoadError::DimensionOutOfRange {
                    field,
                    min: 1,
                    max: max as u32,
                    found: found as u32,
                })
            }
        };
        in_range("d_model", MAX_D_MODEL, self.d_model.into())?;
        in_range("n_heads", MAX_HEADS, self.n_heads.into())?;
        in_range("mlp layers", MAX_MLP_LAYERS, self.mlp_hidden.len())?;
        for &h in &self.mlp_hidden {
            in_range("mlp hidden width", MAX_HIDDEN, h.into())?;
        }
        if self.d_model % self.n_heads != 0 {
            return Err(LoadError::HeadsDoNotDivide {
                d_model: self.d_model.into(),
                n_heads: self.n_heads.into(),
            });
        }
        Ok(())
    }

    /// Every tensor this architecture requires, in file order: the fixed ones of
    /// `docs/NETWORK.md`, then `mlp.{i}.w`, `mlp.{i}.b` per layer, then `head.w`, `head.b`.
    pub fn expected_tensors(&self) -> heapless::Vec<ExpectedTensor, MAX_TENSORS> {
        let d = u32::from(self.d_model);
        let (d_own, d_ent) = (u32::from(self.d_own), u32::from(self.d_ent));
        let fixed_shapes: [&[u32]; N_FIXED_TENSORS] = [
            &[d, d_own],
            &[d],
            &[d, d_ent],
            &[d],
            &[d, d_ent],
            &[d],
            &[d, d],
            &[d],
            &[d, d],
            &[d, d],
            &[d],
            // attn.o.w reads the concatenation of every pool's heads.
            &[d, self.attention().n_pools() as u32 * d],
            &[d],
        ];
        let mut out = heapless::Vec::new();
        // Capacity is MAX_TENSORS and `mlp_hidden` holds at most MAX_MLP_LAYERS, so no push fails.
        for (name, dims) in FIXED_TENSOR_NAMES.iter().zip(fixed_shapes) {
            let _ = out.push(ExpectedTensor {
                name,
                shape: shape(dims),
            });
        }
        let mut fan_in = 2 * d;
        for (i, &h) in self.mlp_hidden.iter().enumerate() {
            let h = u32::from(h);
            let _ = out.push(ExpectedTensor {
                name: MLP_W_NAMES[i],
                shape: shape(&[h, fan_in]),
            });
            let _ = out.push(ExpectedTensor {
                name: MLP_B_NAMES[i],
                shape: shape(&[h]),
            });
            fan_in = h;
        }
        let a = u32::from(self.n_actions);
        let _ = out.push(ExpectedTensor {
            name: "head.w",
            shape: shape(&[a, fan_in]),
        });
        let _ = out.push(ExpectedTensor {
            name: "head.b",
            shape: shape(&[a]),
        });
        out
    }

    /// Total number of parameters (f32 weights and biases).
    pub fn param_count(&self) -> usize {
        self.expected_tensors()
            .iter()
            .map(ExpectedTensor::len)
            .sum()
    }

    /// Floating-point operations (multiply and add counted separately) of one forward pass
    /// with `n_entities` entities, reassociated attention; softmax exponentials count as one.
    pub fn flops_per_forward(&self, n_entities: usize) -> u64 {
        let d = u64::from(self.d_model);
        let heads = u64::from(self.n_heads);
        let pools = self.attention().n_pools() as u64;
        let n_tok = n_entities.min(MAX_ENTITIES) as u64 + 1;
        // Tokens scored and pooled: every pool holds e_0, so per-kind scores it twice.
        let n_scored = n_tok + pools - 1;
        let affine = |rows: u64, cols: u64| 2 * rows * cols;
        let mut flops = affine(d, u64::from(self.d_own))
            + (n_tok - 1) * affine(d, u64::from(self.d_ent))
            + affine(d, d) // q
            + affine(d, d) // r_h = W_k,hᵀ q_h over all heads
            + heads * affine(n_scored, d) // scores
            + heads * 3 * n_scored // softmax: max, exp, normalise
            + heads * affine(n_scored, d) // pooling
            + pools * affine(d, d) // value projection over all heads and pools
            + affine(d, pools * d); // output projection
        let mut fan_in = 2 * d;
        for &h in &self.mlp_hidden {
            flops += affine(u64::from(h), fan_in);
            fan_in = u64::from(h);
        }
        flops + affine(u64::from(self.n_actions), fan_in)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_parameter_counts() {
        assert_eq!(Architecture::teacher().param_count(), 53_065);
        assert_eq!(Architecture::student().param_count(), 4_057);
        assert_eq!(Architecture::teacher().validate(), Ok(()));
        assert_eq!(Architecture::student().validate(), Ok(()));
    }

    #[test]
    fn per_kind_doubles_only_the_output_projection() {
        let student = Architecture::student().with_attention(Attention::PerKind);
        let teacher = Architecture::teacher().with_attention(Attention::PerKind);
        // + d² each: attn.o.w is [d, 2d].
        assert_eq!(student.param_count(), 4_057 + 16 * 16);
        assert_eq!(teacher.param_count(), 53_065 + 64 * 64);
        assert_eq!(student.param_count(), 4_313);
        assert_eq!(teacher.param_count(), 57_161);
        let t = student.expected_tensors();
        assert_eq!(t.len(), 19);
        assert_eq!(t[id::O_W].name, "attn.o.w");
        assert_eq!(t[id::O_W].shape.as_slice(), &[16, 32]);
        assert_eq!(student.validate(), Ok(()));
        for a in [Attention::Shared, Attention::PerKind] {
            assert_eq!(Attention::from_code(a.code()), Some(a));
        }
        assert_eq!(Attention::from_code(2), None);
        assert!(student.flops_per_forward(8) > Architecture::student().flops_per_forward(8));
    }

    #[test]
    fn the_action_set_sizes_the_head_and_is_checked() {
        let s2 = Architecture::student().with_action_set(ActionSet::V2);
        assert_eq!((s2.action_set(), s2.n_actions), (ActionSet::V2, 17));
        let t = s2.expected_tensors();
        assert_eq!(t[id::MLP + 4].shape.as_slice(), &[17, 32]);
        assert_eq!(t[id::MLP + 5].shape.as_slice(), &[17]);
        assert_eq!(s2.validate(), Ok(()));
        // The serde form (the spec's) has no set: it reads back as set 1, 17 actions and all,
        // and the count no longer matches.
        let mut s = s2.clone();
        s.set_action_set_code(ActionSet::V1);
        assert_eq!(
            s.validate(),
            Err(LoadError::ActionCountMismatch {
                action_set_version: 1,
                expected: 9,
                found: 17
            })
        );
        let mut s = Architecture::student();
        s.set_action_set_code(ActionSet::V2);
        assert_eq!(
            s.validate(),
            Err(LoadError::ActionCountMismatch {
                action_set_version: 2,
                expected: 17,
                found: 9
            })
        );
        assert_eq!(Architecture::student().action_set(), ActionSet::V1);
        assert_eq!(Architecture::teacher().action_set(), ActionSet::V1);
    }

    #[test]
    fn tensor_table_matches_network_doc() {
        let t = Architecture::student().expected_tensors();
        assert_eq!(t.len(), 19);
        assert_eq!(t[id::OWN_W].name, "own.w");
        assert_eq!(t[id::OWN_W].shape.as_slice(), &[16, 13]);
        assert_eq!(t[id::ENT_W + 2].name, "ent.obstacle.w");
        assert_eq!(t[id::K_W].name, "attn.k.w");
        assert_eq!(t[id::O_B].name, "attn.o.b");
        assert_eq!(t[id::MLP].shape.as_slice(), &[32, 32]);
        assert_eq!(t[id::MLP + 2].shape.as_slice(), &[32, 32]);
        assert_eq!(t[id::MLP + 4].name, "head.w");
        assert_eq!(t[id::MLP + 4].shape.as_slice(), &[9, 32]);
    }

    #[test]
    fn capacities_are_enforced() {
        assert!(matches!(
            Architecture::new(129, 1, &[8]),
            Err(LoadError::DimensionOutOfRange {
                field: "d_model",
                ..
            })
        ));
        assert!(matches!(
            Architecture::new(12, 5, &[8]),
            Err(LoadError::HeadsDoNotDivide { .. })
        ));
        assert!(matches!(
            Architecture::new(16, 2, &[]),
            Err(LoadError::DimensionOutOfRange {
                field: "mlp layers",
                ..
            })
        ));
        assert!(matches!(
            Architecture::new(16, 2, &[8, 8, 8, 8, 8]),
            Err(LoadError::DimensionOutOfRange {
                field: "mlp layers",
                ..
            })
        ));
        assert!(matches!(
            Architecture::new(16, 2, &[257]),
            Err(LoadError::DimensionOutOfRange {
                field: "mlp hidden width",
                ..
            })
        ));
        let mut a = Architecture::student();
        a.d_own = 12;
        assert!(matches!(
            a.validate(),
            Err(LoadError::ArchitectureMismatch {
                field: "d_own",
                expected: 13,
                found: 12
            })
        ));
    }
}
