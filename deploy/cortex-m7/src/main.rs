//! Cortex-M7 flight-controller firmware for the golden-decision check.
//!
//! Boots on QEMU's `mps2-an500` (Cortex-M7, thumbv7em-none-eabihf), loads the student
//! policy embedded in flash **in place** (no copy, no heap), decides on the fixed observation
//! set of `dsrnet-deploy-fixtures`, and prints over semihosting:
//!
//! ```text
//! model <file bytes> params <n> in_place <true|false>
//! out <case> <input hash> <action> <fallback> <q bits> ..   (one line per case)
//! stack_high_water_bytes load <n> decide <n> room <n>
//! sizes_bytes model <n> scratch <n> case <n> outcomes <n>
//! systick_ticks_per_decide min <n> max <n> total <n> cases <n>
//! systick_calibration instructions <n> ticks <n>
//! done
//! ```
//!
//! then leaves QEMU through the semihosting exit call (status 0, or 1 on any failure).
//! `.ci/deploy.sh` compares the `out` lines with the host's golden file.
#![no_std]
#![no_main]
#![deny(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

mod stack;

use core::fmt::Write;

use core::mem::size_of;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hio};

use dsrnet_deploy_fixtures::{case, fallback_code, input_hash, write_decision_line, Case, N_CASES};
use dsrnet_runtime::{ActionSet, LoadError, Model, StudentScratch};

/// Byte wrapper that gives the embedded `.dsr` file the alignment in-place loading needs
/// (the format pads the tensor data to a multiple of 16 from the file start).
#[repr(C, align(16))]
struct Aligned<Bytes: ?Sized> {
    bytes: Bytes,
}

/// The policy, in flash (`.rodata`). The path is given at build time by `DSRNET_MODEL`.
static MODEL: &Aligned<[u8]> = &Aligned {
    bytes: *include_bytes!(env!("DSRNET_MODEL")),
};

/// Q-values kept per case: those of an action-set-1 model, the shipped student's. Sized for
/// it like the scratch (64 cases of set 2's 17 would take 2 KiB more RAM); a model of
/// another set is refused at load.
const Q_KEPT: usize = ActionSet::V1.len();

/// One decision, kept until printing so that printing does not count in the stack figure.
#[derive(Clone, Copy)]
struct Outcome {
    input_hash: u32,
    action_index: u8,
    fallback_code: u8,
    q: [f32; Q_KEPT],
}

const NO_OUTCOME: Outcome = Outcome {
    input_hash: 0,
    action_index: 0,
    fallback_code: 0,
    q: [0.0; Q_KEPT],
};

#[entry]
fn main() -> ! {
    let ok = run().is_ok();
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    // Only reached when no debugger is attached to take the exit.
    loop {
        cortex_m::asm::wfi();
    }
}

fn run() -> Result<(), ()> {
    let mut out = hio::hstdout()?;
    // Statics (`.bss`), not stack: the working memory and the results are sized at link time.
    // Sized for the reference student (d_model 16, MLP 32): ~3.5 KiB instead of ~23 KiB.
    let scratch: &'static mut StudentScratch =
        cortex_m::singleton!(: StudentScratch = StudentScratch::zeroed()).ok_or(())?;
    let outcomes: &'static mut [Outcome; N_CASES] =
        cortex_m::singleton!(: [Outcome; N_CASES] = [NO_OUTCOME; N_CASES]).ok_or(())?;

    stack::paint();
    let loaded = load();
    let load_high_water = stack::high_water_bytes();
    let model = match loaded {
        Ok(Some(m)) => m,
        Ok(None) => return Err(()),
        Err(e) => {
            // The error says what was expected and what was found.
            let _ = writeln!(out, "load error: {e}");
            return Err(());
        }
    };
    // Checked once here: a model too large for the scratch would only ever hover.
    if !model.fits(
        StudentScratch::D_MODEL_CAPACITY,
        StudentScratch::HIDDEN_CAPACITY,
    ) {
        let _ = writeln!(
            out,
            "load error: the model does not fit StudentScratch (d_model <= {}, MLP width <= {})",
            StudentScratch::D_MODEL_CAPACITY,
            StudentScratch::HIDDEN_CAPACITY
        );
        return Err(());
    }
    if model.action_set() != ActionSet::V1 {
        let _ = writeln!(
            out,
            "load error: expected a model of action set 1 ({Q_KEPT} actions, what this firmware keeps), found action set {}",
            model.action_set()
        );
        return Err(());
    }
    writeln!(
        out,
        "model {} params {} in_place {}",
        MODEL.bytes.len(),
        model.param_count(),
        model.is_in_place()
    )
    .map_err(|_| ())?;

    let mut core = cortex_m::Peripherals::take().ok_or(())?;
    start_tick_counter(&mut core.SYST);

    stack::paint();
    let ticks = decide_all(&model, scratch, outcomes);
    let decide_high_water = stack::high_water_bytes();

    for (i, o) in outcomes.iter().enumerate() {
        write_decision_line(
            &mut out,
            i,
            o.input_hash,
            usize::from(o.action_index),
            o.fallback_code,
            &o.q,
        )
        .map_err(|_| ())?;
    }
    writeln!(
        out,
        "stack_high_water_bytes load {load_high_water} decide {decide_high_water} room {}",
        stack::stack_room_bytes()
    )
    .map_err(|_| ())?;
    writeln!(
        out,
        "sizes_bytes model {} scratch {} case {} outcomes {}",
        size_of::<Model<'static>>(),
        size_of::<StudentScratch>(),
        size_of::<Case>(),
        size_of::<[Outcome; N_CASES]>()
    )
    .map_err(|_| ())?;
    // SysTick runs on the 25 MHz board clock; under `qemu-system-arm -icount shift=0` QEMU's
    // virtual time advances 1 ns per guest instruction, so one tick is ~40 instructions.
    // Instructions, not cycles: QEMU models no pipeline, cache or flash wait state.
    writeln!(
        out,
        "systick_ticks_per_decide min {} max {} total {} cases {N_CASES}",
        ticks.min, ticks.max, ticks.total
    )
    .map_err(|_| ())?;
    // Calibration: `asm::delay(n)` runs exactly 2n + 2 instructions (a `subs`/`bne` loop).
    let t0 = SYST::get_current();
    cortex_m::asm::delay(CALIBRATION_LOOPS);
    let calibration_ticks = ticks_between(t0, SYST::get_current());
    writeln!(
        out,
        "systick_calibration instructions {} ticks {calibration_ticks}",
        2 * CALIBRATION_LOOPS + 2
    )
    .map_err(|_| ())?;
    writeln!(out, "done").map_err(|_| ())
}

/// Iterations of the calibration loop (well inside one 24-bit SysTick period).
const CALIBRATION_LOOPS: u32 = 100_000;

/// Free-running SysTick on the processor clock, counting down from its 24-bit maximum.
fn start_tick_counter(syst: &mut cortex_m::peripheral::SYST) {
    syst.disable_interrupt();
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(SYST_RELOAD);
    syst.clear_current();
    syst.enable_counter();
}

/// SysTick's largest reload value (24 bits).
const SYST_RELOAD: u32 = 0x00FF_FFFF;

/// Ticks elapsed between two SysTick readings (it counts down and wraps at 24 bits; one
/// decision is far shorter than a wrap).
fn ticks_between(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & SYST_RELOAD
}

/// SysTick ticks per decision over the fixed set.
#[derive(Clone, Copy)]
struct Ticks {
    min: u32,
    max: u32,
    total: u32,
}

/// Validates the embedded file and maps its weights in place (no copy: they stay in flash).
/// Not inlined, so its temporaries are measured as the load's stack, not the decisions'.
///
/// The model goes to a static (`.bss`) rather than `run`'s frame: the load's temporaries are
/// popped with this frame, and the control loop's stack no longer carries the 1.5 KiB
/// `Model` value (plus the `Result` it arrived in). `None` only if called twice.
#[inline(never)]
fn load() -> Result<Option<&'static Model<'static>>, LoadError> {
    let model = Model::from_bytes(&MODEL.bytes)?;
    Ok(cortex_m::singleton!(: Model<'static> = model).map(|m| &*m))
}

/// Decides on every case of the fixed set; the part whose stack use is reported. Returns the
/// SysTick ticks each `decide` call took (case generation and hashing excluded).
#[inline(never)]
fn decide_all(
    model: &Model<'_>,
    scratch: &mut StudentScratch,
    outcomes: &mut [Outcome; N_CASES],
) -> Ticks {
    let mut ticks = Ticks {
        min: u32::MAX,
        max: 0,
        total: 0,
    };
    for (i, slot) in outcomes.iter_mut().enumerate() {
        let c = case(i);
        let obs = c.observation();
        let t0 = SYST::get_current();
        let d = model.decide(&obs, scratch);
        let dt = ticks_between(t0, SYST::get_current());
        ticks.min = ticks.min.min(dt);
        ticks.max = ticks.max.max(dt);
        ticks.total = ticks.total.wrapping_add(dt);
        *slot = Outcome {
            input_hash: input_hash(&obs),
            action_index: d.action.index() as u8,
            fallback_code: fallback_code(d.fallback),
            // Set 1's nine: the only set `run` lets through.
            q: first_q(&d.q),
        };
    }
    ticks
}

/// The first [`Q_KEPT`] Q-values of a decision.
fn first_q(q: &[f32]) -> [f32; Q_KEPT] {
    let mut kept = [0.0; Q_KEPT];
    for (k, v) in kept.iter_mut().zip(q) {
        *k = *v;
    }
    kept
}

/// A fault ends the run at once with a failure status instead of hanging until the timeout.
#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    if let Ok(mut out) = hio::hstderr() {
        let _ = writeln!(out, "hard fault at pc {:#010x}", frame.pc());
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    if let Ok(mut out) = hio::hstderr() {
        let _ = writeln!(out, "panic: {info}");
    }
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
