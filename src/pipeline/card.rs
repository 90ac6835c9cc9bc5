//! MODEL_CARD files for the pipeline's models: what the file is, how it was made (command,
//! config, seed, budget, wall time, machine) and its benchmark table.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use dsrnet_runtime::Model;
use dsrnet_sim::Metrics;

/// One model's card.
pub struct Card<'a> {
    /// `teacher` or `student` (the file stem and the policy's name in the results).
    pub name: &'a str,
    /// One line on what the model is for.
    pub role: &'a str,
    /// Markdown paragraph(s): how it was made.
    pub provenance: String,
    /// The benchmark results (every policy × N).
    pub results: &'a [(String, Metrics)],
    /// Episodes per N behind the results.
    pub episodes: u64,
    /// Swarm sizes of the results.
    pub uavs: &'a [usize],
}

/// This machine in one line (CPU model, cores, OS), for provenance.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!(
        "{cpu}, {} cores available, {} {}",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}

/// Writes `dir/<name>.MODEL_CARD.md` for `dir/<name>.dsr`.
pub fn write_card(dir: &Path, card: &Card<'_>) -> anyhow::Result<()> {
    let path = dir.join(format!("{}.dsr", card.name));
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let model = Model::from_bytes_owned(&bytes)
        .map_err(|e| anyhow::anyhow!("{} does not load: {e}", path.display()))?;
    let mut md = String::new();
    let _ = writeln!(md, "# Model card: `{}.dsr` (pathway-v1)\n", card.name);
    let _ = writeln!(md, "{}\n", card.role);
    let _ = writeln!(
        md,
        "- File: `{}.dsr`, {} bytes, {} parameters (f32), loads in place with \
         `dsrnet_runtime::Model::from_bytes`.\n- Input: the runtime's observation (own state and \
         up to 8 UAVs + 8 obstacles within 5 m, featurizer v1); output: one of 9 goal-frame \
         velocity actions, decided with `Model::decide`.\n",
        card.name,
        bytes.len(),
        model.param_count()
    );
    let _ = writeln!(
        md,
        "`dsrnet inspect {}.dsr`:\n\n```text\n{}```\n",
        card.name,
        dsrnet_trainer::inspect::describe(&bytes)?
    );
    let _ = writeln!(md, "## How it was made\n\n{}\n", card.provenance);
    let rows: Vec<(String, Metrics)> = card
        .results
        .iter()
        .filter(|(p, _)| p == card.name || p == "orca" || p == "straight")
        .cloned()
        .collect();
    let _ = writeln!(
        md,
        "## Evaluation\n\n{} episodes per swarm size (evaluation seeds 0 to {}), decided \
         through the runtime exactly as on a UAV; the baselines on the same seeds. Reproduce: \
         `cargo run --release -- eval --model {}.dsr --controller orca --controller straight \
         --uavs {} --episodes {}`.\n\n```text\n{}\n```\n",
        card.episodes,
        card.episodes.saturating_sub(1),
        card.name,
        card.uavs
            .iter()
            .map(|n| n.to_string())
            .collect::<Vec<_>>()
            .join(","),
        card.episodes,
        crate::benchmark::table("pathway-v1", &rows)
    );
    let _ = writeln!(md, "## Flying it\n\n{}\n", flying_it(card.name));
    let _ = writeln!(
        md,
        "## Limits\n\nTrained and measured on pathway-v1 only (a 40 × 12 × 6 m corridor, \
         pillars, moving balls, bidirectional traffic, 0.2 m UAVs at ≤ 2 m/s, 10 Hz). It \
         assumes perfect sensing of neighbours' positions and velocities within 5 m and a \
         velocity-tracking flight controller; it has not flown outside this simulator."
    );
    let out = dir.join(format!("{}.MODEL_CARD.md", card.name));
    std::fs::write(&out, md).with_context(|| format!("writing {}", out.display()))
}

/// The card's "Flying it" section: the guard the runtime offers after the policy, the same
/// text for every model (its figures are measured per release, `reports/boundary-guard/`).
fn flying_it(name: &str) -> String {
    format!(
        "Follow each decision with the runtime's boundary guard (`dsrnet_runtime::BoundaryGuard::choose`, \
         or its C ABI call; docs/RUNTIME.md and docs/DEPLOY.md). The guard replaces any action \
         from which the UAV could no longer brake before the corridor's walls, floor or ceiling, \
         using the exact clearances in its own state. `cargo run --release -- eval --model \
         {name}.dsr --guard --crashes` flies the model with and without it on the same seeds."
    )
}
