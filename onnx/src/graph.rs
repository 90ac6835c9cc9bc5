//! The DSRNet forward pass of `docs/NETWORK.md` as an ONNX graph, batch dimension dynamic.
//!
//! Shapes (`B` batch, `E` = [`MAX_ENTITIES`], `T = E + 1` tokens, `d` width, `H` heads,
//! `d_h = d / H`, `P` pools: 1 for shared attention, 2 per-kind):
//!
//! ```text
//! present   = mask > 0.5                                        (B, E)    bool
//! x         = where(present, entities, 0)                       (B, E, 10) absent rows zeroed
//! e_0       = relu(own W_ownᵀ + b_own)                           (B, d)
//! e_j       = where(kind_j > 0.5, relu(x_j W_obsᵀ + b_obs),
//!                                  relu(x_j W_uavᵀ + b_uav))     (B, E, d)
//! tokens    = [e_0, e_1 .. e_E]                                 (B, T, d)
//! q_h       = (e_0 W_qᵀ + b_q) split into heads                 (B, H, 1, d_h)
//! r_h       = q_h W_{k,h}                                       (B, H, 1, d)   reassociated key
//! s_h       = r_h tokensᵀ / sqrt(d_h)                           (B, H, 1, T)   once, every pool
//! α_{k,h}   = softmax(where(in_k, s_h, −∞))                     (B, H, 1, T)   per pool k (below)
//! o_{k,h}   = (α_{k,h} tokens) W_{v,h}ᵀ + b_{v,h}               (B, H, 1, d_h) reassociated value
//! o         = [concat_h(o_{k,h}) for k in pools]                (B, P·d)  UAV pool first
//! c         = o W_oᵀ + b_o                                      (B, d)    attn.o.w is [d, P·d]
//! Q         = MLP([e_0 ; c]) → head                             (B, A)
//! ```
//!
//! The pools: shared attention has one, per-kind two, UAVs then obstacles (the order of `o`).
//! `in_k` marks the tokens of pool `k` (`T` wide, the own token first): shared, the own token
//! and every present row; per-kind UAV, the own token and the present rows with
//! `kind ≤ 0.5`; per-kind obstacle, the own token and the present rows with `kind > 0.5`.
//! The own token is in every pool, so no softmax sees only −∞ (an empty pool would be NaN).
//! Both per-kind pools use the same `r_h`, `W_v` and `b_v`, as `docs/NETWORK.md` defines.
//!
//! The same reassociation as the runtime (`W_{k,h}ᵀ q_h` instead of a key per token), so the
//! graph computes what `Model::q_values` computes, in a different summation order. A
//! shared-attention model's graph is node for node and byte for byte the one written before
//! per-kind export existed.

use dsrnet_runtime::{Architecture, Attention, EntityKind, Model, D_ENT, D_OWN, MAX_ENTITIES};

use crate::proto::{float_tensor, float_value_info, int64_tensor, node, Attr, Dim, Msg};
use crate::{ExportError, INPUT_ENTITIES, INPUT_KIND, INPUT_MASK, INPUT_OWN, OUTPUT_Q};

/// Name of the dynamic batch dimension.
const BATCH: &str = "batch";

/// Nodes and initializers of a graph under construction.
#[derive(Default)]
struct Builder {
    nodes: Vec<Msg>,
    initializers: Vec<Msg>,
}

impl Builder {
    fn op(&mut self, op: &str, inputs: &[&str], output: &str, attrs: &[Attr<'_>]) {
        self.nodes.push(node(op, inputs, &[output], attrs));
    }

    fn floats(&mut self, name: &str, dims: &[i64], values: &[f32]) {
        self.initializers.push(float_tensor(name, dims, values));
    }

    fn ints(&mut self, name: &str, dims: &[i64], values: &[i64]) {
        self.initializers.push(int64_tensor(name, dims, values));
    }
}

/// Row-major `[rows, cols]` → `[cols, rows]`.
fn transpose(w: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut out = vec![0.0; w.len()];
    for r in 0..rows {
        for c in 0..cols {
            out[c * rows + r] = w[r * cols + c];
        }
    }
    out
}

/// The model's tensor `name`, which a validated model always has.
fn weight<'m>(model: &'m Model<'_>, name: &'static str) -> Result<&'m [f32], ExportError> {
    model
        .tensor(name)
        .ok_or(ExportError::MissingTensor { name })
}

/// `(B, in) → (B, out)`: `relu?(x Wᵀ + b)` with the file's `W[out][in]` used as is.
fn dense(
    g: &mut Builder,
    model: &Model<'_>,
    prefix: &'static str,
    w_name: &'static str,
    b_name: &'static str,
    x: &str,
    relu: bool,
) -> Result<String, ExportError> {
    let t = model
        .architecture()
        .expected_tensors()
        .into_iter()
        .find(|t| t.name == w_name)
        .ok_or(ExportError::MissingTensor { name: w_name })?;
    let dims: Vec<i64> = t.shape.iter().map(|&s| i64::from(s)).collect();
    g.floats(w_name, &dims, weight(model, w_name)?);
    g.floats(b_name, &dims[..1], weight(model, b_name)?);
    let pre = format!("{prefix}.pre");
    g.op(
        "Gemm",
        &[x, w_name, b_name],
        &pre,
        &[Attr::Int("transB", 1)],
    );
    if relu {
        let out = format!("{prefix}.relu");
        g.op("Relu", &[&pre], &out, &[]);
        Ok(out)
    } else {
        Ok(pre)
    }
}

/// Entity embedding of one kind: `relu(x Wᵀ + b)`, `(B, E, 10) → (B, E, d)`.
fn embed_entities(
    g: &mut Builder,
    model: &Model<'_>,
    kind: EntityKind,
    x: &str,
    d: usize,
) -> Result<String, ExportError> {
    let (kind, w_name, b_name) = match kind {
        EntityKind::Uav => ("uav", "ent.uav.w", "ent.uav.b"),
        EntityKind::Obstacle => ("obstacle", "ent.obstacle.w", "ent.obstacle.b"),
    };
    let wt = format!("{w_name}.T");
    g.floats(
        &wt,
        &[D_ENT as i64, d as i64],
        &transpose(weight(model, w_name)?, d, D_ENT),
    );
    g.floats(b_name, &[d as i64], weight(model, b_name)?);
    let (mm, pre, out) = (
        format!("ent.{kind}.mm"),
        format!("ent.{kind}.pre"),
        format!("ent.{kind}"),
    );
    g.op("MatMul", &[x, &wt], &mm, &[]);
    g.op("Add", &[&mm, b_name], &pre, &[]);
    g.op("Relu", &[&pre], &out, &[]);
    Ok(out)
}

/// One softmax of the attention: the prefix of its value names and its token mask.
struct Pool {
    /// `attn` for the shared pool (the names of the exporter before per-kind attention),
    /// `attn.uav` and `attn.obstacle` for the per-kind pools.
    prefix: &'static str,
    /// `(B, 1, 1, T)` bool: the tokens this pool attends over ([`token_members`]).
    members: String,
}

/// A pool's token mask from its `(B, E)` float row mask: the own token prepended as present
/// (padded with 1: it is in every pool, so no pool is empty), `> 0.5`, then shaped to
/// broadcast over heads and the query, `(B, 1, 1, T)`. `suffix` tells the pools' values
/// apart; the shared pool's is empty.
fn token_members(g: &mut Builder, mask: &str, suffix: &str) -> String {
    let (padded, present, members) = (
        format!("token_mask{suffix}"),
        format!("token_present{suffix}"),
        format!("token_present{suffix}.4d"),
    );
    g.op("Pad", &[mask, "pad_own_token", "one"], &padded, &[]);
    g.op("Greater", &[&padded, "half"], &present, &[]);
    g.op("Unsqueeze", &[&present, "axes_1_2"], &members, &[]);
    members
}

/// The `GraphProto` of `model`.
pub(crate) fn graph(model: &Model<'_>) -> Result<Msg, ExportError> {
    let arch: &Architecture = model.architecture();
    let d = usize::from(arch.d_model);
    let n_heads = usize::from(arch.n_heads);
    let d_head = d / n_heads;
    let (di, hi, dhi) = (d as i64, n_heads as i64, d_head as i64);
    let mut g = Builder::default();

    // Constants.
    g.floats("half", &[], &[0.5]);
    g.floats("zero", &[], &[0.0]);
    g.floats("one", &[], &[1.0]);
    g.floats("neg_inf", &[], &[f32::NEG_INFINITY]);
    g.floats("inv_sqrt_d_head", &[], &[1.0 / (d_head as f32).sqrt()]);
    g.ints("axes_1", &[1], &[1]);
    g.ints("axes_2", &[1], &[2]);
    g.ints("axes_1_2", &[2], &[1, 2]);
    // Pad the mask with one leading column: the own token, always present.
    g.ints("pad_own_token", &[4], &[0, 1, 0, 0]);
    g.ints("shape_heads_q", &[4], &[0, hi, 1, dhi]);
    g.ints("shape_concat_heads", &[2], &[0, di]);

    // 1. Which entity rows are present; absent rows are zeroed so that whatever they hold
    //    (NaN included) cannot reach the output through a zero attention weight.
    g.op("Greater", &[INPUT_MASK, "half"], "present", &[]);
    g.op("Unsqueeze", &["present", "axes_2"], "present.3d", &[]);
    g.op(
        "Where",
        &["present.3d", INPUT_ENTITIES, "zero"],
        "entities.clean",
        &[],
    );

    // 2. Tokens: the own embedding, then every entity row through its kind's embedding
    //    (both computed, one selected: a select, not an interpolation, keeps the bits).
    let e0 = dense(&mut g, model, "own", "own.w", "own.b", INPUT_OWN, true)?;
    let uav = embed_entities(&mut g, model, EntityKind::Uav, "entities.clean", d)?;
    let obstacle = embed_entities(&mut g, model, EntityKind::Obstacle, "entities.clean", d)?;
    g.op("Greater", &[INPUT_KIND, "half"], "is_obstacle", &[]);
    g.op(
        "Unsqueeze",
        &["is_obstacle", "axes_2"],
        "is_obstacle.3d",
        &[],
    );
    g.op(
        "Where",
        &["is_obstacle.3d", &obstacle, &uav],
        "ent.tokens",
        &[],
    );
    g.op("Unsqueeze", &[&e0, "axes_1"], "own.token", &[]);
    g.op(
        "Concat",
        &["own.token", "ent.tokens"],
        "tokens",
        &[Attr::Int("axis", 1)],
    );

    // 3. Single-query attention, reassociated: r_h = W_{k,h}ᵀ q_h, s_hj = t_j · r_h / √d_h.
    let q = dense(&mut g, model, "attn.q", "attn.q.w", "attn.q.b", &e0, false)?;
    g.op("Reshape", &[&q, "shape_heads_q"], "attn.q.heads", &[]);
    // W_k rows h·d_h .. (h+1)·d_h are W_{k,h}: the file's (d, d) read as (H, d_h, d).
    g.floats("attn.k.w", &[hi, dhi, di], weight(model, "attn.k.w")?);
    g.op("MatMul", &["attn.q.heads", "attn.k.w"], "attn.r", &[]);
    g.op(
        "Transpose",
        &["tokens"],
        "tokens.T",
        &[Attr::Ints("perm", &[0, 2, 1])],
    );
    g.op("Unsqueeze", &["tokens.T", "axes_1"], "tokens.T.4d", &[]);
    g.op("MatMul", &["attn.r", "tokens.T.4d"], "attn.dot", &[]);
    g.op("Mul", &["attn.dot", "inv_sqrt_d_head"], "attn.scores", &[]);

    // 4. The pools, each a mask over the same scores: shared, every present token; per-kind,
    //    the UAV pool then the obstacle pool (the order of `o`), a row's mask zeroed in the
    //    pool of the kind it is not. The row masks stay float so that the own token is
    //    padded in as for the shared pool.
    let pools = match arch.attention() {
        Attention::Shared => vec![Pool {
            prefix: "attn",
            members: token_members(&mut g, INPUT_MASK, ""),
        }],
        Attention::PerKind => {
            g.op(
                "Where",
                &["is_obstacle", "zero", INPUT_MASK],
                "mask.uav",
                &[],
            );
            let uav = token_members(&mut g, "mask.uav", ".uav");
            g.op(
                "Where",
                &["is_obstacle", INPUT_MASK, "zero"],
                "mask.obstacle",
                &[],
            );
            let obstacle = token_members(&mut g, "mask.obstacle", ".obstacle");
            vec![
                Pool {
                    prefix: "attn.uav",
                    members: uav,
                },
                Pool {
                    prefix: "attn.obstacle",
                    members: obstacle,
                },
            ]
        }
    };
    // α_{k,h}: −∞ outside the pool (a zero weight after the softmax), then the softmax.
    for pool in &pools {
        let masked = format!("{}.scores.masked", pool.prefix);
        g.op(
            "Where",
            &[&pool.members, "attn.scores", "neg_inf"],
            &masked,
            &[],
        );
        g.op(
            "Softmax",
            &[&masked],
            &format!("{}.weights", pool.prefix),
            &[Attr::Int("axis", -1)],
        );
    }
    // p_{k,h} = Σ_j α_{k,hj} t_j, then o_{k,h} = W_{v,h} p_{k,h} + b_{v,h}: one W_v, b_v for
    // every pool.
    g.op("Unsqueeze", &["tokens", "axes_1"], "tokens.4d", &[]);
    let v_w = weight(model, "attn.v.w")?;
    let v_heads_t: Vec<f32> = (0..n_heads)
        .flat_map(|h| transpose(&v_w[h * d_head * d..(h + 1) * d_head * d], d_head, d))
        .collect();
    g.floats("attn.v.w.heads_T", &[hi, di, dhi], &v_heads_t);
    g.floats("attn.v.b", &[hi, 1, dhi], weight(model, "attn.v.b")?);
    let mut pool_heads = Vec::with_capacity(pools.len());
    for pool in &pools {
        let p = pool.prefix;
        let (pooled, values_mm, values) = (
            format!("{p}.pooled"),
            format!("{p}.values.mm"),
            format!("{p}.values"),
        );
        g.op(
            "MatMul",
            &[&format!("{p}.weights"), "tokens.4d"],
            &pooled,
            &[],
        );
        g.op("MatMul", &[&pooled, "attn.v.w.heads_T"], &values_mm, &[]);
        g.op("Add", &[&values_mm, "attn.v.b"], &values, &[]);
        // (B, H, 1, d_h) → (B, d): the heads side by side, head 0 first. A single pool is
        // already the Gemm's input.
        let heads = if pools.len() == 1 {
            "attn.concat".to_string()
        } else {
            format!("{p}.heads")
        };
        g.op("Reshape", &[&values, "shape_concat_heads"], &heads, &[]);
        pool_heads.push(heads);
    }
    if pool_heads.len() > 1 {
        // o = [o_uav ; o_obs], (B, 2d): the column order of attn.o.w [d, 2d].
        let inputs: Vec<&str> = pool_heads.iter().map(String::as_str).collect();
        g.op("Concat", &inputs, "attn.concat", &[Attr::Int("axis", 1)]);
    }
    let c = dense(
        &mut g,
        model,
        "attn.o",
        "attn.o.w",
        "attn.o.b",
        "attn.concat",
        false,
    )?;

    // 5. z = [e_0 ; c], the MLP, the head.
    g.op("Concat", &[&e0, &c], "z", &[Attr::Int("axis", 1)]);
    const MLP: [(&str, &str, &str); 4] = [
        ("mlp.0", "mlp.0.w", "mlp.0.b"),
        ("mlp.1", "mlp.1.w", "mlp.1.b"),
        ("mlp.2", "mlp.2.w", "mlp.2.b"),
        ("mlp.3", "mlp.3.w", "mlp.3.b"),
    ];
    let mut x = "z".to_string();
    for &(prefix, w, b) in MLP.iter().take(arch.mlp_hidden.len()) {
        x = dense(&mut g, model, prefix, w, b, &x, true)?;
    }
    let q_pre = dense(&mut g, model, "head", "head.w", "head.b", &x, false)?;
    g.op("Identity", &[&q_pre], OUTPUT_Q, &[]);

    let batch = Dim::Named(BATCH);
    let e = Dim::Fixed(MAX_ENTITIES as i64);
    let inputs = [
        float_value_info(
            INPUT_OWN,
            &[batch, Dim::Fixed(D_OWN as i64)],
            "own features (dsrnet_runtime::featurize, 13 per UAV)",
        ),
        float_value_info(
            INPUT_ENTITIES,
            &[batch, e, Dim::Fixed(D_ENT as i64)],
            "entity feature rows (10 each); absent rows are ignored",
        ),
        float_value_info(
            INPUT_KIND,
            &[batch, e],
            "entity kind per row: 0 = UAV, 1 = obstacle",
        ),
        float_value_info(
            INPUT_MASK,
            &[batch, e],
            "1 where the row holds a sensed entity, 0 where absent",
        ),
    ];
    let output = float_value_info(
        OUTPUT_Q,
        &[batch, Dim::Fixed(i64::from(arch.n_actions))],
        // Names the set-1 constant the output was once sized by: kept so set-1 exports keep
        // their bytes (the width is now the model's action count, `ActionSet::actions` order).
        "Q-value per action, indexed like dsrnet_runtime::ALL_ACTIONS",
    );

    let mut m = Msg::default();
    for n in &g.nodes {
        m = m.msg(1, n); // GraphProto.node
    }
    m = m.string(2, "dsrnet"); // name
    for t in &g.initializers {
        m = m.msg(5, t); // initializer
    }
    let doc = match arch.attention() {
        Attention::Shared => "DSRNet agent network (docs/NETWORK.md)",
        Attention::PerKind => "DSRNet agent network, per-kind attention (docs/NETWORK.md)",
    };
    m = m.string(10, doc); // doc_string
    for i in &inputs {
        m = m.msg(11, i); // input
    }
    Ok(m.msg(12, &output)) // output
}
