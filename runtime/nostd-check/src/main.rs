//! Bare-metal link check for `dsrnet-runtime`: load a model in place and decide, with no std
//! and no allocator. Linking is the proof; the binary is never run.
#![no_std]
#![no_main]

use core::hint::black_box;
use core::panic::PanicInfo;

use dsrnet_runtime::{Entity, EntityKind, Model, Observation, OwnState, Scratch};

/// Model bytes as they would sit in flash: 4-byte aligned so the weights are used in place.
/// Empty here (the check only links); `black_box` keeps the compiler from folding the load
/// away, so `from_bytes` and `decide` are really linked.
#[repr(C, align(4))]
struct Flash<const N: usize>([u8; N]);

static MODEL: Flash<0> = Flash([]);

/// Working memory in RAM; a `static` would need a `Mutex`, the stack is simpler here.
fn control_step(model: &Model<'_>, scratch: &mut Scratch) -> u8 {
    let own = OwnState {
        vel_mps: [1.0, 0.0, 0.0],
        goal_rel_m: [20.0, 0.0, 0.5],
        wall_clearance_m: [3.0, 37.0, 6.0, 6.0, 2.0, 4.0],
        radius_m: 0.2,
    };
    let entities = [Entity {
        kind: EntityKind::Uav,
        rel_pos_m: [2.0, 0.3, 0.0],
        rel_vel_mps: [-2.0, 0.0, 0.0],
        radius_m: 0.2,
    }];
    let obs = Observation {
        own: black_box(own),
        entities: black_box(&entities[..]),
    };
    model.decide(&obs, scratch).action as u8
}

/// Entry point (`_start` is the linker's default entry, so nothing is garbage-collected).
#[no_mangle]
pub extern "C" fn _start() -> ! {
    let mut scratch = Scratch::new();
    loop {
        match Model::from_bytes(black_box(&MODEL.0[..])) {
            Ok(model) => {
                black_box(control_step(&model, &mut scratch));
            }
            Err(e) => {
                black_box(&e);
            }
        }
    }
}

#[panic_handler]
fn panic(_: &PanicInfo<'_>) -> ! {
    loop {}
}
