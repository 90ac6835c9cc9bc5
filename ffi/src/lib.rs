//! `dsrnet-ffi`: the dsrnet runtime behind a C ABI (`ffi/include/dsrnet.h`).
//!
//! For flight stacks written in C or C++ (PX4 modules, ROS 2 nodes, vendor firmware). The
//! contract is the runtime's, carried across the boundary:
//!
//! - **No allocation.** The caller provides every buffer: model storage
//!   ([`dsr_model_size`], [`dsr_model_align`]), working memory ([`dsr_scratch_size`],
//!   [`dsr_scratch_align`]) and, for unaligned model bytes, a weights buffer
//!   ([`dsr_weights_len`]).
//! - **No panic across the boundary.** Every entry point checks its pointers, lengths,
//!   alignments and enum values and returns a status code (`DSR_OK` or a `DSR_ERR_*`);
//!   [`dsr_error_message`] gives a static text for any code, [`dsr_model_check`] the detailed
//!   reason a model was rejected. After a successful load, [`dsr_decide`] cannot fail on
//!   well-formed arguments: unusable observations give the hover action with a
//!   `DSR_FALLBACK_*` reason.
//! - **Bounded time.** A decision costs O(d² + n·d·heads) for at most
//!   [`dsrnet_runtime::MAX_ENTITIES`] kept entities, whatever the input count.
//! - **Optional boundary guard.** [`dsr_decide_guarded`] decides like [`dsr_decide`] and
//!   then applies the runtime's [`BoundaryGuard`] ([`DsrGuard`], [`dsr_guard_pathway_v1`]),
//!   which keeps the UAV able to brake before the flight box's faces.
//!
//! ```c
//! static _Alignas(16) const uint8_t MODEL[] = { /* student.dsr */ };
//! static _Alignas(16) uint8_t model_mem[DSR_MODEL_STORAGE_BYTES];   // or dsr_model_size()
//! const DsrModel *model;
//! if (dsr_model_load(MODEL, sizeof MODEL, model_mem, sizeof model_mem, &model) != DSR_OK) ...
//! ```
//!
//! `unsafe` is confined to this crate's entry points, where C hands over raw pointers; each
//! use states what the caller guarantees (`# Safety`) and what is checked here.
//!
//! # Features
//! - `std` (default): link std (hosted targets; brings the panic handler).
//! - `panic-handler`: for bare-metal builds without `std`, a panic handler that parks the
//!   core (unreachable in practice: the runtime does not panic after a successful load).
#![no_std]
#![deny(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

#[cfg(any(feature = "std", test))]
extern crate std;

mod status;
mod types;

use core::ffi::{c_char, c_void, CStr};
use core::mem::{align_of, size_of};
use core::ptr;

use dsrnet_runtime::{
    BoundaryGuard, Decision, Entity, EntityKind, Model, Observation, OwnState, Scratch,
};

pub use status::*;
pub use types::*;

/// A loaded model, in caller storage. Opaque to C.
///
/// Holds a reference to the model bytes (in-place load) or to the caller's weights buffer
/// (copy load): that memory must outlive the model and stay unchanged. Read-only after
/// loading, so one model may be shared by several threads, each with its own scratch.
pub struct DsrModel {
    model: Model<'static>,
}

/// Working memory of [`dsr_decide`], in caller storage. Opaque to C. One per thread.
pub struct DsrScratch {
    scratch: Scratch,
    /// The C entities converted to the runtime's type (the C layout is not Rust's).
    entities: [Entity; DSR_MAX_INPUT_ENTITIES],
}

impl core::fmt::Debug for DsrModel {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("DsrModel")
            .field("params", &self.model.param_count())
            .field("in_place", &self.model.is_in_place())
            .finish()
    }
}

impl core::fmt::Debug for DsrScratch {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("DsrScratch").finish_non_exhaustive()
    }
}

const EMPTY_ENTITY: Entity = Entity {
    kind: EntityKind::Uav,
    rel_pos_m: [0.0; 3],
    rel_vel_mps: [0.0; 3],
    radius_m: 0.0,
};

/// Version of this C ABI; bumped on any incompatible change of the header.
#[no_mangle]
pub extern "C" fn dsr_abi_version() -> u32 {
    DSR_ABI_VERSION
}

/// Bytes of storage `dsr_model_load*` needs (at most `DSR_MODEL_STORAGE_BYTES`).
#[no_mangle]
pub extern "C" fn dsr_model_size() -> usize {
    size_of::<DsrModel>()
}

/// Alignment, in bytes, the model storage needs (at most `DSR_STORAGE_ALIGN`).
#[no_mangle]
pub extern "C" fn dsr_model_align() -> usize {
    align_of::<DsrModel>()
}

/// Bytes of storage [`dsr_scratch_init`] needs (at most `DSR_SCRATCH_STORAGE_BYTES`).
#[no_mangle]
pub extern "C" fn dsr_scratch_size() -> usize {
    size_of::<DsrScratch>()
}

/// Alignment, in bytes, the scratch storage needs (at most `DSR_STORAGE_ALIGN`).
#[no_mangle]
pub extern "C" fn dsr_scratch_align() -> usize {
    align_of::<DsrScratch>()
}

/// Static, NUL-terminated English text for a status code (any value, never NULL).
#[no_mangle]
pub extern "C" fn dsr_error_message(code: i32) -> *const c_char {
    status::message(code).as_ptr()
}

/// Static, NUL-terminated English text for a `DSR_FALLBACK_*` code (any value, never NULL).
#[no_mangle]
pub extern "C" fn dsr_fallback_message(code: u32) -> *const c_char {
    status::fallback_message(code).as_ptr()
}

/// `bytes[..len]` as a slice, after the checks `from_raw_parts` needs.
///
/// # Safety
/// `bytes` must be NULL or valid for reads of `len` bytes for `'a`, unchanged meanwhile.
unsafe fn byte_slice<'a>(bytes: *const u8, len: usize) -> Result<&'a [u8], i32> {
    if bytes.is_null() {
        return Err(DSR_ERR_NULL_POINTER);
    }
    if len > isize::MAX as usize {
        return Err(DSR_ERR_LENGTH_TOO_LARGE);
    }
    // SAFETY: non-null, length bounded by isize::MAX, u8 needs no alignment; validity for
    // reads is the caller's guarantee.
    Ok(unsafe { core::slice::from_raw_parts(bytes, len) })
}

/// Checks a caller storage buffer for `T`.
fn check_storage<T>(storage: *mut c_void, storage_len: usize) -> Result<*mut T, i32> {
    if storage.is_null() {
        return Err(DSR_ERR_NULL_POINTER);
    }
    if storage_len < size_of::<T>() {
        return Err(DSR_ERR_STORAGE_TOO_SMALL);
    }
    if (storage as usize) % align_of::<T>() != 0 {
        return Err(DSR_ERR_STORAGE_MISALIGNED);
    }
    Ok(storage.cast::<T>())
}

/// Moves `model` into the checked storage and hands C its address.
///
/// # Safety
/// `dst` comes from [`check_storage`] on memory the caller owns; `out` is non-null and
/// writable.
unsafe fn place_model(dst: *mut DsrModel, model: Model<'static>, out: *mut *const DsrModel) {
    // SAFETY: `dst` is non-null, aligned and large enough (checked); whatever it held is
    // overwritten without being dropped, which is what storage reuse needs (a `DsrModel`
    // owns no resources).
    unsafe {
        ptr::write(dst, DsrModel { model });
        ptr::write(out, dst.cast_const());
    }
}

/// Validates the `.dsr` file in `bytes[..len]` and loads it **in place**: the weights are
/// read from `bytes` itself (flash on a microcontroller), which must be 4-byte aligned.
///
/// On success writes the model's address (inside `storage`) to `*out_model` and returns
/// `DSR_OK`; otherwise returns a `DSR_ERR_*` and leaves `*out_model` untouched.
///
/// # Safety
/// `bytes` must be valid for reads of `len` bytes and stay alive and unchanged while the
/// model is used; `storage` must be valid for writes of `storage_len` bytes and not be used
/// for anything else while the model is; `out_model` must be valid for one pointer write.
/// NULL pointers are reported, not dereferenced.
#[no_mangle]
pub unsafe extern "C" fn dsr_model_load(
    bytes: *const u8,
    len: usize,
    storage: *mut c_void,
    storage_len: usize,
    out_model: *mut *const DsrModel,
) -> i32 {
    if out_model.is_null() {
        return DSR_ERR_NULL_POINTER;
    }
    let dst = match check_storage::<DsrModel>(storage, storage_len) {
        Ok(d) => d,
        Err(code) => return code,
    };
    // SAFETY: the caller keeps `bytes` alive and unchanged as long as the model (documented
    // above), which is what the `'static` the model borrows it for stands for.
    let bytes: &'static [u8] = match unsafe { byte_slice(bytes, len) } {
        Ok(b) => b,
        Err(code) => return code,
    };
    match Model::from_bytes(bytes) {
        Ok(model) => {
            // SAFETY: `dst` checked above, `out_model` non-null and writable by contract.
            unsafe { place_model(dst, model, out_model) };
            DSR_OK
        }
        Err(e) => load_error_code(&e),
    }
}

/// Number of floats the weights buffer of [`dsr_model_load_copy`] needs for the model in
/// `bytes[..len]` (read from the header alone), written to `*out_len`.
///
/// # Safety
/// `bytes` must be valid for reads of `len` bytes; `out_len` valid for one write.
#[no_mangle]
pub unsafe extern "C" fn dsr_weights_len(bytes: *const u8, len: usize, out_len: *mut usize) -> i32 {
    if out_len.is_null() {
        return DSR_ERR_NULL_POINTER;
    }
    // SAFETY: the bytes are only read during this call.
    let bytes = match unsafe { byte_slice(bytes, len) } {
        Ok(b) => b,
        Err(code) => return code,
    };
    match Model::required_buffer_len(bytes) {
        Ok(n) => {
            // SAFETY: non-null, writable by contract.
            unsafe { ptr::write(out_len, n) };
            DSR_OK
        }
        Err(e) => load_error_code(&e),
    }
}

/// Validates the `.dsr` file in `bytes[..len]` and **copies** its weights into
/// `weights[..weights_len]` (floats; see [`dsr_weights_len`]); `bytes` may have any
/// alignment and may be freed after the call. Results as for [`dsr_model_load`].
///
/// # Safety
/// `bytes` valid for reads of `len` bytes during the call; `weights` valid for writes of
/// `weights_len` floats, 4-byte aligned, alive and not otherwise used while the model is;
/// `storage` and `out_model` as for [`dsr_model_load`].
#[no_mangle]
pub unsafe extern "C" fn dsr_model_load_copy(
    bytes: *const u8,
    len: usize,
    weights: *mut f32,
    weights_len: usize,
    storage: *mut c_void,
    storage_len: usize,
    out_model: *mut *const DsrModel,
) -> i32 {
    if out_model.is_null() || weights.is_null() {
        return DSR_ERR_NULL_POINTER;
    }
    if (weights as usize) % align_of::<f32>() != 0 {
        return DSR_ERR_STORAGE_MISALIGNED;
    }
    if weights_len > isize::MAX as usize / size_of::<f32>() {
        return DSR_ERR_LENGTH_TOO_LARGE;
    }
    let dst = match check_storage::<DsrModel>(storage, storage_len) {
        Ok(d) => d,
        Err(code) => return code,
    };
    // SAFETY: read during this call only (the weights are copied out).
    let bytes = match unsafe { byte_slice(bytes, len) } {
        Ok(b) => b,
        Err(code) => return code,
    };
    // SAFETY: non-null, aligned, length bounded (checked above); the caller owns the buffer
    // for the model's lifetime and touches it through nothing else meanwhile.
    let buffer: &'static mut [f32] =
        unsafe { core::slice::from_raw_parts_mut(weights, weights_len) };
    match Model::from_bytes_in(bytes, buffer) {
        Ok(model) => {
            // SAFETY: as in `dsr_model_load`.
            unsafe { place_model(dst, model, out_model) };
            DSR_OK
        }
        Err(e) => load_error_code(&e),
    }
}

/// Tells whether [`dsr_model_load`] would accept `bytes[..len]` at this address, and writes
/// a NUL-terminated report to `msg[..msg_len]` (truncated to fit): `ok: <n> parameters,
/// d_model <d>` or the detailed reason of the rejection (what was expected, what was found).
/// Returns the status `dsr_model_load` would return. `msg` may be NULL.
///
/// # Safety
/// `bytes` valid for reads of `len` bytes; `msg` NULL or valid for writes of `msg_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn dsr_model_check(
    bytes: *const u8,
    len: usize,
    msg: *mut c_char,
    msg_len: usize,
) -> i32 {
    // SAFETY: read during this call only.
    let bytes = match unsafe { byte_slice(bytes, len) } {
        Ok(b) => b,
        Err(code) => return code,
    };
    let mut text = types::CText::new();
    let code = match Model::from_bytes(bytes) {
        Ok(m) => {
            text.ok_report(
                m.param_count(),
                usize::from(m.architecture().d_model),
                m.action_set(),
            );
            DSR_OK
        }
        Err(e) => {
            text.error_report(&e);
            load_error_code(&e)
        }
    };
    if !msg.is_null() && msg_len > 0 && msg_len <= isize::MAX as usize {
        // SAFETY: non-null and valid for `msg_len` writes by contract; bounded length.
        let out = unsafe { core::slice::from_raw_parts_mut(msg.cast::<u8>(), msg_len) };
        text.copy_nul_terminated(out);
    }
    code
}

/// Number of parameters of a loaded model (0 when `model` is NULL).
///
/// # Safety
/// `model` must be NULL or a pointer written by a successful `dsr_model_load*`, still valid.
#[no_mangle]
pub unsafe extern "C" fn dsr_model_param_count(model: *const DsrModel) -> usize {
    // SAFETY: NULL or a live model by contract.
    match unsafe { model.as_ref() } {
        Some(m) => m.model.param_count(),
        None => 0,
    }
}

/// Number of Q-values of a loaded model, one per action of its action set: 9 (set 1, every
/// shipped model) or 17 (set 2); 0 when `model` is NULL. [`dsr_decide_q`] needs a buffer of
/// at least this many floats (at most `DSR_MAX_ACTIONS`).
///
/// # Safety
/// `model` must be NULL or a pointer written by a successful `dsr_model_load*`, still valid.
#[no_mangle]
pub unsafe extern "C" fn dsr_model_n_actions(model: *const DsrModel) -> usize {
    // SAFETY: NULL or a live model by contract.
    match unsafe { model.as_ref() } {
        Some(m) => m.model.action_set().len(),
        None => 0,
    }
}

/// Initializes working memory for [`dsr_decide`] in `storage` and writes its address to
/// `*out_scratch`.
///
/// # Safety
/// `storage` valid for writes of `storage_len` bytes and not otherwise used while the
/// scratch is; `out_scratch` valid for one pointer write.
#[no_mangle]
pub unsafe extern "C" fn dsr_scratch_init(
    storage: *mut c_void,
    storage_len: usize,
    out_scratch: *mut *mut DsrScratch,
) -> i32 {
    if out_scratch.is_null() {
        return DSR_ERR_NULL_POINTER;
    }
    let dst = match check_storage::<DsrScratch>(storage, storage_len) {
        Ok(d) => d,
        Err(code) => return code,
    };
    // SAFETY: `dst` is non-null, aligned and large enough (checked); field-wise writes avoid
    // building the ~24 KiB value on the stack first. `out_scratch` non-null, writable.
    unsafe {
        ptr::addr_of_mut!((*dst).scratch).write(Scratch::new());
        ptr::addr_of_mut!((*dst).entities).write([EMPTY_ENTITY; DSR_MAX_INPUT_ENTITIES]);
        ptr::write(out_scratch, dst);
    }
    DSR_OK
}

/// Decides one UAV's action: `own` state plus `entities[..n_entities]` (`entities` may be
/// NULL when `n_entities` is 0). On `DSR_OK` writes the decision to `*out`; an unusable
/// observation still returns `DSR_OK`, with the hover action and `out->fallback != 0`.
/// Errors (`DSR_ERR_*`: NULL pointer, too many entities, bad entity kind) leave `*out`
/// untouched.
///
/// `out->q` holds the Q-values of actions 0 to 8: all of an action-set-1 model's. For an
/// action-set-2 model (`dsr_model_n_actions() == 17`) `out->action` may be 9 to 16 and
/// [`dsr_decide_q`] gives all 17 Q-values.
///
/// # Safety
/// `model` from a successful `dsr_model_load*` and still valid; `scratch` from
/// [`dsr_scratch_init`], not used by another thread during the call; `own` valid for one
/// read; `entities` valid for reads of `n_entities` elements; `out` valid for one write.
#[no_mangle]
pub unsafe extern "C" fn dsr_decide(
    model: *const DsrModel,
    scratch: *mut DsrScratch,
    own: *const DsrOwnState,
    entities: *const DsrEntity,
    n_entities: usize,
    out: *mut DsrDecision,
) -> i32 {
    if out.is_null() {
        return DSR_ERR_NULL_POINTER;
    }
    // SAFETY: the caller's guarantees, passed on.
    match unsafe { decide_checked(model, scratch, own, entities, n_entities) } {
        Ok((d, _)) => {
            // SAFETY: non-null, writable by contract.
            unsafe { ptr::write(out, c_decision(&d)) };
            DSR_OK
        }
        Err(code) => code,
    }
}

/// [`dsr_decide`], also writing every Q-value of the model to `q[..n]`, `n` =
/// [`dsr_model_n_actions`] (9 or 17), indexed like the actions; `q[n..q_len]` is left as it
/// was. `q_len` below `n` is `DSR_ERR_Q_BUFFER_TOO_SMALL`, a `q` not 4-byte aligned
/// `DSR_ERR_STORAGE_MISALIGNED`; on any error neither `*out` nor `q` is written. A buffer
/// of `DSR_MAX_ACTIONS` floats fits every model.
///
/// # Safety
/// As [`dsr_decide`], and `q` valid for writes of `q_len` floats.
// A C call takes an output buffer as pointer and length: eight arguments, not a struct.
#[allow(clippy::too_many_arguments)]
#[no_mangle]
pub unsafe extern "C" fn dsr_decide_q(
    model: *const DsrModel,
    scratch: *mut DsrScratch,
    own: *const DsrOwnState,
    entities: *const DsrEntity,
    n_entities: usize,
    out: *mut DsrDecision,
    q: *mut f32,
    q_len: usize,
) -> i32 {
    if out.is_null() || q.is_null() || model.is_null() {
        return DSR_ERR_NULL_POINTER;
    }
    if (q as usize) % align_of::<f32>() != 0 {
        return DSR_ERR_STORAGE_MISALIGNED;
    }
    // SAFETY: non-null (checked), a live model by contract.
    let n_actions = unsafe { dsr_model_n_actions(model) };
    if q_len < n_actions {
        return DSR_ERR_Q_BUFFER_TOO_SMALL;
    }
    // SAFETY: the caller's guarantees, passed on.
    match unsafe { decide_checked(model, scratch, own, entities, n_entities) } {
        Ok((d, _)) => {
            // SAFETY: non-null, aligned, valid for `q_len >= n_actions` writes by contract;
            // `out` non-null and writable.
            unsafe {
                let q_out = core::slice::from_raw_parts_mut(q, n_actions);
                q_out.copy_from_slice(d.q_values());
                ptr::write(out, c_decision(&d));
            }
            DSR_OK
        }
        Err(code) => code,
    }
}

/// The boundary guard for `pathway-v1`'s dynamics: `v_max_mps` 2, `a_max_mps2` 4, `dt_s`
/// 0.1 and `margin_m` 0.05 (the runtime's `BoundaryGuard::PATHWAY_V1`). For other dynamics,
/// fill a `DsrGuard` with the UAV's own limits and step.
#[no_mangle]
pub extern "C" fn dsr_guard_pathway_v1() -> DsrGuard {
    DsrGuard::from(BoundaryGuard::PATHWAY_V1)
}

/// [`dsr_decide`], then the boundary guard `*guard` (the runtime's `BoundaryGuard`):
/// `out->action` is the action the guard flies, which is the policy's own unless, after one
/// step of it, the UAV could not brake before a face of the flight box (then the safe action
/// with the highest Q-value, or, when none is safe, the one whose braking ends farthest from
/// the faces). `out->q` and `out->fallback` are the policy's, as `dsr_decide` gives them (a
/// fallback decision is kept: it is already hover). `*out_policy_action`, unless
/// `out_policy_action` is NULL, receives the policy's own action, `dsr_decide`'s
/// `out->action`; the guard overrode it when the two differ.
///
/// The guard reads the own state's velocity, wall clearances and radius, so
/// `wall_clearance_m` must be the real distances to the faces. A guard that is not valid
/// (see `DsrGuard`; `dsr_guard_pathway_v1()` is) is `DSR_ERR_BAD_GUARD`. On any error
/// (also those of `dsr_decide`) neither `*out` nor `*out_policy_action` is written.
///
/// # Safety
/// As [`dsr_decide`], and `guard` valid for one read, `out_policy_action` NULL or valid for
/// one write.
// The decision's arguments plus the guard and a second output: eight arguments.
#[allow(clippy::too_many_arguments)]
#[no_mangle]
pub unsafe extern "C" fn dsr_decide_guarded(
    model: *const DsrModel,
    scratch: *mut DsrScratch,
    guard: *const DsrGuard,
    own: *const DsrOwnState,
    entities: *const DsrEntity,
    n_entities: usize,
    out: *mut DsrDecision,
    out_policy_action: *mut u32,
) -> i32 {
    if out.is_null() || guard.is_null() || model.is_null() || scratch.is_null() || own.is_null() {
        return DSR_ERR_NULL_POINTER;
    }
    // SAFETY: non-null, valid for one read by contract; `DsrGuard` is four floats (any bit
    // pattern is valid, NaNs are rejected below).
    let guard = BoundaryGuard::from(unsafe { ptr::read(guard) });
    if guard.validate().is_err() {
        return DSR_ERR_BAD_GUARD;
    }
    // SAFETY: the caller's guarantees, passed on.
    match unsafe { decide_checked(model, scratch, own, entities, n_entities) } {
        Ok((d, own)) => {
            let guarded = guard.choose(&d, &own);
            let c = DsrDecision {
                action: guarded.action.index() as u32,
                ..c_decision(&d)
            };
            // SAFETY: `out` non-null and writable by contract; `out_policy_action` written
            // only when non-null, then writable by contract.
            unsafe {
                ptr::write(out, c);
                if !out_policy_action.is_null() {
                    ptr::write(out_policy_action, d.action.index() as u32);
                }
            }
            DSR_OK
        }
        Err(code) => code,
    }
}

/// The C decision of a runtime one: the action index, the fallback code, the Q-values of
/// actions 0 to 8.
fn c_decision(d: &Decision) -> DsrDecision {
    let mut q = [0.0; DSR_N_ACTIONS];
    for (c, v) in q.iter_mut().zip(&d.q) {
        *c = *v;
    }
    DsrDecision {
        action: d.action.index() as u32,
        fallback: fallback_code(d.fallback),
        q,
    }
}

/// The argument checks and the decision of [`dsr_decide`], [`dsr_decide_q`] and
/// [`dsr_decide_guarded`], writing nothing the caller sees; also the own state it decided
/// on (read once), for the guard.
///
/// # Safety
/// As [`dsr_decide`] (without `out`).
unsafe fn decide_checked(
    model: *const DsrModel,
    scratch: *mut DsrScratch,
    own: *const DsrOwnState,
    entities: *const DsrEntity,
    n_entities: usize,
) -> Result<(Decision, OwnState), i32> {
    if model.is_null() || scratch.is_null() || own.is_null() {
        return Err(DSR_ERR_NULL_POINTER);
    }
    if n_entities > DSR_MAX_INPUT_ENTITIES {
        return Err(DSR_ERR_TOO_MANY_ENTITIES);
    }
    let c_entities: &[DsrEntity] = if n_entities == 0 {
        &[]
    } else if entities.is_null() {
        return Err(DSR_ERR_NULL_POINTER);
    } else {
        // SAFETY: non-null, at most DSR_MAX_INPUT_ENTITIES elements (no overflow), valid for
        // reads by contract; `DsrEntity` is plain old data (any bit pattern is valid).
        unsafe { core::slice::from_raw_parts(entities, n_entities) }
    };
    // SAFETY: non-null and pointing at a live model / an initialized, unshared scratch /
    // a readable own state (contract); distinct objects, so the references do not alias.
    let (model, scratch, own) = unsafe { (&(*model).model, &mut *scratch, ptr::read(own)) };
    for (dst, src) in scratch.entities.iter_mut().zip(c_entities) {
        match src.to_entity() {
            Some(e) => *dst = e,
            None => return Err(DSR_ERR_BAD_ENTITY_KIND),
        }
    }
    let obs = Observation {
        own: OwnState::from(own),
        entities: scratch.entities.get(..n_entities).unwrap_or(&[]),
    };
    Ok((model.decide(&obs, &mut scratch.scratch), obs.own))
}

/// Static text of a status code, for Rust callers and tests.
pub fn error_text(code: i32) -> &'static CStr {
    status::message(code)
}

#[cfg(test)]
mod tests;

#[cfg(all(feature = "panic-handler", not(feature = "std"), not(test)))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    // Unreachable after a successful load (the runtime's contract); park rather than unwind
    // into C.
    loop {
        core::hint::spin_loop();
    }
}
