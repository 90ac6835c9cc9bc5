//! The C-layout types of the ABI, their conversions, and compile-time storage maxima.

use core::fmt::{self, Write};

use dsrnet_runtime::{
    ActionSet, BoundaryGuard, Entity, EntityKind, LoadError, OwnState, MAX_ACTIONS,
};

use crate::{DsrModel, DsrScratch};

/// Version of the C ABI (see `dsr_abi_version`).
pub const DSR_ABI_VERSION: u32 = 1;
/// Length of `DsrDecision::q`: the Q-values of actions 0 to 8, which are all of an
/// action-set-1 model's (9 actions, every shipped model) and the hover and full-speed ones
/// of an action-set-2 model's. `dsr_decide_q` gives every Q-value of either set.
pub const DSR_N_ACTIONS: usize = 9;
/// Most actions of any model (action set 2: hover, eight directions at full speed, the same
/// eight at half speed); `dsr_model_n_actions()` is a loaded model's own count.
pub const DSR_MAX_ACTIONS: usize = 17;
/// Most entities one `dsr_decide` call accepts. The runtime keeps the nearest 8 UAVs and 8
/// obstacles of them; pre-filter larger sets (e.g. by distance) before the call.
pub const DSR_MAX_INPUT_ENTITIES: usize = 64;
/// `DsrEntity::kind` of another UAV of the swarm.
pub const DSR_KIND_UAV: u32 = 0;
/// `DsrEntity::kind` of an obstacle (moving ball, nearest point of a pillar).
pub const DSR_KIND_OBSTACLE: u32 = 1;
/// Upper bound of `dsr_model_size()` on every target, for static buffers.
pub const DSR_MODEL_STORAGE_BYTES: usize = 4096;
/// Upper bound of `dsr_scratch_size()` on every target, for static buffers.
pub const DSR_SCRATCH_STORAGE_BYTES: usize = 32768;
/// Upper bound of `dsr_model_align()` and `dsr_scratch_align()`.
pub const DSR_STORAGE_ALIGN: usize = 16;

// The header's numbers must be the runtime's: a mismatch fails the build, not the flight.
const _: () = assert!(DSR_N_ACTIONS == ActionSet::V1.len());
const _: () = assert!(DSR_MAX_ACTIONS == MAX_ACTIONS);
const _: () = assert!(core::mem::size_of::<DsrModel>() <= DSR_MODEL_STORAGE_BYTES);
const _: () = assert!(core::mem::size_of::<DsrScratch>() <= DSR_SCRATCH_STORAGE_BYTES);
const _: () = assert!(core::mem::align_of::<DsrModel>() <= DSR_STORAGE_ALIGN);
const _: () = assert!(core::mem::align_of::<DsrScratch>() <= DSR_STORAGE_ALIGN);
const _: () = assert!(EntityKind::Uav.index() == DSR_KIND_UAV as usize);
const _: () = assert!(EntityKind::Obstacle.index() == DSR_KIND_OBSTACLE as usize);

/// The observing UAV's own state (world frame: x east, y north, z up; metres, m/s).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DsrOwnState {
    /// Own velocity, m/s.
    pub vel_mps: [f32; 3],
    /// Goal position minus own position, m.
    pub goal_rel_m: [f32; 3],
    /// Free distance to the flight box's faces `[x_lo, x_hi, y_lo, y_hi, z_lo, z_hi]`, m.
    pub wall_clearance_m: [f32; 6],
    /// Own bounding-sphere radius, m.
    pub radius_m: f32,
}

/// One sensed entity, relative to the observer.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DsrEntity {
    /// `DSR_KIND_UAV` or `DSR_KIND_OBSTACLE`.
    pub kind: u32,
    /// Entity centre minus observer centre, m.
    pub rel_pos_m: [f32; 3],
    /// Entity velocity minus observer velocity, m/s.
    pub rel_vel_mps: [f32; 3],
    /// Entity bounding-sphere radius, m.
    pub radius_m: f32,
}

/// What the policy decided.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DsrDecision {
    /// Action index (0 = hover, 1 = forward, .., 8 = backward; with an action-set-2 model
    /// also 9 to 16, the same eight directions at half speed; see the runtime's `Action`).
    pub action: u32,
    /// `DSR_FALLBACK_NONE`, or why the safe hover action was returned instead.
    pub fallback: u32,
    /// Q-values of actions 0 to 8 (all zero when the input was rejected): every action of
    /// an action-set-1 model; `dsr_decide_q` gives a set-2 model's other eight.
    pub q: [f32; DSR_N_ACTIONS],
}

/// The boundary guard's parameters (the runtime's `BoundaryGuard`): the UAV dynamics it
/// plans with and the clearance it keeps. `dsr_guard_pathway_v1()` gives pathway-v1's.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DsrGuard {
    /// Speed limit, m/s: the speed of the velocity commands, and the cap on the velocity after
    /// each step. Finite and > 0.
    pub v_max_mps: f32,
    /// Acceleration limit the velocity tracks the command under, m/s². Finite and > 0.
    pub a_max_mps2: f32,
    /// Decision and integration step, s. Finite and > 0; `v_max_mps / (a_max_mps2 * dt_s)`
    /// (the braking steps) at most 1024.
    pub dt_s: f32,
    /// Clearance kept beyond the UAV radius at the end of braking, m. Finite and >= 0.
    pub margin_m: f32,
}

impl From<DsrGuard> for BoundaryGuard {
    fn from(g: DsrGuard) -> Self {
        BoundaryGuard {
            v_max_mps: g.v_max_mps,
            a_max_mps2: g.a_max_mps2,
            dt_s: g.dt_s,
            margin_m: g.margin_m,
        }
    }
}

impl From<BoundaryGuard> for DsrGuard {
    fn from(g: BoundaryGuard) -> Self {
        DsrGuard {
            v_max_mps: g.v_max_mps,
            a_max_mps2: g.a_max_mps2,
            dt_s: g.dt_s,
            margin_m: g.margin_m,
        }
    }
}

impl From<DsrOwnState> for OwnState {
    fn from(o: DsrOwnState) -> Self {
        OwnState {
            vel_mps: o.vel_mps,
            goal_rel_m: o.goal_rel_m,
            wall_clearance_m: o.wall_clearance_m,
            radius_m: o.radius_m,
        }
    }
}

impl DsrEntity {
    /// The runtime's entity, or `None` for an unknown kind.
    pub fn to_entity(&self) -> Option<Entity> {
        let kind = match self.kind {
            DSR_KIND_UAV => EntityKind::Uav,
            DSR_KIND_OBSTACLE => EntityKind::Obstacle,
            _ => return None,
        };
        Some(Entity {
            kind,
            rel_pos_m: self.rel_pos_m,
            rel_vel_mps: self.rel_vel_mps,
            radius_m: self.radius_m,
        })
    }
}

/// Fixed-capacity text for `dsr_model_check`; writes past the end are cut, not an error.
pub(crate) struct CText {
    buf: [u8; 256],
    len: usize,
}

impl CText {
    pub(crate) fn new() -> Self {
        CText {
            buf: [0; 256],
            len: 0,
        }
    }

    pub(crate) fn ok_report(&mut self, params: usize, d_model: usize, actions: ActionSet) {
        let _ = write!(self, "ok: {params} parameters, d_model {d_model}");
        // Only set 2 is named, so a set-1 model's report reads as it always did.
        if actions != ActionSet::V1 {
            let _ = write!(
                self,
                ", action set {} ({} actions)",
                actions.version(),
                actions.len()
            );
        }
    }

    pub(crate) fn error_report(&mut self, e: &LoadError) {
        let _ = write!(self, "{e}");
    }

    /// Copies the text into `out`, cut to fit, always NUL-terminated (`out` non-empty).
    pub(crate) fn copy_nul_terminated(&self, out: &mut [u8]) {
        let n = self.len.min(out.len().saturating_sub(1));
        for (d, s) in out.iter_mut().zip(self.buf.iter().take(n)) {
            *d = *s;
        }
        if let Some(end) = out.get_mut(n) {
            *end = 0;
        }
    }
}

impl Write for CText {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for &b in s.as_bytes() {
            // Keep the last byte for the NUL; interior NULs would cut the C string early.
            if self.len + 1 >= self.buf.len() {
                break;
            }
            if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = if b == 0 { b'?' } else { b };
                self.len += 1;
            }
        }
        Ok(())
    }
}
