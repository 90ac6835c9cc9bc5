//! `dsrnet-golden`: the golden-decision fixture's command line.
//!
//! ```text
//! dsrnet-golden model   --seed <u64> [--attention shared|per-kind] [--action-set 1|2] --out <student.dsr>
//!                                                               seeded random student
//! dsrnet-golden write   --model <file.dsr> --out <golden.txt>   host decisions + inputs
//! dsrnet-golden decide  --model <file.dsr>                      decision lines to stdout
//! dsrnet-golden compare --golden <golden.txt> --actual <out.txt> [--label <name>] [--q-rel-tol <x>]
//! ```
//!
//! `compare` exits non-zero unless every golden case is matched (actions, fallbacks and
//! inputs exactly; Q-values bit-exactly unless `--q-rel-tol` allows more; the boundary
//! guard's `guard` lines exactly, when the golden file has them).

use std::collections::HashMap;
use std::process::ExitCode;

use dsrnet_deploy_golden::{compare, decision_lines, golden_file, load, parse_decisions};
use dsrnet_runtime::{random_model_bytes, ActionSet, Architecture, Attention};

const USAGE: &str = "usage: dsrnet-golden model --seed N [--attention shared|per-kind] [--action-set 1|2] --out FILE | write --model FILE --out FILE \
                     | decide --model FILE | compare --golden FILE --actual FILE [--label NAME] [--q-rel-tol X]";

/// `--key value` pairs after the command word.
fn options(args: &[String]) -> Result<HashMap<String, String>, String> {
    let mut map = HashMap::new();
    let mut it = args.iter();
    while let Some(k) = it.next() {
        let key = k
            .strip_prefix("--")
            .ok_or_else(|| format!("unexpected argument {k:?}"))?;
        let v = it.next().ok_or_else(|| format!("--{key} needs a value"))?;
        map.insert(key.to_owned(), v.clone());
    }
    Ok(map)
}

fn required<'a>(opts: &'a HashMap<String, String>, key: &str) -> Result<&'a str, String> {
    opts.get(key)
        .map(String::as_str)
        .ok_or_else(|| format!("missing --{key}"))
}

fn read(path: &str) -> Result<Vec<u8>, String> {
    std::fs::read(path).map_err(|e| format!("reading {path}: {e}"))
}

fn write(path: &str, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("writing {path}: {e}"))
}

fn run(args: &[String]) -> Result<bool, String> {
    let (cmd, rest) = args.split_first().ok_or(USAGE)?;
    let opts = options(rest)?;
    match cmd.as_str() {
        "model" => {
            let seed: u64 = required(&opts, "seed")?
                .parse()
                .map_err(|e| format!("--seed: {e}"))?;
            // The per-kind fixture (format version 2) has the student's sizes too.
            let attention = match opts.get("attention").map(String::as_str) {
                None | Some("shared") => Attention::Shared,
                Some("per-kind") => Attention::PerKind,
                Some(other) => {
                    return Err(format!(
                        "--attention: expected shared or per-kind, found {other:?}"
                    ))
                }
            };
            // A set-2 fixture: the same student with the 17-action head.
            let action_set = match opts.get("action-set") {
                None => ActionSet::V1,
                Some(v) => v
                    .parse::<u16>()
                    .ok()
                    .and_then(ActionSet::from_version)
                    .ok_or_else(|| format!("--action-set: expected 1 or 2, found {v:?}"))?,
            };
            let arch = Architecture::student()
                .with_attention(attention)
                .with_action_set(action_set);
            let bytes =
                random_model_bytes(&arch, seed).map_err(|e| format!("writing the model: {e}"))?;
            write(required(&opts, "out")?, &bytes)?;
            // Set 1 prints what it always printed.
            let set_note = match action_set {
                ActionSet::V1 => String::new(),
                other => format!(", action set {other}"),
            };
            println!(
                "student seed {seed}, {attention} attention{set_note}: {} bytes",
                bytes.len()
            );
            Ok(true)
        }
        "write" => {
            let path = required(&opts, "model")?;
            let bytes = read(path)?;
            let model = load(&bytes).map_err(|e| format!("loading {path}: {e}"))?;
            write(
                required(&opts, "out")?,
                golden_file(&bytes, &model).as_bytes(),
            )?;
            println!(
                "golden: {path} ({} bytes, {} parameters)",
                bytes.len(),
                model.param_count()
            );
            Ok(true)
        }
        "decide" => {
            let path = required(&opts, "model")?;
            let bytes = read(path)?;
            let model = load(&bytes).map_err(|e| format!("loading {path}: {e}"))?;
            print!("{}", decision_lines(&model));
            Ok(true)
        }
        "compare" => {
            let label = opts.get("label").map_or("target", String::as_str);
            let tol: f64 = match opts.get("q-rel-tol") {
                Some(t) => t.parse().map_err(|e| format!("--q-rel-tol: {e}"))?,
                None => 0.0,
            };
            let text = |key: &str| -> Result<String, String> {
                let p = required(&opts, key)?;
                String::from_utf8(read(p)?).map_err(|e| format!("{p}: {e}"))
            };
            let golden = parse_decisions(&text("golden")?).map_err(|e| format!("golden: {e}"))?;
            let actual = parse_decisions(&text("actual")?).map_err(|e| format!("actual: {e}"))?;
            if golden.is_empty() {
                return Err("the golden file holds no decision".into());
            }
            let c = compare(&golden, &actual, tol);
            for f in &c.failures {
                println!("  MISMATCH {label}: {f}");
            }
            let guard = if golden.values().any(|d| d.guard.is_some()) {
                format!(
                    "guard lines {} matched ({} overridden)",
                    c.guard_matched, c.guard_overridden
                )
            } else {
                "no guard lines in the golden file".to_owned()
            };
            println!(
                "golden {label}: {} cases, {} bit-exact, {} within Q rel tol {tol:e}, {} failed; max Q rel diff {:.3e}; {guard}",
                c.cases,
                c.bit_exact,
                c.within_tolerance,
                c.cases - c.bit_exact - c.within_tolerance,
                c.max_rel_diff
            );
            Ok(c.passed())
        }
        _ => Err(USAGE.into()),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("dsrnet-golden: {e}");
            ExitCode::from(2)
        }
    }
}
