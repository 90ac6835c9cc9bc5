//! Golden-decision fixture for the deployment targets.
//!
//! The host (x86_64) decides on the fixed observation set of `dsrnet-deploy-fixtures` and
//! writes a *golden file*: every case's raw inputs (so a C program can rebuild them without
//! Rust), the host's decision line and the boundary guard's choice for that decision
//! ([`dsrnet_deploy_fixtures::GUARD`]). Every target then prints its own decision and guard
//! lines, and [`compare`] checks them against the golden ones.
//!
//! Golden file (text; every float is its IEEE-754 bit pattern in hex, so nothing is lost in
//! printing):
//!
//! ```text
//! dsrnet-golden 2
//! model_len <bytes> model_fnv1a <hex8> cases <n>
//! in <case> own <13 x hex8: vel_mps[3] goal_rel_m[3] wall_clearance_m[6] radius_m> n <count>
//! ent <kind: 0 uav, 1 obstacle> <7 x hex8: rel_pos_m[3] rel_vel_mps[3] radius_m>   (count lines)
//! out <case> <input hash> <action> <fallback> <A x hex8 q>   (A = the model's actions: 9 or 17)
//! guard <case> <guarded action> <overridden: 0 or 1>
//! ```
//!
//! The `guard` line (new in version 2; a version-1 file has none) is what
//! [`BoundaryGuard::choose`](dsrnet_runtime::BoundaryGuard::choose) with
//! [`GUARD`](dsrnet_deploy_fixtures::GUARD) (`BoundaryGuard::PATHWAY_V1`) flies for the
//! case's decision and own state, and whether that differs from the `out` line's action. The
//! `out` lines are exactly those of version 1.
//!
//! Q-values are compared **bit-exactly** by default: the runtime is plain Rust `f32`
//! arithmetic (Rust never contracts `a * b + c` into a fused multiply-add, and the
//! transcendental functions come from the pure-Rust `libm` crate), so every IEEE-754 target
//! must produce the same bits. A relative tolerance can be allowed for a platform that
//! breaks this (e.g. a C toolchain or a flush-to-zero FPU mode); actions, fallbacks and input
//! hashes must always match exactly, and so must the guard lines when the golden file has
//! them.
#![deny(missing_docs)]

use std::collections::BTreeMap;
use std::fmt::{self, Write as _};

use dsrnet_deploy_fixtures::{
    case, fallback_code, input_hash, write_decision_line, write_guard_line, Fnv1a, GUARD, N_CASES,
};
use dsrnet_runtime::{ActionSet, Decision, LoadError, Model, OwnState, Scratch};

/// Format version on the golden file's first line (2: a `guard` line after each `out` line).
pub const GOLDEN_VERSION: u32 = 2;

/// FNV-1a over a byte string, identifying the model a golden file was made with.
pub fn bytes_fnv1a(bytes: &[u8]) -> u32 {
    let mut h = Fnv1a::default();
    for chunk in bytes.chunks(4) {
        let mut w = [0u8; 4];
        w[..chunk.len()].copy_from_slice(chunk);
        h.word(u32::from_le_bytes(w));
    }
    h.finish()
}

/// A model loaded for deciding, its weights copied to the heap (any alignment of `bytes`;
/// the in-place path is what the firmware and the C test exercise).
pub fn load(bytes: &[u8]) -> Result<Model<'static>, LoadError> {
    Model::from_bytes_owned(bytes)
}

/// One case's decision and the guard's choice for it, as the targets print them: the `out`
/// line, then the `guard` line.
fn decision_line(i: usize, d: &Decision, hash: u32, own: &OwnState) -> String {
    let mut s = String::new();
    // Writing into a String cannot fail.
    let _ = write_decision_line(
        &mut s,
        i,
        hash,
        d.action.index(),
        fallback_code(d.fallback),
        // The model's Q-values only: a set-1 line is the nine values it always was.
        d.q_values(),
    );
    let g = GUARD.choose(d, own);
    let _ = write_guard_line(&mut s, i, g.action.index(), g.overridden);
    s
}

/// The decision and guard lines of `model` on the whole fixed set (what every target
/// prints).
pub fn decision_lines(model: &Model<'_>) -> String {
    let mut scratch = Scratch::new();
    let mut out = String::new();
    for i in 0..N_CASES {
        let c = case(i);
        let obs = c.observation();
        let d = model.decide(&obs, &mut scratch);
        out.push_str(&decision_line(i, &d, input_hash(&obs), &obs.own));
    }
    out
}

/// The golden file for `model` (loaded from `model_bytes`).
pub fn golden_file(model_bytes: &[u8], model: &Model<'_>) -> String {
    let mut scratch = Scratch::new();
    let mut s = String::new();
    let _ = writeln!(s, "dsrnet-golden {GOLDEN_VERSION}");
    let _ = writeln!(
        s,
        "model_len {} model_fnv1a {:08x} cases {N_CASES}",
        model_bytes.len(),
        bytes_fnv1a(model_bytes)
    );
    for i in 0..N_CASES {
        let c = case(i);
        let obs = c.observation();
        let own = &obs.own;
        let _ = write!(s, "in {i} own");
        own.vel_mps
            .iter()
            .chain(&own.goal_rel_m)
            .chain(&own.wall_clearance_m)
            .chain(std::iter::once(&own.radius_m))
            .for_each(|x| {
                let _ = write!(s, " {:08x}", x.to_bits());
            });
        let _ = writeln!(s, " n {}", obs.entities.len());
        for e in obs.entities {
            let _ = write!(s, "ent {}", e.kind.index());
            e.rel_pos_m
                .iter()
                .chain(&e.rel_vel_mps)
                .chain(std::iter::once(&e.radius_m))
                .for_each(|x| {
                    let _ = write!(s, " {:08x}", x.to_bits());
                });
            s.push('\n');
        }
        let d = model.decide(&obs, &mut scratch);
        s.push_str(&decision_line(i, &d, input_hash(&obs), &obs.own));
    }
    s
}

/// One parsed `out` line, with the case's `guard` line if there was one.
#[derive(Clone, Debug, PartialEq)]
pub struct DecisionLine {
    /// Hash of the raw inputs the target decided on.
    pub input_hash: u32,
    /// Action index.
    pub action: usize,
    /// Fallback code (0 = none).
    pub fallback: u8,
    /// Q-values, one per action of the model's set (9 or 17).
    pub q: Vec<f32>,
    /// The boundary guard's choice for this decision (`None`: no `guard` line).
    pub guard: Option<GuardLine>,
}

/// One parsed `guard` line: what the boundary guard flies for the case's decision.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GuardLine {
    /// The guarded action's index.
    pub action: usize,
    /// Whether it differs from the policy's action.
    pub overridden: bool,
}

impl fmt::Display for GuardLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "guard action {} overridden {}",
            self.action,
            u8::from(self.overridden)
        )
    }
}

/// A malformed `out` or `guard` line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based line number.
    pub line: usize,
    /// What was wrong.
    pub what: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.what)
    }
}

impl std::error::Error for ParseError {}

fn hex_u32(tok: Option<&str>, what: &str) -> Result<u32, String> {
    let t = tok.ok_or_else(|| format!("missing {what}"))?;
    u32::from_str_radix(t, 16).map_err(|_| format!("{what}: {t:?} is not hex"))
}

fn parse_out(rest: &str) -> Result<(usize, DecisionLine), String> {
    let mut it = rest.split_ascii_whitespace();
    let case: usize = it
        .next()
        .and_then(|t| t.parse().ok())
        .ok_or("bad case index")?;
    let input_hash = hex_u32(it.next(), "input hash")?;
    let action: usize = it.next().and_then(|t| t.parse().ok()).ok_or("bad action")?;
    let fallback: u8 = it
        .next()
        .and_then(|t| t.parse().ok())
        .ok_or("bad fallback")?;
    let q = it
        .enumerate()
        .map(|(k, t)| hex_u32(Some(t), &format!("q[{k}]")).map(f32::from_bits))
        .collect::<Result<Vec<f32>, String>>()?;
    // One Q-value per action of a known set; anything else is a malformed line.
    if !ActionSet::ALL.iter().any(|s| s.len() == q.len()) {
        return Err(format!(
            "expected 9 or 17 Q-values (action set 1 or 2), found {}",
            q.len()
        ));
    }
    Ok((
        case,
        DecisionLine {
            input_hash,
            action,
            fallback,
            q,
            guard: None,
        },
    ))
}

fn parse_guard(rest: &str) -> Result<(usize, GuardLine), String> {
    let mut it = rest.split_ascii_whitespace();
    let case: usize = it
        .next()
        .and_then(|t| t.parse().ok())
        .ok_or("bad case index")?;
    let action: usize = it
        .next()
        .and_then(|t| t.parse().ok())
        .ok_or("bad guarded action")?;
    let overridden = match it.next() {
        Some("0") => false,
        Some("1") => true,
        other => return Err(format!("overridden: expected 0 or 1, found {other:?}")),
    };
    if let Some(extra) = it.next() {
        return Err(format!(
            "unexpected {extra:?} after the guard line's fields"
        ));
    }
    Ok((case, GuardLine { action, overridden }))
}

/// The `out` lines of a golden file or a target's output, by case, each with its case's
/// `guard` line if there is one; other lines are ignored (targets print banners and memory
/// figures around them). A `guard` line must follow its case's `out` line.
pub fn parse_decisions(text: &str) -> Result<BTreeMap<usize, DecisionLine>, ParseError> {
    let mut map: BTreeMap<usize, DecisionLine> = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim_end();
        let err = |what| ParseError { line: n + 1, what };
        if let Some(rest) = line.strip_prefix("out ") {
            let (case, d) = parse_out(rest).map_err(err)?;
            if map.insert(case, d).is_some() {
                return Err(err(format!("case {case} appears twice")));
            }
        } else if let Some(rest) = line.strip_prefix("guard ") {
            let (case, g) = parse_guard(rest).map_err(err)?;
            let Some(d) = map.get_mut(&case) else {
                return Err(err(format!(
                    "guard line of case {case} before its out line"
                )));
            };
            if d.guard.replace(g).is_some() {
                return Err(err(format!("guard line of case {case} appears twice")));
            }
        }
    }
    Ok(map)
}

/// Result of comparing a target's decisions with the golden ones.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Comparison {
    /// Cases in the golden file.
    pub cases: usize,
    /// Cases identical to the golden ones, Q-values bit for bit.
    pub bit_exact: usize,
    /// Cases with equal action, fallback and inputs whose Q-values differ by at most the
    /// allowed relative tolerance (never counted when the tolerance is 0).
    pub within_tolerance: usize,
    /// Largest relative Q-value difference seen, `|a - g| / max(|g|, 1e-30)`.
    pub max_rel_diff: f64,
    /// Cases whose `guard` line equals the golden one (0 when the golden file has none).
    pub guard_matched: usize,
    /// Of those, the cases where the guard overrode the policy's action.
    pub guard_overridden: usize,
    /// One line per failed case (missing, different inputs, action, fallback or Q-values).
    pub failures: Vec<String>,
}

impl Comparison {
    /// True when every golden case was matched.
    pub fn passed(&self) -> bool {
        self.failures.is_empty() && self.bit_exact + self.within_tolerance == self.cases
    }
}

fn rel_diff(a: f32, g: f32) -> f64 {
    if a.to_bits() == g.to_bits() {
        return 0.0;
    }
    let (a, g) = (f64::from(a), f64::from(g));
    let d = (a - g).abs() / g.abs().max(1e-30);
    if d.is_nan() {
        f64::INFINITY
    } else {
        d
    }
}

/// Compares `actual` with `golden` case by case; Q-values may differ by at most
/// `q_rel_tol` relatively (0 = bit-exact). When the golden file has `guard` lines (version
/// 2), every case must have one and the target's must equal it exactly; a case with a
/// missing or different guard line fails (and is not counted as bit-exact).
pub fn compare(
    golden: &BTreeMap<usize, DecisionLine>,
    actual: &BTreeMap<usize, DecisionLine>,
    q_rel_tol: f64,
) -> Comparison {
    let mut c = Comparison {
        cases: golden.len(),
        ..Comparison::default()
    };
    let guarded = golden.values().any(|g| g.guard.is_some());
    for (case, g) in golden {
        let Some(a) = actual.get(case) else {
            c.failures.push(format!("case {case}: missing"));
            continue;
        };
        if a.input_hash != g.input_hash {
            c.failures.push(format!(
                "case {case}: decided on different inputs (hash {:08x}, golden {:08x})",
                a.input_hash, g.input_hash
            ));
            continue;
        }
        if a.q.len() != g.q.len() {
            c.failures.push(format!(
                "case {case}: {} Q-values (golden: {}), another action set",
                a.q.len(),
                g.q.len()
            ));
            continue;
        }
        let worst =
            a.q.iter()
                .zip(&g.q)
                .map(|(&x, &y)| rel_diff(x, y))
                .fold(0.0, f64::max);
        c.max_rel_diff = c.max_rel_diff.max(worst);
        // The guard line: `None` when it matches (or the golden file has none).
        let guard_failure = if guarded {
            match (g.guard, a.guard) {
                (None, _) => Some(format!(
                    "case {case}: the golden file has guard lines but none for this case"
                )),
                (Some(gg), None) => Some(format!("case {case}: no guard line (golden: {gg})")),
                (Some(gg), Some(ag)) if ag != gg => {
                    Some(format!("case {case}: {ag} (golden: {gg})"))
                }
                (Some(gg), Some(_)) => {
                    c.guard_matched += 1;
                    c.guard_overridden += usize::from(gg.overridden);
                    None
                }
            }
        } else {
            None
        };
        if a.action != g.action || a.fallback != g.fallback {
            c.failures.push(format!(
                "case {case}: action {} fallback {} (golden: action {} fallback {}), max Q rel diff {worst:.3e}",
                a.action, a.fallback, g.action, g.fallback
            ));
        } else if let Some(f) = guard_failure {
            c.failures.push(f);
        } else if worst == 0.0 {
            c.bit_exact += 1;
        } else if worst <= q_rel_tol {
            c.within_tolerance += 1;
        } else {
            c.failures.push(format!(
                "case {case}: Q-values differ, max rel diff {worst:.3e} > allowed {q_rel_tol:e}"
            ));
        }
    }
    for case in actual.keys().filter(|k| !golden.contains_key(k)) {
        c.failures
            .push(format!("case {case}: not in the golden file"));
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use dsrnet_runtime::{random_model_bytes, Architecture};

    fn student() -> (Vec<u8>, Model<'static>) {
        let bytes = random_model_bytes(&Architecture::student(), 11).unwrap();
        let model = load(&bytes).unwrap();
        (bytes, model)
    }

    #[test]
    fn golden_file_round_trips_and_matches_itself() {
        let (bytes, model) = student();
        let golden = golden_file(&bytes, &model);
        assert!(golden.starts_with("dsrnet-golden 2\n"));
        let g = parse_decisions(&golden).unwrap();
        assert_eq!(g.len(), N_CASES);
        assert!(
            g.values().all(|d| d.guard.is_some()),
            "a case without guard line"
        );
        let a = parse_decisions(&decision_lines(&model)).unwrap();
        let c = compare(&g, &a, 0.0);
        assert!(c.passed(), "{c:?}");
        assert_eq!(c.bit_exact, N_CASES);
        assert_eq!(c.guard_matched, N_CASES);
        // The unusable inputs at the end of the set all fell back to hover.
        for case in 60..64 {
            assert_ne!(g[&case].fallback, 0, "case {case}");
            assert_eq!(g[&case].action, 0);
        }
        assert!(g.values().filter(|d| d.fallback == 0).count() >= 60);
    }

    /// Regression pin: the 64 decision lines (actions, fallbacks, Q-value bits, input hashes)
    /// of the student shipped until the N = 32 release, now archived, byte-wise FNV-1a. The
    /// value is that of main's Cortex-M7 firmware output before per-kind attention and `.dsr`
    /// format version 2 were added (the lines were compared byte for byte on 2026-12-17), so
    /// a version-1 file must still decide exactly as it did. Only the `out` lines are hashed:
    /// the `guard` lines (golden format version 2) came later.
    #[test]
    fn a_version_1_student_decides_exactly_as_before_format_version_2() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/archive/pathway-v1-n16/student.dsr"
        );
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(
            bytes_fnv1a(&bytes),
            0x419f_44d4,
            "{path} is not the pinned file"
        );
        let lines: String = decision_lines(&load(&bytes).unwrap())
            .lines()
            .filter(|l| l.starts_with("out "))
            .map(|l| format!("{l}\n"))
            .collect();
        let fnv = lines.bytes().fold(0x811C_9DC5u32, |h, b| {
            (h ^ u32::from(b)).wrapping_mul(0x0100_0193)
        });
        assert_eq!((lines.len(), fnv), (6454, 0x9404_1ae3));
    }

    /// The guard lines of `model`, checked for consistency with its `out` lines; returns the
    /// number of overridden cases.
    fn overridden_cases(model: &Model<'_>) -> usize {
        let d = parse_decisions(&decision_lines(model)).unwrap();
        assert_eq!(d.len(), N_CASES);
        let mut overridden = 0;
        for (case, line) in &d {
            let g = line.guard.unwrap();
            assert_eq!(g.overridden, g.action != line.action, "case {case}");
            if line.fallback != 0 {
                assert_eq!(
                    (g.action, g.overridden),
                    (0, false),
                    "case {case}: fallback"
                );
            }
            overridden += usize::from(g.overridden);
        }
        overridden
    }

    /// The guard lines are not vacuous: on the fixed set the guard keeps most decisions and
    /// overrides some, for the test student and for the shipped one.
    #[test]
    fn the_guard_overrides_some_cases_and_keeps_others() {
        let (_, model) = student();
        let n = overridden_cases(&model);
        assert!(n > 0 && n < N_CASES - 4, "test student: {n} overridden");
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../models/pathway-v1/student.dsr"
        );
        let shipped = load(&std::fs::read(path).unwrap()).unwrap();
        let n = overridden_cases(&shipped);
        assert!(n > 0 && n < N_CASES - 4, "{path}: {n} overridden");
    }

    #[test]
    fn a_per_kind_fixture_has_golden_decisions_of_its_own() {
        let arch = Architecture::student().with_attention(dsrnet_runtime::Attention::PerKind);
        let bytes = random_model_bytes(&arch, 7).unwrap();
        assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), 2);
        let model = load(&bytes).unwrap();
        let g = parse_decisions(&golden_file(&bytes, &model)).unwrap();
        assert_eq!(g.len(), N_CASES);
        let a = parse_decisions(&decision_lines(&model)).unwrap();
        assert_eq!(compare(&g, &a, 0.0).bit_exact, N_CASES);
        // Not the shared student's decisions: the pools change the Q-values.
        let (_, shared) = student();
        let s = parse_decisions(&decision_lines(&shared)).unwrap();
        assert!(!compare(&g, &s, 1e-3).passed());
    }

    #[test]
    fn a_set_2_fixture_has_17_q_values_per_line_and_is_not_a_set_1_one() {
        let arch = Architecture::student().with_action_set(ActionSet::V2);
        let bytes = random_model_bytes(&arch, 11).unwrap();
        let model = load(&bytes).unwrap();
        let g = parse_decisions(&golden_file(&bytes, &model)).unwrap();
        assert_eq!(g.len(), N_CASES);
        assert!(g.values().all(|d| d.q.len() == 17 && d.action < 17));
        let a = parse_decisions(&decision_lines(&model)).unwrap();
        assert_eq!(compare(&g, &a, 0.0).bit_exact, N_CASES);
        // Against set-1 lines every case fails on the count, whatever the tolerance.
        let (_, v1) = student();
        let s = parse_decisions(&decision_lines(&v1)).unwrap();
        assert!(s.values().all(|d| d.q.len() == 9));
        let c = compare(&g, &s, 1.0);
        assert_eq!(c.failures.len(), N_CASES);
        assert!(c.failures[0].contains("another action set"), "{c:?}");
        // A line with neither count is malformed.
        let bad = "out 0 deadbeef 0 0 3f800000 3f800000\n";
        assert!(parse_decisions(bad).unwrap_err().what.contains("found 2"));
    }

    #[test]
    fn compare_catches_every_kind_of_difference() {
        let (_, model) = student();
        let g = parse_decisions(&decision_lines(&model)).unwrap();
        let mut a = g.clone();
        // One ulp on a Q-value: fails bit-exact, passes a tolerance.
        let q0 = a.get_mut(&3).unwrap().q[2];
        a.get_mut(&3).unwrap().q[2] = f32::from_bits(q0.to_bits() + 1);
        let strict = compare(&g, &a, 0.0);
        assert!(!strict.passed());
        assert_eq!(strict.bit_exact, N_CASES - 1);
        let loose = compare(&g, &a, 1e-6);
        assert!(loose.passed(), "{loose:?}");
        assert_eq!(loose.within_tolerance, 1);
        // A different action fails whatever the tolerance.
        let mut b = g.clone();
        let d = b.get_mut(&5).unwrap();
        d.action = (d.action + 1) % d.q.len();
        assert!(!compare(&g, &b, 1.0).passed());
        // Different inputs and a missing case fail too.
        let mut h = g.clone();
        h.get_mut(&6).unwrap().input_hash ^= 1;
        assert!(!compare(&g, &h, 1.0).passed());
        let mut m = g.clone();
        m.remove(&0);
        let missing = compare(&g, &m, 0.0);
        assert!(!missing.passed());
        assert!(missing.failures[0].contains("missing"));
    }

    #[test]
    fn compare_catches_a_changed_or_missing_guard_line() {
        let (_, model) = student();
        let g = parse_decisions(&decision_lines(&model)).unwrap();
        assert!(compare(&g, &g, 0.0).passed());
        // Another guarded action, Q-values and policy action unchanged.
        let mut a = g.clone();
        let d = a.get_mut(&4).unwrap();
        let guard = d.guard.as_mut().unwrap();
        guard.action = (guard.action + 1) % d.q.len();
        let c = compare(&g, &a, 1.0);
        assert!(!c.passed());
        assert_eq!(c.failures.len(), 1, "{c:?}");
        assert!(c.failures[0].starts_with("case 4: guard action"), "{c:?}");
        assert!(c.failures[0].contains("(golden: guard action"), "{c:?}");
        assert_eq!((c.bit_exact, c.guard_matched), (N_CASES - 1, N_CASES - 1));
        // The overridden flag alone.
        let mut f = g.clone();
        let guard = f.get_mut(&9).unwrap().guard.as_mut().unwrap();
        guard.overridden = !guard.overridden;
        assert!(!compare(&g, &f, 0.0).passed());
        // A target that prints no guard line fails every case.
        let mut m = g.clone();
        m.values_mut().for_each(|d| d.guard = None);
        let c = compare(&g, &m, 0.0);
        assert_eq!(c.failures.len(), N_CASES);
        assert!(c.failures[0].contains("no guard line"), "{c:?}");
        // A version-1 golden file (no guard lines) checks the decisions only.
        assert!(compare(&m, &g, 0.0).passed());
        // A golden file with guard lines for some cases only is not a good golden file.
        let mut partial = g.clone();
        partial.get_mut(&2).unwrap().guard = None;
        let c = compare(&partial, &g, 0.0);
        assert_eq!(c.failures.len(), 1);
        assert!(c.failures[0].contains("none for this case"), "{c:?}");
    }

    #[test]
    fn parse_reads_guard_lines_after_their_out_line() {
        let out = "out 0 0000002a 1 0 3f800000 0 0 0 0 0 0 0 0\n";
        let m = parse_decisions(&format!("{out}guard 0 3 1\n")).unwrap();
        assert_eq!(
            m[&0].guard,
            Some(GuardLine {
                action: 3,
                overridden: true
            })
        );
        assert_eq!(parse_decisions(out).unwrap()[&0].guard, None);
        let before = parse_decisions(&format!("guard 0 3 1\n{out}")).unwrap_err();
        assert!(before.what.contains("before its out line"), "{before}");
        let twice = parse_decisions(&format!("{out}guard 0 3 1\nguard 0 3 1\n")).unwrap_err();
        assert_eq!(twice.line, 3);
        for bad in ["guard 0 3 2", "guard 0 x 1", "guard 0 3", "guard 0 3 1 9"] {
            assert!(parse_decisions(&format!("{out}{bad}\n")).is_err(), "{bad}");
        }
    }

    #[test]
    fn parse_rejects_malformed_lines_and_skips_banners() {
        let ok = "banner\nout 0 0000002a 1 0 3f800000 0 0 0 0 0 0 0 0\ndone\n";
        let m = parse_decisions(ok).unwrap();
        assert_eq!(m[&0].q[0], 1.0);
        assert_eq!(m[&0].input_hash, 42);
        assert!(parse_decisions("out 0 zz 1 0 0 0 0 0 0 0 0 0 0\n").is_err());
        assert!(parse_decisions("out 0 2a 1 0 0 0 0\n").is_err());
        let dup = "out 0 2a 1 0 0 0 0 0 0 0 0 0 0\nout 0 2a 1 0 0 0 0 0 0 0 0 0 0\n";
        assert_eq!(parse_decisions(dup).unwrap_err().line, 2);
    }

    #[test]
    fn fnv_identifies_the_model() {
        assert_ne!(bytes_fnv1a(b"abcd"), bytes_fnv1a(b"abce"));
        assert_ne!(bytes_fnv1a(b"abc"), bytes_fnv1a(b"abcd\0"));
    }
}
