//! The exported file read back with a minimal protobuf reader: the structure ONNX tools rely
//! on (opset, inputs, outputs, every weight once, standard operators only), for both
//! attention options, and the per-kind graph's pools. Numerical parity with the runtime
//! under ONNX Runtime is checked by the Python package's tests (`python/tests/test_onnx.py`).

use dsrnet_onnx::{export_dsr, ExportError, IR_VERSION, OPSET_VERSION};
use dsrnet_runtime::{random_model_bytes, Architecture, Attention, Model};

/// One decoded field: number and either a varint or length-delimited payload.
#[derive(Debug)]
enum Value<'a> {
    Varint(u64),
    Bytes(&'a [u8]),
}

fn varint(b: &[u8], at: &mut usize) -> u64 {
    let (mut v, mut shift) = (0u64, 0);
    loop {
        let byte = b[*at];
        *at += 1;
        v |= u64::from(byte & 0x7f) << shift;
        if byte < 0x80 {
            return v;
        }
        shift += 7;
    }
}

/// Every field of one message, in order (wire types 0 and 2 only, as the writer emits).
fn fields(b: &[u8]) -> Vec<(u32, Value<'_>)> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < b.len() {
        let tag = varint(b, &mut at);
        let (field, wire) = ((tag >> 3) as u32, tag & 7);
        match wire {
            0 => out.push((field, Value::Varint(varint(b, &mut at)))),
            2 => {
                let len = varint(b, &mut at) as usize;
                out.push((field, Value::Bytes(&b[at..at + len])));
                at += len;
            }
            w => panic!("unexpected wire type {w}"),
        }
    }
    out
}

fn bytes_of<'a>(f: &[(u32, Value<'a>)], field: u32) -> Vec<&'a [u8]> {
    f.iter()
        .filter_map(|(n, v)| match v {
            Value::Bytes(b) if *n == field => Some(*b),
            _ => None,
        })
        .collect()
}

fn int_of(f: &[(u32, Value<'_>)], field: u32) -> Vec<u64> {
    f.iter()
        .filter_map(|(n, v)| match v {
            Value::Varint(x) if *n == field => Some(*x),
            _ => None,
        })
        .collect()
}

fn string_of(f: &[(u32, Value<'_>)], field: u32) -> Vec<String> {
    bytes_of(f, field)
        .into_iter()
        .map(|b| String::from_utf8(b.to_vec()).unwrap())
        .collect()
}

/// One decoded `NodeProto`: operator, inputs, outputs.
#[derive(Debug)]
struct Node {
    op: String,
    inputs: Vec<String>,
    outputs: Vec<String>,
}

/// What the structure check read out of a graph, for tests that look further.
struct Graph {
    nodes: Vec<Node>,
    /// Initializer name and dims, in file order.
    initializers: Vec<(String, Vec<u64>)>,
}

impl Graph {
    /// The one node that defines `value`.
    fn producer(&self, value: &str) -> &Node {
        let mut found = self
            .nodes
            .iter()
            .filter(|n| n.outputs.iter().any(|o| o == value));
        let node = found
            .next()
            .unwrap_or_else(|| panic!("nothing defines {value}"));
        assert!(found.next().is_none(), "{value} defined twice");
        node
    }

    fn count(&self, op: &str) -> usize {
        self.nodes.iter().filter(|n| n.op == op).count()
    }

    fn dims(&self, initializer: &str) -> &[u64] {
        let (_, dims) = self
            .initializers
            .iter()
            .find(|(n, _)| n == initializer)
            .unwrap_or_else(|| panic!("no initializer {initializer}"));
        dims
    }
}

/// `metadata_props` of a model file, as (key, value) pairs in order.
fn metadata(onnx: &[u8]) -> Vec<(String, String)> {
    bytes_of(&fields(onnx), 14)
        .into_iter()
        .map(|p| {
            let p = fields(p);
            (string_of(&p, 1).remove(0), string_of(&p, 2).remove(0))
        })
        .collect()
}

/// Checks what every export must satisfy and returns the graph: the IR version and opset,
/// the documented inputs and output, every parameter of `arch` in the initializers exactly
/// once, only standard operators, topological order and single assignment.
fn check_structure(arch: &Architecture, onnx: &[u8]) -> Graph {
    let model = fields(onnx);
    assert_eq!(int_of(&model, 1), vec![IR_VERSION as u64]);
    let opset = fields(bytes_of(&model, 8)[0]);
    assert_eq!(string_of(&opset, 1), vec![String::new()]);
    assert_eq!(int_of(&opset, 2), vec![OPSET_VERSION as u64]);

    let graph = fields(bytes_of(&model, 7)[0]);
    let names = |field| -> Vec<String> {
        bytes_of(&graph, field)
            .into_iter()
            .map(|b| string_of(&fields(b), 1).remove(0))
            .collect()
    };
    assert_eq!(names(11), ["own", "entities", "kind", "mask"]);
    assert_eq!(names(12), ["q_values"]);

    // The initializers hold every parameter once (some transposed or reshaped), plus the
    // small constants (scalars, axes, shapes).
    let mut n_floats = 0;
    let mut initializers = Vec::new();
    for t in bytes_of(&graph, 5) {
        let t = fields(t);
        let raw = bytes_of(&t, 9)[0];
        let dims = int_of(&t, 1);
        let n_elems: u64 = dims.iter().product();
        let elem_bytes = match int_of(&t, 2)[0] {
            1 => 4,
            7 => 8,
            other => panic!("data type {other}"),
        };
        assert_eq!(
            raw.len() as u64,
            n_elems * elem_bytes,
            "{:?}",
            string_of(&t, 8)
        );
        let name = string_of(&t, 8).remove(0);
        if elem_bytes == 4 && !dims.is_empty() {
            n_floats += n_elems as usize;
        }
        initializers.push((name, dims));
    }
    for t in arch.expected_tensors() {
        let present = initializers
            .iter()
            .any(|(n, _)| n == t.name || n.starts_with(&format!("{}.", t.name)));
        assert!(present, "{} missing from {initializers:?}", t.name);
    }
    assert_eq!(n_floats, arch.param_count());

    // Every node is a standard operator whose inputs exist before it (topological order).
    let standard = [
        "Gemm",
        "Relu",
        "MatMul",
        "Add",
        "Mul",
        "Where",
        "Greater",
        "Unsqueeze",
        "Concat",
        "Reshape",
        "Transpose",
        "Pad",
        "Softmax",
        "Identity",
    ];
    let mut known: Vec<String> = names(11);
    known.extend(initializers.iter().map(|(n, _)| n.clone()));
    let mut nodes = Vec::new();
    for n in bytes_of(&graph, 1) {
        let n = fields(n);
        let node = Node {
            op: string_of(&n, 4).remove(0),
            inputs: string_of(&n, 1),
            outputs: string_of(&n, 2),
        };
        assert!(standard.contains(&node.op.as_str()), "{}", node.op);
        for i in &node.inputs {
            assert!(
                known.contains(i),
                "{} reads {i} before it is defined",
                node.op
            );
        }
        // Single static assignment: every value is defined once.
        for o in &node.outputs {
            assert!(!known.contains(o), "{} redefines {o}", node.op);
            known.push(o.clone());
        }
        nodes.push(node);
    }
    assert!(known.iter().any(|k| k == "q_values"));
    Graph {
        nodes,
        initializers,
    }
}

fn per_kind(arch: Architecture) -> Architecture {
    arch.with_attention(Attention::PerKind)
}

#[test]
fn exported_student_has_the_documented_interface_and_every_weight() {
    let arch = Architecture::student();
    let dsr = random_model_bytes(&arch, 3).unwrap();
    let graph = check_structure(&arch, &export_dsr(&dsr).unwrap());
    assert_eq!(graph.count("Softmax"), 1);
    assert_eq!(graph.dims("attn.o.w"), [16, 16]);
}

#[test]
fn exported_per_kind_models_have_the_documented_interface_and_every_weight() {
    for arch in [
        per_kind(Architecture::student()),
        per_kind(Architecture::teacher()),
    ] {
        let dsr = random_model_bytes(&arch, 3).unwrap();
        let graph = check_structure(&arch, &export_dsr(&dsr).unwrap());
        let d = u64::from(arch.d_model);
        assert_eq!(graph.dims("attn.o.w"), [d, 2 * d]);
        // One W_v and b_v, read by both pools.
        let (h, d_head) = (u64::from(arch.n_heads), d / u64::from(arch.n_heads));
        assert_eq!(graph.dims("attn.v.w.heads_T"), [h, d, d_head]);
        assert_eq!(graph.dims("attn.v.b"), [h, 1, d_head]);
    }
}

#[test]
fn per_kind_graph_pools_uavs_then_obstacles_over_one_set_of_scores() {
    let arch = per_kind(Architecture::student());
    let dsr = random_model_bytes(&arch, 8).unwrap();
    let g = check_structure(&arch, &export_dsr(&dsr).unwrap());
    assert_eq!(g.count("Softmax"), 2);
    // The scores are computed once; each pool masks them with its own token mask.
    assert_eq!(g.producer("attn.scores").op, "Mul");
    for (pool, mask) in [("attn.uav", "mask.uav"), ("attn.obstacle", "mask.obstacle")] {
        let suffix = pool.strip_prefix("attn").unwrap();
        let masked = g.producer(&format!("{pool}.scores.masked"));
        assert_eq!(masked.op, "Where");
        assert_eq!(
            masked.inputs,
            [
                format!("token_present{suffix}.4d").as_str(),
                "attn.scores",
                "neg_inf"
            ]
        );
        // The own token pads each pool's row mask as present: no pool is ever empty.
        let padded = g.producer(&format!("token_mask{suffix}"));
        assert_eq!(padded.op, "Pad");
        assert_eq!(padded.inputs, [mask, "pad_own_token", "one"]);
        let softmax = g.producer(&format!("{pool}.weights"));
        assert_eq!(softmax.inputs, [format!("{pool}.scores.masked")]);
        // The shared value projection.
        let values_mm = g.producer(&format!("{pool}.values.mm"));
        assert_eq!(
            values_mm.inputs,
            [format!("{pool}.pooled").as_str(), "attn.v.w.heads_T"]
        );
        assert_eq!(
            g.producer(&format!("{pool}.values")).inputs,
            [format!("{pool}.values.mm").as_str(), "attn.v.b"]
        );
    }
    // A row is in the UAV pool where it is present and not an obstacle, in the obstacle pool
    // where it is present and an obstacle.
    assert_eq!(
        g.producer("mask.uav").inputs,
        ["is_obstacle", "zero", "mask"]
    );
    assert_eq!(
        g.producer("mask.obstacle").inputs,
        ["is_obstacle", "mask", "zero"]
    );
    // o = [o_uav ; o_obs] along the features, then the [d, 2d] output projection.
    let concat = g.producer("attn.concat");
    assert_eq!(concat.op, "Concat");
    assert_eq!(concat.inputs, ["attn.uav.heads", "attn.obstacle.heads"]);
    assert_eq!(
        g.producer("attn.o.pre").inputs,
        ["attn.concat", "attn.o.w", "attn.o.b"]
    );
}

#[test]
fn only_per_kind_exports_carry_an_attention_entry() {
    let versions = [
        ("feature_spec_version".to_string(), "1".to_string()),
        ("action_set_version".to_string(), "1".to_string()),
    ];
    let shared = export_dsr(&random_model_bytes(&Architecture::student(), 4).unwrap()).unwrap();
    assert_eq!(metadata(&shared), versions);
    let dsr = random_model_bytes(&per_kind(Architecture::student()), 4).unwrap();
    let onnx = export_dsr(&dsr).unwrap();
    let mut want = versions.to_vec();
    want.push(("attention".to_string(), "per-kind".to_string()));
    assert_eq!(metadata(&onnx), want);
    let doc = string_of(&fields(&onnx), 6).remove(0);
    assert_eq!(
        doc,
        "DSRNet UAV collision-avoidance policy: d_model 16, 2 heads, per-kind attention, \
         MLP 32, 32, 4313 parameters"
    );
}

/// FNV-1a, 64 bits: a fingerprint of the exported graph with no hashing dependency.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn shared_models_export_as_before_per_kind_export_existed() {
    // Graph length and fingerprint of `dsrnet export-onnx` on each model shipped until the
    // N = 32 release (now archived), built from main before per-kind export (commit f70876c). Everything else in the file is checked
    // field by field, so a version bump (producer_version) does not break this test.
    for (name, graph_len, graph_fnv, description) in [
        (
            "student",
            19_931,
            0xae8d_1b85_12b6_aeb1,
            "d_model 16, 2 heads, MLP 32, 32, 4057 parameters",
        ),
        (
            "teacher",
            215_994,
            0xfe29_96fe_4fca_d324,
            "d_model 64, 4 heads, MLP 128, 128, 53065 parameters",
        ),
    ] {
        let path = format!(
            "{}/../models/archive/pathway-v1-n16/{name}.dsr",
            env!("CARGO_MANIFEST_DIR")
        );
        let dsr = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let onnx = export_dsr(&dsr).unwrap();
        let model = fields(&onnx);
        let order: Vec<u32> = model.iter().map(|(n, _)| *n).collect();
        assert_eq!(order, [1, 2, 3, 6, 7, 8, 14, 14], "{name}");
        assert_eq!(string_of(&model, 2), ["dsrnet"]);
        assert_eq!(string_of(&model, 3), [env!("CARGO_PKG_VERSION")]);
        assert_eq!(
            string_of(&model, 6),
            [format!(
                "DSRNet UAV collision-avoidance policy: {description}"
            )]
        );
        assert_eq!(metadata(&onnx).len(), 2, "{name}");
        let graph = bytes_of(&model, 7)[0];
        assert_eq!(
            (graph.len(), fnv1a(graph)),
            (graph_len, graph_fnv),
            "{name}: the shared graph changed"
        );
    }
}

#[test]
fn export_is_deterministic_and_covers_the_teacher() {
    for arch in [Architecture::teacher(), per_kind(Architecture::teacher())] {
        let dsr = random_model_bytes(&arch, 11).unwrap();
        let a = export_dsr(&dsr).unwrap();
        assert_eq!(a, export_dsr(&dsr).unwrap());
        let model = Model::from_bytes_owned(&dsr).unwrap();
        assert_eq!(dsrnet_onnx::export(&model).unwrap(), a);
    }
}

#[test]
fn corrupt_model_gives_the_runtime_error() {
    let mut dsr = random_model_bytes(&Architecture::student(), 5).unwrap();
    let last = dsr.len() - 1;
    dsr[last] ^= 0x55;
    let err = export_dsr(&dsr).unwrap_err();
    assert!(matches!(err, ExportError::Load(_)), "{err:?}");
    assert!(
        err.to_string().starts_with("cannot load the model: "),
        "{err}"
    );
    assert!(matches!(
        export_dsr(b"not a model"),
        Err(ExportError::Load(_))
    ));
}

/// The fixed last dimension of the `q_values` output (`ValueInfoProto` → `TypeProto` →
/// tensor type → shape → last dim's `dim_value`).
fn q_values_width(onnx: &[u8]) -> u64 {
    let model = fields(onnx);
    let graph = fields(bytes_of(&model, 7)[0]);
    let output = fields(bytes_of(&graph, 12)[0]);
    let ty = fields(bytes_of(&output, 2)[0]);
    let tensor = fields(bytes_of(&ty, 1)[0]);
    let shape = fields(bytes_of(&tensor, 2)[0]);
    let dims = bytes_of(&shape, 1);
    assert_eq!(dims.len(), 2, "(batch, A)");
    int_of(&fields(dims[1]), 1)[0]
}

#[test]
fn the_output_has_one_q_value_per_action_of_the_models_set() {
    use dsrnet_runtime::ActionSet;
    for (arch, n_actions, version) in [
        (Architecture::student(), 9, "1"),
        (
            Architecture::student().with_action_set(ActionSet::V2),
            17,
            "2",
        ),
        (
            per_kind(Architecture::student()).with_action_set(ActionSet::V2),
            17,
            "2",
        ),
    ] {
        let onnx = export_dsr(&random_model_bytes(&arch, 6).unwrap()).unwrap();
        // Every weight once, the 17-row head included.
        let graph = check_structure(&arch, &onnx);
        assert!(
            graph.dims("head.w").contains(&n_actions),
            "{:?}",
            graph.dims("head.w")
        );
        assert_eq!(q_values_width(&onnx), n_actions);
        let meta = metadata(&onnx);
        assert_eq!(
            meta[1],
            ("action_set_version".to_string(), version.to_string())
        );
    }
}
