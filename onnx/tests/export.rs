//! The exported file read back with a minimal protobuf reader: the structure ONNX tools rely
//! on (opset, inputs, outputs, every weight once, standard operators only). Numerical parity
//! with the runtime under ONNX Runtime is checked by the Python package's tests.

use dsrnet_onnx::{export_dsr, ExportError, IR_VERSION, OPSET_VERSION};
use dsrnet_runtime::{random_model_bytes, Architecture, Model};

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

#[test]
fn exported_student_has_the_documented_interface_and_every_weight() {
    let arch = Architecture::student();
    let dsr = random_model_bytes(&arch, 3).unwrap();
    let onnx = export_dsr(&dsr).unwrap();
    let model = fields(&onnx);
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
    let mut initializer_names = Vec::new();
    for t in bytes_of(&graph, 5) {
        let t = fields(t);
        let raw = bytes_of(&t, 9)[0];
        let dims: u64 = int_of(&t, 1).iter().product();
        let elem_bytes = match int_of(&t, 2)[0] {
            1 => 4,
            7 => 8,
            other => panic!("data type {other}"),
        };
        assert_eq!(
            raw.len() as u64,
            dims * elem_bytes,
            "{:?}",
            string_of(&t, 8)
        );
        let name = string_of(&t, 8).remove(0);
        if elem_bytes == 4 && !int_of(&t, 1).is_empty() {
            n_floats += dims as usize;
        }
        initializer_names.push(name);
    }
    for t in arch.expected_tensors() {
        let present = initializer_names
            .iter()
            .any(|n| n == t.name || n.starts_with(&format!("{}.", t.name)));
        assert!(present, "{} missing from {initializer_names:?}", t.name);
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
    known.extend(initializer_names);
    for n in bytes_of(&graph, 1) {
        let n = fields(n);
        let op = string_of(&n, 4).remove(0);
        assert!(standard.contains(&op.as_str()), "{op}");
        for i in string_of(&n, 1) {
            assert!(known.contains(&i), "{op} reads {i} before it is defined");
        }
        // Single static assignment: every value is defined once.
        for o in string_of(&n, 2) {
            assert!(!known.contains(&o), "{op} redefines {o}");
            known.push(o);
        }
    }
    assert!(known.iter().any(|k| k == "q_values"));
}

#[test]
fn export_is_deterministic_and_covers_the_teacher() {
    let dsr = random_model_bytes(&Architecture::teacher(), 11).unwrap();
    let a = export_dsr(&dsr).unwrap();
    assert_eq!(a, export_dsr(&dsr).unwrap());
    let model = Model::from_bytes_owned(&dsr).unwrap();
    assert_eq!(dsrnet_onnx::export(&model).unwrap(), a);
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

#[test]
fn per_kind_models_are_refused_with_the_option_named() {
    let arch = Architecture::student().with_attention(dsrnet_runtime::Attention::PerKind);
    let dsr = random_model_bytes(&arch, 3).unwrap();
    let err = export_dsr(&dsr).unwrap_err();
    assert_eq!(
        err,
        ExportError::Unsupported {
            option: "attention",
            value: "per-kind",
            supported: "shared",
        }
    );
    let msg = err.to_string();
    assert!(
        msg.contains("attention = \"per-kind\" is not supported"),
        "{msg}"
    );
}
