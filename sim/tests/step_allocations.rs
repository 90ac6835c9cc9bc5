//! A step of a warm environment allocates only the `StepOutcome` it returns (its `events`):
//! the buffers of the grid, the neighbour lists, the collision checks and sensing are reused,
//! and grow only now and then, when a step needs more room than any before.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use dsrnet_sim::baselines::{Orca, OrcaConfig};
use dsrnet_sim::{Controller, Env, ScenarioConfig};

/// Counts allocations (and reallocations) of this test binary.
struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn warm_steps_allocate_only_their_outcome() {
    for n in [8usize, 32, 128, 1024] {
        let mut env = Env::new(ScenarioConfig::pathway_v1(), n).unwrap();
        env.reset(1_000_000);
        let mut orca = Orca::new(OrcaConfig::default());
        let mut cmds = vec![[0.0f32; 3]; n];
        let mut per_step = Vec::new();
        for step in 0..120 {
            orca.commands(&env, &mut cmds);
            let before = ALLOCATIONS.load(Ordering::Relaxed);
            let out = env.step_velocities(&cmds);
            per_step.push(ALLOCATIONS.load(Ordering::Relaxed) - before);
            drop(out);
            if env.is_done() || step == 119 {
                break;
            }
        }
        let warm = &per_step[10..];
        let total: usize = warm.iter().sum();
        assert!(
            warm.iter().all(|&a| a >= 1) && total <= warm.len() + warm.len() / 10,
            "N = {n}: allocations per step {per_step:?}"
        );
    }
}
