//! The entry points called as C calls them: raw pointers, caller storage, status codes.

use std::ffi::CStr;
use std::vec::Vec;
use std::{format, vec};

use dsrnet_deploy_fixtures::{case, N_CASES};
use dsrnet_runtime::{random_model_bytes, ActionSet, Architecture};

use super::*;

/// 16-aligned byte storage (what `_Alignas(16) uint8_t buf[N]` gives a C caller).
#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct Block([u8; 16]);

fn aligned_storage(bytes: usize) -> Vec<Block> {
    vec![Block([0; 16]); bytes.div_ceil(16) + 1]
}

fn student_bytes() -> Vec<u8> {
    random_model_bytes(&Architecture::student(), 5).unwrap()
}

/// The model bytes copied to a 16-aligned address, at `offset` bytes past it.
fn placed(bytes: &[u8], offset: usize) -> (Vec<Block>, usize) {
    let mut store = aligned_storage(bytes.len() + offset);
    let base = store.as_mut_ptr().cast::<u8>();
    // SAFETY: the storage holds at least `offset + len` bytes.
    unsafe { ptr::copy_nonoverlapping(bytes.as_ptr(), base.add(offset), bytes.len()) };
    (store, offset)
}

fn bytes_at(store: &[Block], offset: usize) -> *const u8 {
    // SAFETY: offset is inside the storage (see `placed`).
    unsafe { store.as_ptr().cast::<u8>().add(offset) }
}

struct Loaded {
    _bytes: Vec<Block>,
    _model_mem: Vec<Block>,
    _scratch_mem: Vec<Block>,
    model: *const DsrModel,
    scratch: *mut DsrScratch,
}

fn load_in_place(bytes: &[u8]) -> Loaded {
    let (store, off) = placed(bytes, 0);
    let mut model_mem = aligned_storage(dsr_model_size());
    let mut scratch_mem = aligned_storage(dsr_scratch_size());
    let mut model = ptr::null();
    let mut scratch = ptr::null_mut();
    // SAFETY: all buffers outlive the pointers (kept in `Loaded`).
    unsafe {
        let code = dsr_model_load(
            bytes_at(&store, off),
            bytes.len(),
            model_mem.as_mut_ptr().cast(),
            dsr_model_size(),
            &mut model,
        );
        assert_eq!(code, DSR_OK, "{:?}", error_text(code));
        let code = dsr_scratch_init(
            scratch_mem.as_mut_ptr().cast(),
            dsr_scratch_size(),
            &mut scratch,
        );
        assert_eq!(code, DSR_OK);
    }
    Loaded {
        _bytes: store,
        _model_mem: model_mem,
        _scratch_mem: scratch_mem,
        model,
        scratch,
    }
}

fn c_entities(i: usize) -> (DsrOwnState, Vec<DsrEntity>) {
    let c = case(i);
    let own = DsrOwnState {
        vel_mps: c.own.vel_mps,
        goal_rel_m: c.own.goal_rel_m,
        wall_clearance_m: c.own.wall_clearance_m,
        radius_m: c.own.radius_m,
    };
    let ents = c.entities[..c.n_entities]
        .iter()
        .map(|e| DsrEntity {
            kind: e.kind.index() as u32,
            rel_pos_m: e.rel_pos_m,
            rel_vel_mps: e.rel_vel_mps,
            radius_m: e.radius_m,
        })
        .collect();
    (own, ents)
}

fn decide(l: &Loaded, own: &DsrOwnState, ents: &[DsrEntity]) -> (i32, DsrDecision) {
    let mut out = DsrDecision {
        action: 99,
        fallback: 99,
        q: [7.0; DSR_N_ACTIONS],
    };
    let ptr_ents = if ents.is_empty() {
        ptr::null()
    } else {
        ents.as_ptr()
    };
    // SAFETY: live model and scratch, valid inputs.
    let code = unsafe { dsr_decide(l.model, l.scratch, own, ptr_ents, ents.len(), &mut out) };
    (code, out)
}

#[test]
fn sizes_fit_the_header_maxima() {
    assert!(dsr_model_size() <= DSR_MODEL_STORAGE_BYTES);
    assert!(dsr_scratch_size() <= DSR_SCRATCH_STORAGE_BYTES);
    assert!(dsr_model_align() <= DSR_STORAGE_ALIGN && dsr_scratch_align() <= DSR_STORAGE_ALIGN);
    assert_eq!(dsr_abi_version(), DSR_ABI_VERSION);
}

#[test]
fn c_decisions_equal_the_runtime_s_on_the_whole_fixed_set() {
    let bytes = student_bytes();
    let l = load_in_place(&bytes);
    // SAFETY: `l.model` is live.
    assert_eq!(unsafe { dsr_model_param_count(l.model) }, 4057);
    let reference = Model::from_bytes_owned(&bytes).unwrap();
    let mut scratch = Scratch::new();
    for i in 0..N_CASES {
        let (own, ents) = c_entities(i);
        let (code, d) = decide(&l, &own, &ents);
        assert_eq!(code, DSR_OK, "case {i}");
        let c = case(i);
        let want = reference.decide(&c.observation(), &mut scratch);
        assert_eq!(d.action as usize, want.action.index(), "case {i}");
        assert_eq!(d.fallback, status::fallback_code(want.fallback), "case {i}");
        let bits = |q: &[f32]| q.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&d.q), bits(want.q_values()), "case {i}");
    }
}

#[test]
fn unaligned_bytes_fail_in_place_and_load_by_copy() {
    let bytes = student_bytes();
    let (store, off) = placed(&bytes, 1);
    let mut model_mem = aligned_storage(dsr_model_size());
    let mut model = ptr::null();
    // SAFETY: valid buffers for the call's duration.
    let code = unsafe {
        dsr_model_load(
            bytes_at(&store, off),
            bytes.len(),
            model_mem.as_mut_ptr().cast(),
            dsr_model_size(),
            &mut model,
        )
    };
    assert_eq!(code, DSR_ERR_MODEL_UNALIGNED);
    assert!(model.is_null(), "out_model untouched on error");

    let mut n = 0usize;
    // SAFETY: as above.
    assert_eq!(
        unsafe { dsr_weights_len(bytes_at(&store, off), bytes.len(), &mut n) },
        DSR_OK
    );
    assert_eq!(n, 4057);
    let mut weights = vec![0.0f32; n];
    // Too small a weights buffer is reported.
    // SAFETY: as above.
    let small = unsafe {
        dsr_model_load_copy(
            bytes_at(&store, off),
            bytes.len(),
            weights.as_mut_ptr(),
            n - 1,
            model_mem.as_mut_ptr().cast(),
            dsr_model_size(),
            &mut model,
        )
    };
    assert_eq!(small, DSR_ERR_WEIGHTS_BUFFER_TOO_SMALL);
    // SAFETY: as above; the weights buffer outlives `model` (both dropped at the end).
    let code = unsafe {
        dsr_model_load_copy(
            bytes_at(&store, off),
            bytes.len(),
            weights.as_mut_ptr(),
            n,
            model_mem.as_mut_ptr().cast(),
            dsr_model_size(),
            &mut model,
        )
    };
    assert_eq!(code, DSR_OK);
    // SAFETY: live model.
    assert_eq!(unsafe { dsr_model_param_count(model) }, 4057);
}

fn load_code(bytes: &[u8]) -> i32 {
    let (store, off) = placed(bytes, 0);
    let mut model_mem = aligned_storage(dsr_model_size());
    let mut model = ptr::null();
    // SAFETY: valid buffers for the call's duration; the model is not used afterwards.
    unsafe {
        dsr_model_load(
            bytes_at(&store, off),
            bytes.len(),
            model_mem.as_mut_ptr().cast(),
            dsr_model_size(),
            &mut model,
        )
    }
}

#[test]
fn corrupt_files_give_their_codes() {
    let good = student_bytes();
    assert_eq!(load_code(&good), DSR_OK);
    let mut magic = good.clone();
    magic[0] ^= 0xFF;
    assert_eq!(load_code(&magic), DSR_ERR_MODEL_BAD_MAGIC);
    let mut flipped = good.clone();
    let mid = good.len() / 2;
    flipped[mid] ^= 0x01;
    assert_eq!(load_code(&flipped), DSR_ERR_MODEL_CHECKSUM);
    assert_eq!(load_code(&good[..good.len() - 3]), DSR_ERR_MODEL_TRUNCATED);
    assert_eq!(load_code(&good[..10]), DSR_ERR_MODEL_TRUNCATED);
    assert_eq!(load_code(&[]), DSR_ERR_MODEL_TRUNCATED);
    // Every single-byte corruption is rejected, none panics.
    for i in (0..good.len()).step_by(97) {
        let mut b = good.clone();
        b[i] = b[i].wrapping_add(0x5A);
        assert_ne!(load_code(&b), DSR_OK, "byte {i}");
    }
}

#[test]
fn model_check_explains_rejections() {
    let good = student_bytes();
    let mut msg = [0 as c_char; 128];
    let (store, off) = placed(&good, 0);
    // SAFETY: valid buffers.
    let code = unsafe {
        dsr_model_check(
            bytes_at(&store, off),
            good.len(),
            msg.as_mut_ptr(),
            msg.len(),
        )
    };
    assert_eq!(code, DSR_OK);
    // SAFETY: NUL-terminated by contract.
    let text = unsafe { CStr::from_ptr(msg.as_ptr()) }.to_str().unwrap();
    assert_eq!(text, "ok: 4057 parameters, d_model 16");

    let mut bad = good.clone();
    bad[0] = b'X';
    let (store, off) = placed(&bad, 0);
    let mut tiny = [0 as c_char; 12];
    // SAFETY: valid buffers.
    let code = unsafe {
        dsr_model_check(
            bytes_at(&store, off),
            bad.len(),
            tiny.as_mut_ptr(),
            tiny.len(),
        )
    };
    assert_eq!(code, DSR_ERR_MODEL_BAD_MAGIC);
    // SAFETY: NUL-terminated even when cut.
    let cut = unsafe { CStr::from_ptr(tiny.as_ptr()) }.to_bytes().len();
    assert_eq!(cut, tiny.len() - 1);
    // NULL message buffer: status only.
    // SAFETY: valid bytes, NULL msg is allowed.
    let code = unsafe { dsr_model_check(bytes_at(&store, off), bad.len(), ptr::null_mut(), 0) };
    assert_eq!(code, DSR_ERR_MODEL_BAD_MAGIC);
}

#[test]
fn null_pointers_small_and_misaligned_storage_are_reported() {
    let bytes = student_bytes();
    let (store, off) = placed(&bytes, 0);
    let b = bytes_at(&store, off);
    let mut mem = aligned_storage(dsr_model_size() + 16);
    let m = mem.as_mut_ptr().cast::<c_void>();
    let mut model = ptr::null();
    let sz = dsr_model_size();
    // SAFETY: every call passes valid or NULL pointers; none may be dereferenced when NULL.
    unsafe {
        assert_eq!(
            dsr_model_load(ptr::null(), bytes.len(), m, sz, &mut model),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_model_load(b, bytes.len(), ptr::null_mut(), sz, &mut model),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_model_load(b, bytes.len(), m, sz, ptr::null_mut()),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_model_load(b, bytes.len(), m, sz - 1, &mut model),
            DSR_ERR_STORAGE_TOO_SMALL
        );
        let odd = m.cast::<u8>().add(1).cast::<c_void>();
        assert_eq!(
            dsr_model_load(b, bytes.len(), odd, sz, &mut model),
            DSR_ERR_STORAGE_MISALIGNED
        );
        assert_eq!(
            dsr_model_load(b, usize::MAX, m, sz, &mut model),
            DSR_ERR_LENGTH_TOO_LARGE
        );
        assert_eq!(
            dsr_weights_len(b, bytes.len(), ptr::null_mut()),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(dsr_model_param_count(ptr::null()), 0);
        let mut s = ptr::null_mut();
        assert_eq!(
            dsr_scratch_init(ptr::null_mut(), 1 << 20, &mut s),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(dsr_scratch_init(m, 8, &mut s), DSR_ERR_STORAGE_TOO_SMALL);
        assert!(model.is_null() && s.is_null());
    }

    let l = load_in_place(&bytes);
    let (own, ents) = c_entities(3);
    let mut out = DsrDecision {
        action: 7,
        fallback: 7,
        q: [1.0; DSR_N_ACTIONS],
    };
    let before = out;
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            dsr_decide(
                ptr::null(),
                l.scratch,
                &own,
                ents.as_ptr(),
                ents.len(),
                &mut out
            ),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide(
                l.model,
                ptr::null_mut(),
                &own,
                ents.as_ptr(),
                ents.len(),
                &mut out
            ),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide(
                l.model,
                l.scratch,
                ptr::null(),
                ents.as_ptr(),
                ents.len(),
                &mut out
            ),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide(l.model, l.scratch, &own, ptr::null(), 1, &mut out),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide(
                l.model,
                l.scratch,
                &own,
                ents.as_ptr(),
                ents.len(),
                ptr::null_mut()
            ),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide(l.model, l.scratch, &own, ptr::null(), 0, &mut out),
            DSR_OK
        );
    }
    assert_ne!(
        out, before,
        "a NULL entity list with n = 0 is a valid empty set"
    );
}

#[test]
fn bad_kinds_and_too_many_entities_are_reported() {
    let l = load_in_place(&student_bytes());
    let (own, mut ents) = c_entities(3);
    ents[1].kind = 2;
    assert_eq!(decide(&l, &own, &ents).0, DSR_ERR_BAD_ENTITY_KIND);
    ents[1].kind = u32::MAX;
    assert_eq!(decide(&l, &own, &ents).0, DSR_ERR_BAD_ENTITY_KIND);
    let (_, ok) = c_entities(3);
    let many: Vec<DsrEntity> = ok
        .iter()
        .cycle()
        .take(DSR_MAX_INPUT_ENTITIES + 1)
        .copied()
        .collect();
    assert_eq!(decide(&l, &own, &many).0, DSR_ERR_TOO_MANY_ENTITIES);
    assert_eq!(decide(&l, &own, &many[..DSR_MAX_INPUT_ENTITIES]).0, DSR_OK);
}

#[test]
fn unusable_observations_hover_with_a_reason() {
    let l = load_in_place(&student_bytes());
    let (mut own, ents) = c_entities(3);
    own.vel_mps[0] = f32::NAN;
    let (code, d) = decide(&l, &own, &ents);
    assert_eq!(code, DSR_OK);
    assert_eq!(
        (d.action, d.fallback),
        (0, DSR_FALLBACK_NON_FINITE_OWN_STATE)
    );
}

#[test]
fn every_code_has_a_message() {
    let codes = [
        DSR_OK,
        DSR_ERR_NULL_POINTER,
        DSR_ERR_STORAGE_TOO_SMALL,
        DSR_ERR_STORAGE_MISALIGNED,
        DSR_ERR_LENGTH_TOO_LARGE,
        DSR_ERR_BAD_ENTITY_KIND,
        DSR_ERR_TOO_MANY_ENTITIES,
        DSR_ERR_Q_BUFFER_TOO_SMALL,
        DSR_ERR_BAD_GUARD,
        DSR_ERR_MODEL_TRUNCATED,
        DSR_ERR_MODEL_BAD_MAGIC,
        DSR_ERR_MODEL_UNSUPPORTED,
        DSR_ERR_MODEL_CHECKSUM,
        DSR_ERR_MODEL_CORRUPT,
        DSR_ERR_MODEL_TOO_LARGE,
        DSR_ERR_MODEL_NON_FINITE_WEIGHT,
        DSR_ERR_MODEL_UNALIGNED,
        DSR_ERR_WEIGHTS_BUFFER_TOO_SMALL,
        DSR_ERR_MODEL_INVALID,
    ];
    let unknown = error_text(-1);
    for c in codes {
        // SAFETY: static NUL-terminated strings.
        let m = unsafe { CStr::from_ptr(dsr_error_message(c)) };
        assert!(!m.is_empty() && m != unknown, "code {c}");
    }
    let mut texts: Vec<_> = codes
        .iter()
        .map(|&c| format!("{:?}", error_text(c)))
        .collect();
    texts.sort();
    texts.dedup();
    assert_eq!(texts.len(), codes.len(), "messages are distinct");
    // SAFETY: as above.
    let f = unsafe { CStr::from_ptr(dsr_fallback_message(DSR_FALLBACK_OUT_OF_RANGE)) };
    assert!(f.to_str().unwrap().contains("range"));
}

fn v2_student_bytes() -> Vec<u8> {
    random_model_bytes(&Architecture::student().with_action_set(ActionSet::V2), 5).unwrap()
}

/// `dsr_decide_q` into a buffer of `q_len` floats prefilled with 7.
fn decide_q(
    l: &Loaded,
    own: &DsrOwnState,
    ents: &[DsrEntity],
    q_len: usize,
) -> (i32, DsrDecision, Vec<f32>) {
    let mut out = DsrDecision {
        action: 99,
        fallback: 99,
        q: [7.0; DSR_N_ACTIONS],
    };
    let mut q = vec![7.0f32; q_len];
    let ptr_ents = if ents.is_empty() {
        ptr::null()
    } else {
        ents.as_ptr()
    };
    // SAFETY: live model and scratch, valid inputs, `q` holds `q_len` floats.
    let code = unsafe {
        dsr_decide_q(
            l.model,
            l.scratch,
            own,
            ptr_ents,
            ents.len(),
            &mut out,
            q.as_mut_ptr(),
            q_len,
        )
    };
    (code, out, q)
}

#[test]
fn a_set_2_model_gives_17_q_values_through_decide_q() {
    let bytes = v2_student_bytes();
    let l = load_in_place(&bytes);
    // SAFETY: live model; NULL is allowed.
    unsafe {
        assert_eq!(dsr_model_n_actions(l.model), 17);
        assert_eq!(dsr_model_n_actions(ptr::null()), 0);
        assert_eq!(dsr_model_param_count(l.model), 4057 + 8 * 33);
    }
    let reference = Model::from_bytes_owned(&bytes).unwrap();
    let mut scratch = Scratch::new();
    let bits = |q: &[f32]| q.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut half_speed = 0;
    for i in 0..N_CASES {
        let (own, ents) = c_entities(i);
        let want = reference.decide(&case(i).observation(), &mut scratch);
        let (code, d, q) = decide_q(&l, &own, &ents, DSR_MAX_ACTIONS + 2);
        assert_eq!(code, DSR_OK, "case {i}");
        assert_eq!(d.action as usize, want.action.index(), "case {i}");
        assert_eq!(d.fallback, status::fallback_code(want.fallback), "case {i}");
        assert_eq!(bits(&q[..17]), bits(want.q_values()), "case {i}");
        // Past the model's count the buffer is the caller's, untouched.
        assert_eq!(&q[17..], [7.0, 7.0]);
        // The fixed-size decision carries actions 0 to 8, and `dsr_decide` agrees with it.
        assert_eq!(bits(&d.q), bits(&want.q_values()[..9]), "case {i}");
        let (code, plain) = decide(&l, &own, &ents);
        assert_eq!((code, plain), (DSR_OK, d), "case {i}");
        half_speed += usize::from(d.action >= 9);
    }
    assert!(half_speed > 0, "no case chose a half-speed action");
    // 16 floats cannot hold 17: an error, and nothing written.
    let (own, ents) = c_entities(3);
    let (code, d, q) = decide_q(&l, &own, &ents, 16);
    assert_eq!(code, DSR_ERR_Q_BUFFER_TOO_SMALL);
    assert_eq!((d.action, d.fallback), (99, 99));
    assert!(q.iter().all(|&x| x == 7.0));
}

#[test]
fn decide_q_on_a_set_1_model_is_decide_with_its_nine_q_values() {
    let bytes = student_bytes();
    let l = load_in_place(&bytes);
    // SAFETY: live model.
    assert_eq!(unsafe { dsr_model_n_actions(l.model) }, 9);
    for i in 0..N_CASES {
        let (own, ents) = c_entities(i);
        let (code, d, q) = decide_q(&l, &own, &ents, 9);
        assert_eq!(code, DSR_OK, "case {i}");
        let (_, plain) = decide(&l, &own, &ents);
        assert_eq!(d, plain, "case {i}");
        assert_eq!(q, plain.q, "case {i}");
    }
    let (own, ents) = c_entities(2);
    assert_eq!(decide_q(&l, &own, &ents, 8).0, DSR_ERR_Q_BUFFER_TOO_SMALL);
    let (code, _, q) = decide_q(&l, &own, &ents, DSR_MAX_ACTIONS);
    assert_eq!(code, DSR_OK);
    assert!(q[9..].iter().all(|&x| x == 7.0));
    // Argument errors as `dsr_decide`'s, and a NULL or misaligned buffer.
    let mut out = DsrDecision {
        action: 99,
        fallback: 99,
        q: [7.0; DSR_N_ACTIONS],
    };
    let mut buf = [0u32; DSR_MAX_ACTIONS + 1];
    let misaligned = buf.as_mut_ptr().cast::<u8>().wrapping_add(1).cast::<f32>();
    // SAFETY: every pointer valid or NULL, none dereferenced when the call fails.
    unsafe {
        let n = ents.len();
        let e = ents.as_ptr();
        let q = buf.as_mut_ptr().cast::<f32>();
        assert_eq!(
            dsr_decide_q(l.model, l.scratch, &own, e, n, &mut out, ptr::null_mut(), 9),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide_q(ptr::null(), l.scratch, &own, e, n, &mut out, q, 9),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide_q(l.model, l.scratch, &own, e, n, ptr::null_mut(), q, 9),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide_q(l.model, ptr::null_mut(), &own, e, n, &mut out, q, 9),
            DSR_ERR_NULL_POINTER
        );
        assert_eq!(
            dsr_decide_q(l.model, l.scratch, &own, e, n, &mut out, misaligned, 9),
            DSR_ERR_STORAGE_MISALIGNED
        );
        let many = DSR_MAX_INPUT_ENTITIES + 1;
        assert_eq!(
            dsr_decide_q(l.model, l.scratch, &own, e, many, &mut out, q, 9),
            DSR_ERR_TOO_MANY_ENTITIES
        );
    }
    assert_eq!((out.action, out.fallback), (99, 99));
}

#[test]
fn model_check_names_set_2_and_action_set_corruption_has_its_code() {
    let bytes = v2_student_bytes();
    let mut msg = [0 as c_char; 128];
    let (store, off) = placed(&bytes, 0);
    // SAFETY: valid buffers.
    let code = unsafe {
        dsr_model_check(
            bytes_at(&store, off),
            bytes.len(),
            msg.as_mut_ptr(),
            msg.len(),
        )
    };
    assert_eq!(code, DSR_OK);
    // SAFETY: NUL-terminated by contract.
    let text = unsafe { CStr::from_ptr(msg.as_ptr()) }.to_str().unwrap();
    assert_eq!(
        text,
        "ok: 4321 parameters, d_model 16, action set 2 (17 actions)"
    );
    // The spec's action set version is file byte 29, n_actions byte 27 (docs/FORMAT.md).
    let with = |at: usize, v: u8| {
        let mut b = bytes.clone();
        b[at] = v;
        let crc = dsrnet_runtime::format::HEADER_LEN;
        let sum = crc32fast_free(&b[crc..]);
        b[16..20].copy_from_slice(&sum.to_le_bytes());
        b
    };
    assert_eq!(load_code(&with(29, 3)), DSR_ERR_MODEL_UNSUPPORTED);
    assert_eq!(load_code(&with(29, 1)), DSR_ERR_MODEL_CORRUPT);
    assert_eq!(load_code(&with(27, 9)), DSR_ERR_MODEL_CORRUPT);
    assert_eq!(load_code(&with(29, 2)), DSR_OK);
}

/// CRC-32 (IEEE, reflected 0xEDB88320), bit by bit: the dev-dependencies have no crc crate.
fn crc32fast_free(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// `dsr_decide_guarded` with `guard`, into a decision and a policy action prefilled with 99.
fn decide_guarded(
    l: &Loaded,
    guard: &DsrGuard,
    own: &DsrOwnState,
    ents: &[DsrEntity],
) -> (i32, DsrDecision, u32) {
    let mut out = DsrDecision {
        action: 99,
        fallback: 99,
        q: [7.0; DSR_N_ACTIONS],
    };
    let mut policy = 99u32;
    let ptr_ents = if ents.is_empty() {
        ptr::null()
    } else {
        ents.as_ptr()
    };
    // SAFETY: live model and scratch, valid inputs and outputs.
    let code = unsafe {
        dsr_decide_guarded(
            l.model,
            l.scratch,
            guard,
            own,
            ptr_ents,
            ents.len(),
            &mut out,
            &mut policy,
        )
    };
    (code, out, policy)
}

#[test]
fn the_pathway_v1_guard_is_the_runtime_s() {
    let g = dsr_guard_pathway_v1();
    assert_eq!(BoundaryGuard::from(g), BoundaryGuard::PATHWAY_V1);
    assert_eq!(
        (g.v_max_mps, g.a_max_mps2, g.dt_s, g.margin_m),
        (2.0, 4.0, 0.1, 0.05)
    );
    assert_eq!(BoundaryGuard::from(g).validate(), Ok(()));
}

/// On every case of the fixed set and for both action sets, the guarded decision is the
/// runtime's decision with `BoundaryGuard::choose`'s action, and the policy's action and
/// Q-values are `dsr_decide`'s.
#[test]
fn guarded_decisions_equal_the_runtime_s_guard_on_the_whole_fixed_set() {
    let guard = dsr_guard_pathway_v1();
    let mut overridden = 0;
    let mut kept = 0;
    for bytes in [student_bytes(), v2_student_bytes()] {
        let l = load_in_place(&bytes);
        let reference = Model::from_bytes_owned(&bytes).unwrap();
        let mut scratch = Scratch::new();
        for i in 0..N_CASES {
            let (own, ents) = c_entities(i);
            let c = case(i);
            let want = reference.decide(&c.observation(), &mut scratch);
            let chosen = BoundaryGuard::PATHWAY_V1.choose(&want, &c.own);
            let (code, d, policy) = decide_guarded(&l, &guard, &own, &ents);
            assert_eq!(code, DSR_OK, "case {i}");
            assert_eq!(d.action as usize, chosen.action.index(), "case {i}");
            assert_eq!(policy as usize, want.action.index(), "case {i}");
            let (code, plain) = decide(&l, &own, &ents);
            assert_eq!(code, DSR_OK);
            assert_eq!(plain.action, policy, "case {i}");
            assert_eq!(
                DsrDecision {
                    action: plain.action,
                    ..d
                },
                plain,
                "case {i}: fallback and Q-values are the policy's"
            );
            assert_eq!(chosen.overridden, d.action != policy, "case {i}");
            overridden += usize::from(chosen.overridden);
            kept += usize::from(!chosen.overridden);
            // Without the policy action: the same decision.
            let mut alone = DsrDecision {
                action: 99,
                fallback: 99,
                q: [7.0; DSR_N_ACTIONS],
            };
            // SAFETY: as in `decide_guarded`; a NULL policy action is allowed.
            let code = unsafe {
                dsr_decide_guarded(
                    l.model,
                    l.scratch,
                    &guard,
                    &own,
                    ents.as_ptr(),
                    ents.len(),
                    &mut alone,
                    ptr::null_mut(),
                )
            };
            assert_eq!((code, alone), (DSR_OK, d), "case {i}");
        }
    }
    assert!(
        overridden > 0 && kept > 0,
        "{overridden} overridden, {kept} kept"
    );
}

#[test]
fn an_invalid_guard_is_reported_and_nothing_is_written() {
    let l = load_in_place(&student_bytes());
    let (own, ents) = c_entities(3);
    let good = dsr_guard_pathway_v1();
    let bad = [
        DsrGuard { dt_s: 0.0, ..good },
        DsrGuard {
            v_max_mps: -2.0,
            ..good
        },
        DsrGuard {
            a_max_mps2: f32::INFINITY,
            ..good
        },
        DsrGuard {
            margin_m: f32::NAN,
            ..good
        },
        DsrGuard {
            margin_m: -0.01,
            ..good
        },
        // 2 / (1e-4 * 0.1) = 200,000 braking steps.
        DsrGuard {
            a_max_mps2: 1e-4,
            ..good
        },
    ];
    for g in bad {
        let (code, d, policy) = decide_guarded(&l, &g, &own, &ents);
        assert_eq!(code, DSR_ERR_BAD_GUARD, "{g:?}");
        assert_eq!((d.action, d.fallback, d.q), (99, 99, [7.0; DSR_N_ACTIONS]));
        assert_eq!(policy, 99);
    }
    // A zero margin is valid.
    let zero = DsrGuard {
        margin_m: 0.0,
        ..good
    };
    assert_eq!(decide_guarded(&l, &zero, &own, &ents).0, DSR_OK);
    // `dsr_decide`'s argument errors come through, also writing nothing.
    let mut wrong_kind = ents.clone();
    wrong_kind[0].kind = 9;
    let (code, d, policy) = decide_guarded(&l, &good, &own, &wrong_kind);
    assert_eq!((code, d.action, policy), (DSR_ERR_BAD_ENTITY_KIND, 99, 99));
    // A NaN own state is not an error: the hover fallback, kept by the guard.
    let mut nan_own = own;
    nan_own.wall_clearance_m[2] = f32::NAN;
    let (code, d, policy) = decide_guarded(&l, &good, &nan_own, &ents);
    assert_eq!(code, DSR_OK);
    assert_eq!(
        (d.action, d.fallback, policy),
        (0, DSR_FALLBACK_NON_FINITE_OWN_STATE, 0)
    );
}

#[test]
fn guarded_decide_reports_null_pointers_and_writes_nothing() {
    let l = load_in_place(&student_bytes());
    let (own, ents) = c_entities(3);
    let g = dsr_guard_pathway_v1();
    let mut out = DsrDecision {
        action: 99,
        fallback: 99,
        q: [7.0; DSR_N_ACTIONS],
    };
    let before = out;
    let mut policy = 99u32;
    let (e, n) = (ents.as_ptr(), ents.len());
    // SAFETY: every pointer valid or NULL, none dereferenced when the call fails.
    unsafe {
        let calls = [
            dsr_decide_guarded(
                ptr::null(),
                l.scratch,
                &g,
                &own,
                e,
                n,
                &mut out,
                &mut policy,
            ),
            dsr_decide_guarded(
                l.model,
                ptr::null_mut(),
                &g,
                &own,
                e,
                n,
                &mut out,
                &mut policy,
            ),
            dsr_decide_guarded(
                l.model,
                l.scratch,
                ptr::null(),
                &own,
                e,
                n,
                &mut out,
                &mut policy,
            ),
            dsr_decide_guarded(
                l.model,
                l.scratch,
                &g,
                ptr::null(),
                e,
                n,
                &mut out,
                &mut policy,
            ),
            dsr_decide_guarded(
                l.model,
                l.scratch,
                &g,
                &own,
                ptr::null(),
                1,
                &mut out,
                &mut policy,
            ),
            dsr_decide_guarded(
                l.model,
                l.scratch,
                &g,
                &own,
                e,
                n,
                ptr::null_mut(),
                &mut policy,
            ),
        ];
        for (k, code) in calls.into_iter().enumerate() {
            assert_eq!(code, DSR_ERR_NULL_POINTER, "NULL in position {k}");
        }
        // NULL comes before an invalid guard: the pointer is the first thing wrong.
        let bad = DsrGuard { dt_s: 0.0, ..g };
        assert_eq!(
            dsr_decide_guarded(
                l.model,
                l.scratch,
                &bad,
                &own,
                e,
                n,
                ptr::null_mut(),
                &mut policy
            ),
            DSR_ERR_NULL_POINTER
        );
        let many = DSR_MAX_INPUT_ENTITIES + 1;
        assert_eq!(
            dsr_decide_guarded(l.model, l.scratch, &g, &own, e, many, &mut out, &mut policy),
            DSR_ERR_TOO_MANY_ENTITIES
        );
    }
    assert_eq!((out, policy), (before, 99));
    // A NULL entity list with n = 0 is a valid empty set.
    // SAFETY: as above.
    let code = unsafe {
        dsr_decide_guarded(
            l.model,
            l.scratch,
            &g,
            &own,
            ptr::null(),
            0,
            &mut out,
            &mut policy,
        )
    };
    assert_eq!(code, DSR_OK);
    assert_ne!(policy, 99);
}
