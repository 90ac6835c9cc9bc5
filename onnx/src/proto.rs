//! Just enough of the protocol-buffer wire format, and of ONNX's message schema, to write a
//! model file: no `protoc`, no generated code.
//!
//! A message is a sequence of fields `(tag, payload)` with `tag = field_number << 3 |
//! wire_type`; this writer uses wire types 0 (varint: `int32`, `int64`, enums) and 2
//! (length-delimited: strings, bytes, sub-messages); floats travel as tensors' little-endian
//! `raw_data`. Field numbers
//! are those of `onnx.proto` (ONNX IR version [`crate::IR_VERSION`]); only the fields this
//! crate writes are named here.

/// Wire type of varint fields.
const VARINT: u32 = 0;
/// Wire type of length-delimited fields.
const LEN: u32 = 2;

/// One encoded message, built field by field.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Msg(pub Vec<u8>);

/// Appends `v` as a base-128 varint (least significant group first).
pub fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8 & 0x7f) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

impl Msg {
    fn tag(&mut self, field: u32, wire_type: u32) {
        put_varint(&mut self.0, u64::from(field << 3 | wire_type));
    }

    /// An `int64` / `int32` / enum field (negative values as ten-byte two's complement, as
    /// protobuf does).
    pub fn int(mut self, field: u32, v: i64) -> Self {
        self.tag(field, VARINT);
        put_varint(&mut self.0, v as u64);
        self
    }

    /// A `bytes` field.
    pub fn bytes(mut self, field: u32, v: &[u8]) -> Self {
        self.tag(field, LEN);
        put_varint(&mut self.0, v.len() as u64);
        self.0.extend_from_slice(v);
        self
    }

    /// A `string` field.
    pub fn string(self, field: u32, v: &str) -> Self {
        self.bytes(field, v.as_bytes())
    }

    /// A sub-message field.
    pub fn msg(self, field: u32, m: &Msg) -> Self {
        self.bytes(field, &m.0)
    }
}

/// `TensorProto.DataType` values used here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataType {
    /// `FLOAT = 1`.
    Float = 1,
    /// `INT64 = 7`.
    Int64 = 7,
}

/// A `TensorProto` named `name` with the given dims and little-endian `raw_data`.
pub fn tensor(name: &str, dims: &[i64], data_type: DataType, raw_le: &[u8]) -> Msg {
    let mut m = Msg::default();
    for &d in dims {
        m = m.int(1, d); // dims
    }
    m.int(2, data_type as i64) // data_type
        .string(8, name) // name
        .bytes(9, raw_le) // raw_data
}

/// A float `TensorProto`.
pub fn float_tensor(name: &str, dims: &[i64], values: &[f32]) -> Msg {
    let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    tensor(name, dims, DataType::Float, &raw)
}

/// An int64 `TensorProto`.
pub fn int64_tensor(name: &str, dims: &[i64], values: &[i64]) -> Msg {
    let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    tensor(name, dims, DataType::Int64, &raw)
}

/// One dimension of a `TensorShapeProto`: a fixed size or a named, dynamic one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim<'a> {
    /// `dim_value`.
    Fixed(i64),
    /// `dim_param` (a symbolic size such as `"batch"`).
    Named(&'a str),
}

/// A `ValueInfoProto` for a float tensor (graph inputs and outputs).
pub fn float_value_info(name: &str, dims: &[Dim<'_>], doc: &str) -> Msg {
    let mut shape = Msg::default();
    for d in dims {
        let dim = match *d {
            Dim::Fixed(v) => Msg::default().int(1, v),    // dim_value
            Dim::Named(s) => Msg::default().string(2, s), // dim_param
        };
        shape = shape.msg(1, &dim); // TensorShapeProto.dim
    }
    let tensor_type = Msg::default()
        .int(1, DataType::Float as i64) // elem_type
        .msg(2, &shape); // shape
    let type_proto = Msg::default().msg(1, &tensor_type); // TypeProto.tensor_type
    Msg::default()
        .string(1, name) // name
        .msg(2, &type_proto) // type
        .string(3, doc) // doc_string
}

/// A node attribute.
#[derive(Clone, Debug, PartialEq)]
pub enum Attr<'a> {
    /// `type = INT (2)`, field `i`.
    Int(&'a str, i64),
    /// `type = INTS (7)`, field `ints`.
    Ints(&'a str, &'a [i64]),
}

impl Attr<'_> {
    fn encode(&self) -> Msg {
        match self {
            Attr::Int(name, v) => Msg::default().string(1, name).int(3, *v).int(20, 2),
            Attr::Ints(name, vs) => {
                let mut m = Msg::default().string(1, name);
                for &v in *vs {
                    m = m.int(8, v);
                }
                m.int(20, 7)
            }
        }
    }
}

/// A `NodeProto` of the default (`ai.onnx`) domain.
pub fn node(op_type: &str, inputs: &[&str], outputs: &[&str], attrs: &[Attr<'_>]) -> Msg {
    let mut m = Msg::default();
    for i in inputs {
        m = m.string(1, i); // input
    }
    for o in outputs {
        m = m.string(2, o); // output
    }
    // Node names are optional; the first output names the node, which Netron shows.
    m = m
        .string(3, outputs.first().copied().unwrap_or(op_type))
        .string(4, op_type);
    for a in attrs {
        m = m.msg(5, &a.encode()); // attribute
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varints_match_the_protobuf_spec() {
        // The protobuf encoding guide's examples: 1 → 01, 150 → 96 01, 300 → ac 02.
        for (v, want) in [
            (1u64, vec![0x01]),
            (150, vec![0x96, 0x01]),
            (300, vec![0xac, 0x02]),
        ] {
            let mut out = Vec::new();
            put_varint(&mut out, v);
            assert_eq!(out, want, "{v}");
        }
        // -1 as int64 is ten bytes: nine 0xff and a final 0x01.
        let m = Msg::default().int(1, -1);
        assert_eq!(m.0.len(), 11);
        assert_eq!(&m.0[1..10], &[0xff; 9]);
        assert_eq!(m.0[10], 0x01);
    }

    #[test]
    fn fields_carry_their_tags() {
        // Field 2, varint 150: the guide's "08 96 01" with field number 2 → tag 0x10.
        assert_eq!(Msg::default().int(2, 150).0, vec![0x10, 0x96, 0x01]);
        // Field 2, string "testing": 12 07 74 65 73 74 69 6e 67.
        assert_eq!(
            Msg::default().string(2, "testing").0,
            [&[0x12, 0x07][..], b"testing"].concat()
        );
    }

    #[test]
    fn tensors_store_little_endian_raw_data() {
        let t = float_tensor("w", &[2], &[1.0, -2.0]);
        let raw: Vec<u8> = [1.0f32, -2.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        assert!(t.0.ends_with(&raw));
        // dims 2 (field 1), data_type FLOAT (field 2), name "w" (field 8), raw_data (field 9).
        assert_eq!(&t.0[..7], &[0x08, 0x02, 0x10, 0x01, 0x42, 0x01, b'w']);
        assert_eq!(&t.0[7..9], &[0x4a, 0x08]);
    }
}
