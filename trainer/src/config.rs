//! Every hyperparameter of a training run, in one typed struct read from TOML.
//!
//! Defaults are PyMARL's QMIX defaults where the design names them (γ 0.99, RMSprop lr 5e-4,
//! clip 10, hard target copy every 200 updates, ε 1.0 → 0.05 over 50k env steps, 5000
//! episodes of replay, batch 32 episodes). A TOML file only needs the fields it changes.

use std::path::Path;

use dsrnet_sim::Preset;
use serde::{Deserialize, Serialize};

use crate::nn::DsrNetConfig;
use crate::optim::OptimizerKind;
use crate::swarm::SwarmSizeError;

/// Which world the run trains in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Scenario {
    /// The benchmark world `pathway-v1` (pillars, balls, bidirectional traffic).
    #[default]
    PathwayV1,
    /// `pathway-v1`'s corridor with no pillars and no balls: UAVs only avoid each other and
    /// the walls. For tests and quick sanity runs, never for reported numbers.
    PathwayV1Open,
    /// The robustness preset `pathway-v1-noise`: Gaussian noise on the sensed entities.
    PathwayV1Noise,
    /// The robustness preset `pathway-v1-latency`: sensed entities 3 steps old.
    PathwayV1Latency,
    /// The robustness preset `pathway-v1-intruders`: a quarter of the UAVs fly straight
    /// whatever their action (the learner still sees them as agents).
    PathwayV1Intruders,
    /// The robustness preset `pathway-v1-dense`: 18 faster balls.
    PathwayV1Dense,
}

impl Scenario {
    /// The name used in run names and metric files (`pathway-v1`, `pathway-v1-open`, and
    /// the sim's preset name for the rest).
    pub fn name(self) -> &'static str {
        match self {
            Scenario::PathwayV1Open => "pathway-v1-open",
            other => other.preset().name(),
        }
    }

    /// The sim's preset this scenario trains in (`pathway-v1-open` is the sim's
    /// `pathway-v1-no-obstacles`).
    pub fn preset(self) -> Preset {
        match self {
            Scenario::PathwayV1 => Preset::PathwayV1,
            Scenario::PathwayV1Open => Preset::PathwayV1NoObstacles,
            Scenario::PathwayV1Noise => Preset::PathwayV1Noise,
            Scenario::PathwayV1Latency => Preset::PathwayV1Latency,
            Scenario::PathwayV1Intruders => Preset::PathwayV1Intruders,
            Scenario::PathwayV1Dense => Preset::PathwayV1Dense,
        }
    }
}

/// Which learning algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum LearnerKind {
    /// QMIX with the N-invariant monotonic mixer and double-Q targets.
    #[default]
    Qmix,
    /// Independent Double DQN: the same agent network, no mixer (the baseline).
    Iddqn,
}

/// How the target networks follow the online ones.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum TargetUpdate {
    /// Copy the online weights every `every_updates` learner updates (PyMARL: 200).
    Hard {
        /// Updates between copies.
        every_updates: u64,
    },
    /// After every update, `target ← (1 − tau) target + tau online` (also spelled
    /// `kind = "soft"`).
    #[serde(alias = "soft")]
    Polyak {
        /// Interpolation factor in (0, 1].
        tau: f32,
    },
}

impl Default for TargetUpdate {
    fn default() -> Self {
        TargetUpdate::Hard { every_updates: 200 }
    }
}

/// Size of the N-invariant mixer.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixerNetConfig {
    /// Width of the mixing layer `h` (default 32, PyMARL's `mixing_embed_dim`).
    pub d_embed: usize,
    /// Width of the per-agent hypernetwork feature `p_i = φ(u_i)` and its mean `g`
    /// (default 32).
    pub d_mix: usize,
    /// `sum` (default, `docs/NETWORK.md`), `mean`, or `{ team-scaled = N_ref }` (the sum times
    /// N_ref / N: the sum at N_ref, scale-free in N) over agents in the mixing layer.
    #[serde(default)]
    pub pooling: crate::nn::MixerPooling,
}

impl Default for MixerNetConfig {
    fn default() -> Self {
        MixerNetConfig {
            d_embed: 32,
            d_mix: 32,
            pooling: crate::nn::MixerPooling::Sum,
        }
    }
}

/// A per-step penalty for flying near an obstacle surface (walls, floor, ceiling, pillars,
/// balls): `penalty · max(0, 1 − gap / range_m)` for each UAV still flying, the sim's
/// `obstacle_proximity_*` reward terms (`docs/TRAINING.md`, "Obstacle proximity shaping").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleProximity {
    /// Penalty at contact, per step (the UAV proximity term's is 0.1; a crash costs 10).
    pub penalty: f32,
    /// Surface gap at which the penalty reaches 0, metres.
    pub range_m: f32,
}

/// One training run's complete configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Short experiment name, the middle of the run name `{scenario}__{exp}__{seed}`
    /// (default "qmix").
    pub exp_name: String,
    /// World to train in (default `pathway-v1`).
    pub scenario: Scenario,
    /// UAVs per episode (default 4). With `n_uavs_choices` it must be one of them (left out,
    /// it is the first): episodes then take their size from the draw, and `n_uavs` is only
    /// the size the run is named by where one size is needed (the pipeline's teacher
    /// directory `teacher_n{n_uavs}`).
    pub n_uavs: usize,
    /// Swarm sizes drawn per training episode, e.g. `[4, 8, 16]` (default: none, every
    /// episode has `n_uavs` UAVs). Episode k's size comes from the run's own random stream
    /// ([`crate::swarm::SwarmSizes`]); validation evaluates at every listed size and the best
    /// snapshot is the one with the best mean validation success over them
    /// (docs/TRAINING.md, "Training across sizes").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n_uavs_choices: Option<Vec<usize>>,
    /// Relative draw weights of `n_uavs_choices`, one positive integer per size in the same
    /// order, e.g. `[2, 1, 1]` (default: none, equal weights). A weight is a share of
    /// *episodes*; larger swarms' episodes tend to run longer, so their share of env steps is
    /// larger still.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n_uavs_weights: Option<Vec<u32>>,
    /// Environment steps to train for, counted once per team step (default 500,000).
    pub total_env_steps: u64,
    /// Learning algorithm (default `qmix`).
    pub learner: LearnerKind,
    /// Agent network size (default: the teacher).
    pub agent: DsrNetConfig,
    /// Mixer size (default d_embed 32, d_mix 32; unused by `iddqn`).
    pub mixer: MixerNetConfig,
    /// Discount γ (default 0.99).
    pub gamma: f32,
    /// Steps of reward summed before bootstrapping (default 1, PyMARL's one-step target);
    /// truncated at a chunk's or an episode's end and where an agent leaves.
    pub n_step: usize,
    /// Optimizer (default `rms-prop`).
    pub optimizer: OptimizerKind,
    /// Learning rate at step 0 (default 5e-4).
    pub lr: f32,
    /// Learning rate at `total_env_steps`, reached linearly from `lr` (default: none, a
    /// constant `lr`). Computed from the env-step counter before every update, so a resumed
    /// run follows the same schedule.
    pub lr_end: Option<f32>,
    /// Updates over which the learning rate ramps linearly from `lr / lr_warmup_updates` up to
    /// its schedule (default 0: no warm-up). A fresh RMSprop or Adam state makes the first
    /// steps up to 10× `lr` per weight; on transferred weights that undoes the source policy
    /// within a few hundred updates, which the warm-up prevents.
    pub lr_warmup_updates: u64,
    /// Updates during which only the mixer learns and the agent network is held fixed
    /// (default 0). For transferred weights: at a new swarm size the mixer's Q_tot is off in
    /// scale and shape, and its first TD errors, back-propagated into a flying agent network,
    /// reorder that network's action values before the mixer has adapted. The greedy policy
    /// is the agent's alone, so it flies exactly the transferred policy until the agent
    /// thaws; the learning-rate warm-up restarts then. IDDQN has no mixer, so there the
    /// setting freezes everything.
    pub freeze_agent_updates: u64,
    /// Weight λ₀ of an L2 pull of the agent network toward its weights at the run's start,
    /// `½ λ ‖θ − θ_start‖²` (default 0: off). For transfer: the start is the transferred
    /// policy, whose action ranking hangs on Q-value gaps of a few thousandths, and a fresh
    /// optimizer's first updates at a new swarm size move every weight by about `lr` whether
    /// the TD signal says so or not; the pull keeps the weights near the policy that already
    /// flies while the TD loss reshapes it (L2-SP, Li et al., 2018). Its gradient
    /// `λ (θ − θ_start)` is added after the TD gradient's clipping, like decoupled weight decay.
    #[serde(skip_serializing_if = "is_zero_f32")]
    pub anchor_l2: f32,
    /// Updates over which λ falls linearly from `anchor_l2` to 0 (default 0: λ stays
    /// `anchor_l2` for the whole run).
    #[serde(skip_serializing_if = "is_zero")]
    pub anchor_decay_updates: u64,
    /// Weight β of a per-agent TD term on each agent's own reward, added to QMIX's team TD
    /// loss (default 0: off; IDDQN ignores it, its loss is per-agent already). The term does
    /// not pass through the mixer, whose scale is what a change of swarm size upsets.
    #[serde(skip_serializing_if = "is_zero_f32")]
    pub agent_td_weight: f32,
    /// Global gradient-norm clip (default 10).
    pub grad_clip_norm: f32,
    /// Target-network update rule (default: hard copy every 200 updates).
    pub target_update: TargetUpdate,
    /// ε at the start of training (default 1.0).
    pub epsilon_start: f32,
    /// ε after annealing (default 0.05).
    pub epsilon_end: f32,
    /// Env steps over which ε falls linearly from start to end (default 50,000).
    pub epsilon_anneal_steps: u64,
    /// Replay capacity in episodes, oldest dropped first (default 5000).
    pub replay_capacity_episodes: usize,
    /// Episodes per learner batch (default 32).
    pub batch_episodes: usize,
    /// Learner updates after each collected episode (default 1).
    pub updates_per_episode: usize,
    /// Steps per sampled batch element: 0 (default, PyMARL) samples whole episodes; `k > 0`
    /// samples a chunk of up to `k` consecutive steps from each of `batch_episodes` episodes,
    /// which decorrelates a batch and makes an update cheap enough to do many per episode.
    pub chunk_steps: usize,
    /// Env steps per learner update: 0 (default) does `updates_per_episode` after every
    /// episode; `k > 0` does one update per `k` env steps collected instead (counted from the
    /// run's start, so a resumed run does the same updates).
    pub env_steps_per_update: u64,
    /// Episodes in replay before the first update (default 32).
    pub learning_starts_episodes: usize,
    /// Env steps collected before the first update (default 0: only
    /// `learning_starts_episodes` counts). Both must hold. An episode's length grows with the
    /// swarm and with how well it flies, so a start in episodes means a different share of the
    /// budget at every N; a start in env steps means the same.
    #[serde(skip_serializing_if = "is_zero")]
    pub learning_starts_steps: u64,
    /// Env steps between greedy evaluations (default 10,000; 0 = never).
    pub eval_every_steps: u64,
    /// Episodes per evaluation, seeds 0..E−1 (default 32).
    pub eval_episodes: u32,
    /// Updates before an evaluation may become the run's best snapshot (`best.*`; default 0:
    /// every evaluation competes, the untrained or transferred start included). A transfer
    /// run's start often scores best while the fine-tuning is still settling, so a
    /// curriculum that chains from `best.bin` would pass the source on unchanged; with this
    /// set past the warm-up, the best is a fine-tuned state. Evaluations before it are still
    /// logged.
    #[serde(skip_serializing_if = "is_zero")]
    pub best_from_updates: u64,
    /// Ends the run at the first evaluation whose validation success reaches this value
    /// (default 0: off). For from-scratch arms of a study that measure env steps to a
    /// threshold: the budget can be long (1M env steps) without spending it after the
    /// threshold is reached. The run then finishes as at its budget (`model.dsr`, checkpoint).
    /// With `n_uavs_choices` the success is the mean over the sizes, as for the best snapshot.
    #[serde(skip_serializing_if = "is_zero_f32")]
    pub stop_at_success: f32,
    /// Run seed: network init, exploration, replay sampling; training episode seeds are
    /// derived from it and are always ≥ 1,000,000 (default 0).
    pub seed: u64,
    /// Env steps between checkpoints (default 50,000; 0 = only at the end).
    pub checkpoint_every_steps: u64,
    /// Step limit of an episode (default 400, pathway-v1's limit).
    pub max_episode_steps: u32,
    /// Shaping against obstacle proximity in the training env's reward (default none: the
    /// scenario's reward). Evaluations never read rewards, so it changes only what is learned.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle_proximity: Option<ObstacleProximity>,
    /// Store the replay buffer in checkpoints, so a resumed run is bit-identical to an
    /// uninterrupted one (default true; false makes checkpoints small but resumes refill
    /// replay from scratch).
    pub checkpoint_replay: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            exp_name: "qmix".to_owned(),
            scenario: Scenario::default(),
            n_uavs: 4,
            n_uavs_choices: None,
            n_uavs_weights: None,
            total_env_steps: 500_000,
            learner: LearnerKind::default(),
            agent: DsrNetConfig::default(),
            mixer: MixerNetConfig::default(),
            gamma: 0.99,
            n_step: 1,
            optimizer: OptimizerKind::default(),
            lr: 5e-4,
            lr_end: None,
            lr_warmup_updates: 0,
            freeze_agent_updates: 0,
            anchor_l2: 0.0,
            anchor_decay_updates: 0,
            agent_td_weight: 0.0,
            grad_clip_norm: 10.0,
            target_update: TargetUpdate::default(),
            epsilon_start: 1.0,
            epsilon_end: 0.05,
            epsilon_anneal_steps: 50_000,
            replay_capacity_episodes: 5000,
            batch_episodes: 32,
            updates_per_episode: 1,
            chunk_steps: 0,
            env_steps_per_update: 0,
            learning_starts_episodes: 32,
            learning_starts_steps: 0,
            eval_every_steps: 10_000,
            eval_episodes: 32,
            best_from_updates: 0,
            stop_at_success: 0.0,
            seed: 0,
            checkpoint_every_steps: 50_000,
            max_episode_steps: 400,
            obstacle_proximity: None,
            checkpoint_replay: true,
        }
    }
}

// Fields added after checkpoints were first written are left out of the TOML at their
// default, so configs (and the checkpoints that store them) that do not use them keep their
// bytes.
fn is_zero(v: &u64) -> bool {
    *v == 0
}

fn is_zero_f32(v: &f32) -> bool {
    *v == 0.0
}

/// A configuration that cannot be used.
#[derive(Debug)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    Io(std::io::Error),
    /// The TOML did not parse or named an unknown field.
    Toml(toml::de::Error),
    /// A value is out of its range.
    Invalid(String),
    /// The swarm sizes (`n_uavs`, `n_uavs_choices`, `n_uavs_weights`) cannot be used.
    SwarmSizes(SwarmSizeError),
}

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConfigError::Io(e) => write!(f, "cannot read config: {e}"),
            ConfigError::Toml(e) => write!(f, "invalid config TOML: {e}"),
            ConfigError::Invalid(m) => write!(f, "invalid config: {m}"),
            ConfigError::SwarmSizes(e) => write!(f, "invalid config: {e}"),
        }
    }
}

impl std::error::Error for ConfigError {}

impl TrainConfig {
    /// Parses TOML text; missing fields take their defaults, except that `n_uavs` left out
    /// beside `n_uavs_choices` is the first choice (not 4, which the set may not list).
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let mut cfg: TrainConfig = toml::from_str(text).map_err(ConfigError::Toml)?;
        if let Some(&first) = cfg.n_uavs_choices.as_ref().and_then(|c| c.first()) {
            // Parsed a second time only for a set of sizes: serde's defaults cannot tell a
            // missing field from one written at its default value.
            let table: toml::Table = toml::from_str(text).map_err(ConfigError::Toml)?;
            if !table.contains_key("n_uavs") {
                cfg.n_uavs = first;
            }
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads and parses a TOML file.
    pub fn from_toml_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(ConfigError::Io)?;
        TrainConfig::from_toml_str(&text)
    }

    /// The configuration as TOML (stored in checkpoints and run directories).
    pub fn to_toml_string(&self) -> String {
        // Serialising a struct of plain fields cannot fail.
        toml::to_string(self).expect("TrainConfig serialises to TOML")
    }

    /// The run name `{scenario}__{exp}__{seed}`.
    pub fn run_name(&self) -> String {
        format!("{}__{}__{}", self.scenario.name(), self.exp_name, self.seed)
    }

    /// Checks ranges the learner relies on.
    // Negated comparisons are deliberate: a NaN must fail every check.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |m: String| Err(ConfigError::Invalid(m));
        if self.n_uavs == 0 {
            return bad("n_uavs must be at least 1".into());
        }
        crate::swarm::check(self).map_err(ConfigError::SwarmSizes)?;
        if self.agent.n_heads == 0 || self.agent.d_model % self.agent.n_heads != 0 {
            return bad(format!(
                "agent.n_heads ({}) must divide agent.d_model ({})",
                self.agent.n_heads, self.agent.d_model
            ));
        }
        if !(0.0..=1.0).contains(&self.stop_at_success) {
            return bad(format!(
                "stop_at_success ({}) must be a success rate in [0, 1] (0 = off)",
                self.stop_at_success
            ));
        }
        if self.stop_at_success > 0.0 && self.eval_every_steps == 0 {
            return bad("stop_at_success needs evaluations (eval_every_steps > 0)".into());
        }
        if self.mixer.pooling == crate::nn::MixerPooling::TeamScaled(0) {
            return bad("mixer.pooling = { team-scaled = N_ref } needs N_ref >= 1".into());
        }
        if self.agent.mlp_hidden.is_empty() || self.agent.mlp_hidden.contains(&0) {
            return bad("agent.mlp_hidden needs at least one non-zero size".into());
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad(format!("gamma {} is outside [0, 1]", self.gamma));
        }
        if self.n_step == 0 {
            return bad("n_step must be at least 1".into());
        }
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return bad(format!("lr {} must be positive", self.lr));
        }
        if let Some(end) = self.lr_end.filter(|e| !(*e > 0.0 && e.is_finite())) {
            return bad(format!("lr_end {end} must be positive"));
        }
        if !(self.anchor_l2 >= 0.0 && self.anchor_l2.is_finite()) {
            return bad(format!(
                "anchor_l2 {} must be finite and non-negative",
                self.anchor_l2
            ));
        }
        if let Some(o) = self.obstacle_proximity {
            let ok = |v: f32| v.is_finite() && v >= 0.0;
            if !ok(o.penalty) || !ok(o.range_m) || o.range_m == 0.0 {
                return bad(format!(
                    "obstacle_proximity: penalty {} must be finite and ≥ 0 and range_m {} \
                     finite and > 0",
                    o.penalty, o.range_m
                ));
            }
        }
        if !(self.agent_td_weight >= 0.0 && self.agent_td_weight.is_finite()) {
            return bad(format!(
                "agent_td_weight {} must be finite and non-negative",
                self.agent_td_weight
            ));
        }
        if !(self.grad_clip_norm > 0.0) {
            return bad(format!(
                "grad_clip_norm {} must be positive",
                self.grad_clip_norm
            ));
        }
        match self.target_update {
            TargetUpdate::Hard { every_updates: 0 } => {
                return bad("target_update.every_updates must be at least 1".into())
            }
            TargetUpdate::Polyak { tau } if !(tau > 0.0 && tau <= 1.0) => {
                return bad(format!("target_update.tau {tau} is outside (0, 1]"))
            }
            _ => {}
        }
        if !(0.0..=1.0).contains(&self.epsilon_start) || !(0.0..=1.0).contains(&self.epsilon_end) {
            return bad("epsilon_start and epsilon_end must lie in [0, 1]".into());
        }
        if self.batch_episodes == 0 || self.replay_capacity_episodes < self.batch_episodes {
            return bad(format!(
                "need 1 <= batch_episodes ({}) <= replay_capacity_episodes ({})",
                self.batch_episodes, self.replay_capacity_episodes
            ));
        }
        if self.learning_starts_episodes < self.batch_episodes {
            return bad("learning_starts_episodes must be at least batch_episodes".into());
        }
        if self.max_episode_steps == 0 {
            return bad("max_episode_steps must be at least 1".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_round_trip_and_partial_files() {
        let cfg = TrainConfig::default();
        let back = TrainConfig::from_toml_str(&cfg.to_toml_string()).unwrap();
        assert_eq!(back, cfg);
        let partial = TrainConfig::from_toml_str(
            "n_uavs = 2\nlearner = \"iddqn\"\ntarget_update = { kind = \"polyak\", tau = 0.01 }\n",
        )
        .unwrap();
        assert_eq!(partial.n_uavs, 2);
        assert_eq!(partial.learner, LearnerKind::Iddqn);
        assert_eq!(partial.target_update, TargetUpdate::Polyak { tau: 0.01 });
        let soft = TrainConfig::from_toml_str("target_update = { kind = \"soft\", tau = 0.005 }\n")
            .unwrap();
        assert_eq!(soft.target_update, TargetUpdate::Polyak { tau: 0.005 });
        let scaled = TrainConfig::from_toml_str(
            "[mixer]\nd_embed = 32\nd_mix = 32\npooling = { team-scaled = 4 }\n",
        )
        .unwrap();
        assert_eq!(scaled.mixer.pooling, crate::nn::MixerPooling::TeamScaled(4));
        assert_eq!(
            TrainConfig::from_toml_str(&scaled.to_toml_string()).unwrap(),
            scaled
        );
        // A field at its default is left out, so older configs keep their serialised bytes.
        assert!(!cfg.to_toml_string().contains("learning_starts_steps"));
        assert_eq!(partial.gamma, 0.99);
    }

    #[test]
    fn agent_attention_is_shared_unless_per_kind_is_asked_for() {
        use dsrnet_runtime::Attention;
        let cfg = TrainConfig::default();
        assert_eq!(cfg.agent.attention, Attention::Shared);
        // Shared is left out of the TOML, so older configs and checkpoints keep their bytes.
        assert!(!cfg.to_toml_string().contains("attention"));
        let agent = "[agent]\nd_model = 64\nn_heads = 4\nmlp_hidden = [128, 128]\n";
        let with = |a: &str| format!("{agent}attention = \"{a}\"\n");
        let pk = TrainConfig::from_toml_str(&with("per-kind")).unwrap();
        assert_eq!(pk.agent.attention, Attention::PerKind);
        assert_eq!((pk.agent.d_model, pk.agent.n_heads), (64, 4));
        let text = pk.to_toml_string();
        assert!(text.contains("attention = \"per-kind\""), "{text}");
        assert_eq!(TrainConfig::from_toml_str(&text).unwrap(), pk);
        assert_eq!(TrainConfig::from_toml_str(&with("shared")).unwrap(), cfg);
        assert_eq!(TrainConfig::from_toml_str(agent).unwrap(), cfg);
        match TrainConfig::from_toml_str(&with("per_kind")) {
            Err(e @ ConfigError::Toml(_)) => {
                let m = e.to_string();
                assert!(
                    m.contains("per_kind") && m.contains("`shared`") && m.contains("`per-kind`"),
                    "{m}"
                );
            }
            other => panic!("attention = per_kind accepted: {other:?}"),
        }
    }

    #[test]
    fn agent_action_set_is_1_unless_2_is_asked_for() {
        use dsrnet_runtime::ActionSet;
        let cfg = TrainConfig::default();
        assert_eq!(cfg.agent.action_set, ActionSet::V1);
        // Set 1 is left out of the TOML, so older configs and checkpoints keep their bytes.
        assert!(!cfg.to_toml_string().contains("action_set"));
        let agent = "[agent]\nd_model = 64\nn_heads = 4\nmlp_hidden = [128, 128]\n";
        let with = |v: &str| format!("{agent}action_set = {v}\n");
        let v2 = TrainConfig::from_toml_str(&with("2")).unwrap();
        assert_eq!(v2.agent.action_set, ActionSet::V2);
        assert_eq!(v2.agent.attention, dsrnet_runtime::Attention::Shared);
        let text = v2.to_toml_string();
        assert!(text.contains("action_set = 2"), "{text}");
        assert_eq!(TrainConfig::from_toml_str(&text).unwrap(), v2);
        assert_eq!(TrainConfig::from_toml_str(&with("1")).unwrap(), cfg);
        assert_eq!(TrainConfig::from_toml_str(agent).unwrap(), cfg);
        // Both options together.
        let both = format!("{agent}attention = \"per-kind\"\naction_set = 2\n");
        let both = TrainConfig::from_toml_str(&both).unwrap();
        let arch = both.agent.architecture().unwrap();
        assert_eq!(arch.action_set(), ActionSet::V2);
        assert_eq!(arch.attention(), dsrnet_runtime::Attention::PerKind);
        for bad in ["0", "3", "\"2\"", "1.5"] {
            match TrainConfig::from_toml_str(&with(bad)) {
                Err(e @ ConfigError::Toml(_)) => {
                    let m = e.to_string();
                    assert!(m.contains("action_set"), "{bad}: {m}");
                }
                other => panic!("action_set = {bad} accepted: {other:?}"),
            }
        }
        match TrainConfig::from_toml_str(&with("3")) {
            Err(e) => assert!(
                e.to_string()
                    .contains("expected 1 (9 actions) or 2 (17 actions), found 3"),
                "{e}"
            ),
            Ok(c) => panic!("accepted {c:?}"),
        }
    }

    #[test]
    fn unknown_fields_and_bad_values_are_errors() {
        assert!(matches!(
            TrainConfig::from_toml_str("n_uav = 2"),
            Err(ConfigError::Toml(_))
        ));
        assert!(matches!(
            TrainConfig::from_toml_str("gamma = 1.5"),
            Err(ConfigError::Invalid(_))
        ));
        assert!(matches!(
            TrainConfig::from_toml_str("[agent]\nd_model = 10\nn_heads = 4\nmlp_hidden = [8]"),
            Err(ConfigError::Invalid(_))
        ));
        match TrainConfig::from_toml_str(
            "[mixer]\nd_embed = 32\nd_mix = 32\npooling = { team-scaled = 0 }",
        ) {
            Err(ConfigError::Invalid(m)) => assert!(m.contains("team-scaled"), "{m}"),
            other => panic!("team-scaled = 0 accepted: {other:?}"),
        }
    }

    /// The robustness presets are trainer scenarios by the sim's names, resolved through
    /// the sim's one name → config mapping.
    #[test]
    fn robustness_presets_are_scenarios_by_their_sim_names() {
        for name in [
            "pathway-v1-noise",
            "pathway-v1-latency",
            "pathway-v1-intruders",
            "pathway-v1-dense",
        ] {
            let cfg = TrainConfig::from_toml_str(&format!("scenario = \"{name}\"\n")).unwrap();
            assert_eq!(cfg.scenario.name(), name);
            let world = crate::env::scenario_config(cfg.scenario, cfg.max_episode_steps);
            assert_eq!(world.name, name);
            assert_eq!(world.max_steps, cfg.max_episode_steps);
        }
        let open = TrainConfig::from_toml_str("scenario = \"pathway-v1-open\"\n").unwrap();
        assert_eq!(open.scenario.name(), "pathway-v1-open");
        assert!(matches!(
            TrainConfig::from_toml_str("scenario = \"pathway-v2\"\n"),
            Err(ConfigError::Toml(_))
        ));
    }

    #[test]
    fn run_name_follows_the_convention() {
        let cfg = TrainConfig {
            exp_name: "teacher4".into(),
            ..TrainConfig::default()
        };
        assert_eq!(cfg.run_name(), "pathway-v1__teacher4__0");
    }

    #[test]
    fn obstacle_proximity_shaping_reaches_the_training_env_only() {
        let cfg =
            TrainConfig::from_toml_str("[obstacle_proximity]\npenalty = 0.1\nrange_m = 0.5\n")
                .unwrap();
        let world = crate::env::training_scenario_config(&cfg);
        assert_eq!(
            (
                world.reward.obstacle_proximity_penalty,
                world.reward.obstacle_proximity_range_m
            ),
            (0.1, 0.5)
        );
        // Evaluations run the scenario as it is.
        let eval = crate::env::scenario_config(cfg.scenario, cfg.max_episode_steps);
        assert_eq!(eval.reward.obstacle_proximity_penalty, 0.0);
        // The stored config round-trips, and a run without shaping stores nothing new.
        let back = TrainConfig::from_toml_str(&cfg.to_toml_string()).unwrap();
        assert_eq!(back, cfg);
        assert!(!TrainConfig::default()
            .to_toml_string()
            .contains("obstacle_proximity"));
        for bad in [
            "penalty = -1.0\nrange_m = 0.5",
            "penalty = 0.1\nrange_m = 0.0",
            "penalty = nan\nrange_m = 0.5",
            "penalty = 0.1",
            "penalty = 0.1\nrange_m = 0.5\nrange = 1.0",
        ] {
            let t = format!("[obstacle_proximity]\n{bad}\n");
            assert!(
                TrainConfig::from_toml_str(&t)
                    .and_then(|c| c.validate())
                    .is_err(),
                "{bad}"
            );
        }
    }
}
