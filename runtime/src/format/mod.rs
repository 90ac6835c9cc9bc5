//! The `.dsr` model file: header, spec, tensor data; validation; the writer (`alloc`).
//!
//! Layout: a fixed little-endian [header](mod@header) (magic, version, flags, section lengths,
//! CRC-32 over everything after it), the postcard-encoded [`ModelSpec`] (in version 2
//! followed by the attention kind, [`crate::Attention::code`]), zero padding to a
//! 16-byte file offset, then every tensor as little-endian f32, row-major (`W[out][in]`),
//! in the order of [`crate::Architecture::expected_tensors`]. `docs/FORMAT.md` describes every
//! byte, the spec's postcard encoding field by field, and the checks a file must pass.

pub(crate) mod crc32;
mod error;
pub mod header;
#[cfg(feature = "alloc")]
mod random;
mod spec;
pub(crate) mod validate;
#[cfg(feature = "alloc")]
mod writer;

pub use error::{LoadError, TensorName};
pub use header::{DATA_ALIGN, FORMAT_VERSION, FORMAT_VERSIONS, HEADER_LEN, MAGIC};
#[cfg(feature = "alloc")]
pub use random::{random_model_bytes, random_tensors};
pub use spec::{ModelSpec, TensorEntry};
#[cfg(feature = "alloc")]
pub use writer::{encode_raw, write_model, WriteError};
