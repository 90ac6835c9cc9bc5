//! Cortex-M7 flight-controller firmware for the golden-decision check.
//!
//! Boots on QEMU's `mps2-an500` (Cortex-M7, thumbv7em-none-eabihf), loads the student
//! policy embedded in flash **in place** (no copy, no heap), decides on the fixed observation
//! set of `dsrnet-deploy-fixtures`, runs the boundary guard of the fixtures
//! ([`dsrnet_deploy_fixtures::GUARD`]) on each decision, and prints over semihosting:
//!
//! ```text
//! model <file bytes> params <n> in_place <true|false> actions <9|17>
//! out <case> <input hash> <action> <fallback> <q bits> ..   (per case; a Q-value per action)
//! guard <case> <guarded action> <overridden 0|1>              (per case, after its out line)
//! stack_high_water_bytes load <n> decide <n> room <n>
//! sizes_bytes model <n> scratch <n> case <n> decision <n>
//! systick_ticks_per_decide min <n> max <n> total <n> cases <n>
//! systick_ticks_per_guard min <n> max <n> total <n> cases <n>
//! systick_calibration instructions <n> ticks <n>
//! done
//! ```
//!
//! then leaves QEMU through the semihosting exit call (status 0, or 1 on any failure).
//! `.ci/deploy.sh` compares the `out` and `guard` lines with the host's golden file. Models of
//! action set 1 (9 actions) and set 2 (17) are both accepted; each line carries the model's
//! own count.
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

use dsrnet_deploy_fixtures::{
    case, fallback_code, input_hash, write_decision_line, write_guard_line, Case, GUARD, N_CASES,
};
use dsrnet_runtime::{Decision, Guarded, LoadError, Model, StudentScratch};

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
    // A static (`.bss`), not stack: the working memory is sized at link time. Sized for the
    // reference student (d_model 16, MLP 32): ~3.5 KiB instead of ~23 KiB.
    let scratch: &'static mut StudentScratch =
        cortex_m::singleton!(: StudentScratch = StudentScratch::zeroed()).ok_or(())?;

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
    write_model_line(&mut out, model)?;
    // `GUARD` is a constant and valid; checked anyway, as a flight stack would check its own.
    if GUARD.validate().is_err() {
        let _ = writeln!(out, "guard error: invalid boundary guard");
        return Err(());
    }

    let mut core = cortex_m::Peripherals::take().ok_or(())?;
    start_tick_counter(&mut core.SYST);

    let (ticks, guard_ticks, decide_high_water) = decide_all(model, scratch, &mut out)?;
    writeln!(
        out,
        "stack_high_water_bytes load {load_high_water} decide {decide_high_water} room {}",
        stack::stack_room_bytes()
    )
    .map_err(|_| ())?;
    writeln!(
        out,
        "sizes_bytes model {} scratch {} case {} decision {}",
        size_of::<Model<'static>>(),
        size_of::<StudentScratch>(),
        size_of::<Case>(),
        size_of::<Decision>()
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
    writeln!(
        out,
        "systick_ticks_per_guard min {} max {} total {} cases {N_CASES}",
        guard_ticks.min, guard_ticks.max, guard_ticks.total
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

/// SysTick ticks per call over the fixed set.
#[derive(Clone, Copy)]
struct Ticks {
    min: u32,
    max: u32,
    total: u32,
}

impl Ticks {
    const NONE: Ticks = Ticks {
        min: u32::MAX,
        max: 0,
        total: 0,
    };

    fn add(&mut self, ticks: u32) {
        self.min = self.min.min(ticks);
        self.max = self.max.max(ticks);
        self.total = self.total.wrapping_add(ticks);
    }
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

/// Decides on every case of the fixed set, runs the guard on each decision, and prints each
/// case's decision and guard lines at once; returns the SysTick ticks each `decide` call
/// and each `choose` call took (case generation and hashing excluded) and the deepest stack
/// any case took to decide and guard, in bytes below the top of the stack.
///
/// No decision is kept for printing later: the RAM is then the same whatever the model's
/// action count (64 kept cases took 2,816 bytes of `.bss` at set 1's nine Q-values and would
/// take 4,864 at set 2's 17). Printing must still not count in the stack figure, so the stack
/// is painted afresh before each case, over what the previous line's printing used, and read
/// right after its decision. The deciding runs in [`decide_case`], a frame of its own below
/// this one, so that the margin `paint` leaves unpainted under its caller lies inside that
/// frame. With the deciding inlined here, the margin reached deeper than the deciding did and
/// still held what the previous line's printing wrote, and the figure overstated it.
#[inline(never)]
fn decide_all<W: Write>(
    model: &Model<'_>,
    scratch: &mut StudentScratch,
    out: &mut W,
) -> Result<(Ticks, Ticks, usize), ()> {
    let mut ticks = Ticks::NONE;
    let mut guard_ticks = Ticks::NONE;
    let mut high_water_bytes = 0;
    for i in 0..N_CASES {
        stack::paint();
        let decided = decide_case(model, scratch, i);
        high_water_bytes = high_water_bytes.max(stack::high_water_bytes());
        ticks.add(decided.ticks);
        guard_ticks.add(decided.guard_ticks);
        write_case_line(out, i, &decided)?;
    }
    Ok((ticks, guard_ticks, high_water_bytes))
}

/// One case's decision, the guard's choice for it, the hash of the inputs it was made on,
/// and the SysTick ticks the `decide` and the `choose` call took.
struct Decided {
    decision: Decision,
    guarded: Guarded,
    input_hash: u32,
    ticks: u32,
    guard_ticks: u32,
}

/// Builds case `case_index`, decides on it and guards the decision: the work whose stack
/// use is reported.
#[inline(never)]
fn decide_case(model: &Model<'_>, scratch: &mut StudentScratch, case_index: usize) -> Decided {
    let c = case(case_index);
    let obs = c.observation();
    let t0 = SYST::get_current();
    let decision = model.decide(&obs, scratch);
    let t1 = SYST::get_current();
    let guarded = GUARD.choose(&decision, &obs.own);
    let t2 = SYST::get_current();
    Decided {
        decision,
        guarded,
        input_hash: input_hash(&obs),
        ticks: ticks_between(t0, t1),
        guard_ticks: ticks_between(t1, t2),
    }
}

/// The `model` line. Not inlined: `param_count` builds the model's tensor table on the stack
/// (about 400 bytes), which inlined into `run` would sit in its frame under every measured
/// load and decision.
#[inline(never)]
fn write_model_line<W: Write>(out: &mut W, model: &Model<'_>) -> Result<(), ()> {
    writeln!(
        out,
        "model {} params {} in_place {} actions {}",
        MODEL.bytes.len(),
        model.param_count(),
        model.is_in_place(),
        model.action_set().len()
    )
    .map_err(|_| ())
}

/// One case's `out` and `guard` lines. Not inlined, so the formatting's temporaries stay
/// out of `decide_all`'s frame, which the decide stack figure includes.
#[inline(never)]
fn write_case_line<W: Write>(out: &mut W, case_index: usize, decided: &Decided) -> Result<(), ()> {
    let d = &decided.decision;
    write_decision_line(
        out,
        case_index,
        decided.input_hash,
        d.action.index(),
        fallback_code(d.fallback),
        // The model's own Q-values: 9 (set 1) or 17 (set 2), as in the golden file.
        d.q_values(),
    )
    .map_err(|_| ())?;
    let g = &decided.guarded;
    write_guard_line(out, case_index, g.action.index(), g.overridden).map_err(|_| ())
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
