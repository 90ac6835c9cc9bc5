//! Status codes returned by every entry point, and their static messages.

use dsrnet_runtime::{FallbackReason, LoadError};

/// Success.
pub const DSR_OK: i32 = 0;
/// A required pointer argument was NULL.
pub const DSR_ERR_NULL_POINTER: i32 = 1;
/// A caller-provided storage buffer is smaller than `dsr_model_size()` / `dsr_scratch_size()`.
pub const DSR_ERR_STORAGE_TOO_SMALL: i32 = 2;
/// A caller-provided storage buffer is not aligned to `dsr_model_align()` / `dsr_scratch_align()`.
pub const DSR_ERR_STORAGE_MISALIGNED: i32 = 3;
/// A length argument is larger than any object can be (`> PTRDIFF_MAX` bytes).
pub const DSR_ERR_LENGTH_TOO_LARGE: i32 = 4;
/// An entity's `kind` is neither `DSR_KIND_UAV` nor `DSR_KIND_OBSTACLE`.
pub const DSR_ERR_BAD_ENTITY_KIND: i32 = 5;
/// More than `DSR_MAX_INPUT_ENTITIES` entities were passed.
pub const DSR_ERR_TOO_MANY_ENTITIES: i32 = 6;
/// The Q-value buffer of `dsr_decide_q` holds fewer floats than `dsr_model_n_actions()`.
pub const DSR_ERR_Q_BUFFER_TOO_SMALL: i32 = 7;
/// The `DsrGuard` of `dsr_decide_guarded` is invalid: a speed, acceleration or step that is
/// not finite and positive, a margin that is not finite and >= 0, or more than 1024 braking
/// steps (`v_max_mps / (a_max_mps2 * dt_s)`).
pub const DSR_ERR_BAD_GUARD: i32 = 8;
/// The model bytes end early, or continue past the declared end.
pub const DSR_ERR_MODEL_TRUNCATED: i32 = 10;
/// The bytes are not a `.dsr` file (wrong magic).
pub const DSR_ERR_MODEL_BAD_MAGIC: i32 = 11;
/// The file's format, feature-spec or action-set version (or its flags) is not supported.
pub const DSR_ERR_MODEL_UNSUPPORTED: i32 = 12;
/// The file's CRC-32 does not match its contents.
pub const DSR_ERR_MODEL_CHECKSUM: i32 = 13;
/// The spec or tensor table is inconsistent (shapes, names, offsets, padding).
pub const DSR_ERR_MODEL_CORRUPT: i32 = 14;
/// The architecture exceeds the runtime's capacities.
pub const DSR_ERR_MODEL_TOO_LARGE: i32 = 15;
/// A weight is NaN or infinite.
pub const DSR_ERR_MODEL_NON_FINITE_WEIGHT: i32 = 16;
/// In-place loading needs the model bytes 4-byte aligned (and a little-endian target); use
/// `dsr_model_load_copy`.
pub const DSR_ERR_MODEL_UNALIGNED: i32 = 17;
/// The weights buffer of `dsr_model_load_copy` holds fewer floats than `dsr_weights_len`.
pub const DSR_ERR_WEIGHTS_BUFFER_TOO_SMALL: i32 = 18;
/// The model was rejected for a reason newer than this ABI's codes; `dsr_model_check` says why.
pub const DSR_ERR_MODEL_INVALID: i32 = 19;

/// No fallback: the action is the policy's.
pub const DSR_FALLBACK_NONE: u32 = 0;
/// Hover: the own state held a NaN or infinite value.
pub const DSR_FALLBACK_NON_FINITE_OWN_STATE: u32 = 1;
/// Hover: an entity held a NaN or infinite value.
pub const DSR_FALLBACK_NON_FINITE_ENTITY: u32 = 2;
/// Hover: an input value was outside the accepted range.
pub const DSR_FALLBACK_OUT_OF_RANGE: u32 = 3;
/// Hover: the network produced a NaN or infinite Q-value.
pub const DSR_FALLBACK_NON_FINITE_OUTPUT: u32 = 4;
/// Hover, for a reason newer than this ABI's codes.
pub const DSR_FALLBACK_OTHER: u32 = 255;

/// The status code of a load failure.
pub(crate) fn load_error_code(e: &LoadError) -> i32 {
    use LoadError::*;
    match e {
        Truncated { .. } | TrailingBytes { .. } => DSR_ERR_MODEL_TRUNCATED,
        BadMagic { .. } => DSR_ERR_MODEL_BAD_MAGIC,
        UnsupportedVersion { .. }
        | UnsupportedFlags { .. }
        | FeatureSpecVersion { .. }
        | ActionSetVersion { .. } => DSR_ERR_MODEL_UNSUPPORTED,
        ChecksumMismatch { .. } => DSR_ERR_MODEL_CHECKSUM,
        SpecDecode { .. }
        | SpecTrailingBytes { .. }
        | NonZeroPadding { .. }
        | ArchitectureMismatch { .. }
        | ActionCountMismatch { .. }
        | HeadsDoNotDivide { .. }
        | MissingTensor { .. }
        | UnexpectedTensor { .. }
        | DuplicateTensor { .. }
        | ShapeMismatch { .. }
        | TensorOutOfBounds { .. }
        | TensorsOverlap { .. }
        | TensorDataLength { .. } => DSR_ERR_MODEL_CORRUPT,
        DimensionOutOfRange { .. } => DSR_ERR_MODEL_TOO_LARGE,
        NonFiniteWeight { .. } => DSR_ERR_MODEL_NON_FINITE_WEIGHT,
        UnalignedData { .. } | InPlaceUnsupported => DSR_ERR_MODEL_UNALIGNED,
        BufferTooSmall { .. } => DSR_ERR_WEIGHTS_BUFFER_TOO_SMALL,
        // `LoadError` is non-exhaustive: a newer rejection still reads as an invalid model.
        _ => DSR_ERR_MODEL_INVALID,
    }
}

/// The ABI code of a fallback reason.
pub(crate) fn fallback_code(f: Option<FallbackReason>) -> u32 {
    match f {
        None => DSR_FALLBACK_NONE,
        Some(FallbackReason::NonFiniteOwnState) => DSR_FALLBACK_NON_FINITE_OWN_STATE,
        Some(FallbackReason::NonFiniteEntity) => DSR_FALLBACK_NON_FINITE_ENTITY,
        Some(FallbackReason::OutOfRange) => DSR_FALLBACK_OUT_OF_RANGE,
        Some(FallbackReason::NonFiniteOutput) => DSR_FALLBACK_NON_FINITE_OUTPUT,
        Some(_) => DSR_FALLBACK_OTHER,
    }
}

/// Static, NUL-terminated message of a status code.
pub(crate) fn message(code: i32) -> &'static core::ffi::CStr {
    match code {
        DSR_OK => c"ok",
        DSR_ERR_NULL_POINTER => c"a required pointer argument is NULL",
        DSR_ERR_STORAGE_TOO_SMALL => {
            c"storage buffer smaller than dsr_model_size() / dsr_scratch_size()"
        }
        DSR_ERR_STORAGE_MISALIGNED => {
            c"storage buffer not aligned to dsr_model_align() / dsr_scratch_align()"
        }
        DSR_ERR_LENGTH_TOO_LARGE => c"length larger than PTRDIFF_MAX bytes",
        DSR_ERR_BAD_ENTITY_KIND => c"entity kind is neither DSR_KIND_UAV nor DSR_KIND_OBSTACLE",
        DSR_ERR_TOO_MANY_ENTITIES => c"more than DSR_MAX_INPUT_ENTITIES entities",
        DSR_ERR_Q_BUFFER_TOO_SMALL => c"Q-value buffer smaller than dsr_model_n_actions()",
        DSR_ERR_BAD_GUARD => {
            c"invalid boundary guard: v_max, a_max and dt must be finite and > 0, margin finite and >= 0, braking steps <= 1024"
        }
        DSR_ERR_MODEL_TRUNCATED => c"model bytes truncated or followed by extra bytes",
        DSR_ERR_MODEL_BAD_MAGIC => c"not a .dsr model file (bad magic)",
        DSR_ERR_MODEL_UNSUPPORTED => {
            c"unsupported model format, feature-spec or action-set version, or flags"
        }
        DSR_ERR_MODEL_CHECKSUM => c"model checksum mismatch (corrupt file)",
        DSR_ERR_MODEL_CORRUPT => c"inconsistent model spec or tensor table",
        DSR_ERR_MODEL_TOO_LARGE => c"model architecture exceeds the runtime's capacities",
        DSR_ERR_MODEL_NON_FINITE_WEIGHT => c"model holds a NaN or infinite weight",
        DSR_ERR_MODEL_UNALIGNED => {
            c"in-place load needs 4-byte aligned model bytes; use dsr_model_load_copy"
        }
        DSR_ERR_WEIGHTS_BUFFER_TOO_SMALL => c"weights buffer smaller than dsr_weights_len()",
        DSR_ERR_MODEL_INVALID => c"invalid model (see dsr_model_check for details)",
        _ => c"unknown status code",
    }
}

/// Static, NUL-terminated description of a fallback code.
pub(crate) fn fallback_message(code: u32) -> &'static core::ffi::CStr {
    match code {
        DSR_FALLBACK_NONE => c"none: the policy's action",
        DSR_FALLBACK_NON_FINITE_OWN_STATE => c"hover: own state holds a NaN or infinite value",
        DSR_FALLBACK_NON_FINITE_ENTITY => c"hover: an entity holds a NaN or infinite value",
        DSR_FALLBACK_OUT_OF_RANGE => c"hover: an input value is outside the accepted range",
        DSR_FALLBACK_NON_FINITE_OUTPUT => c"hover: the network produced a NaN or infinite Q-value",
        DSR_FALLBACK_OTHER => c"hover: input unusable",
        _ => c"unknown fallback code",
    }
}
