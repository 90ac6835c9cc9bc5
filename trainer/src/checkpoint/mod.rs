//! Checkpoints: everything a run needs to continue exactly where it stopped.
//!
//! Contents: the config (as TOML), counters, online and target weights of the agent network
//! and the mixer (flat, in [`crate::nn::Parameters`] visiting order), the optimizer state,
//! the random streams' positions, and (unless `checkpoint_replay = false`) the replay
//! buffer. With the replay buffer, a resumed run is bit-identical to an uninterrupted one;
//! without it, the run continues with an empty buffer and refills it before learning again.

mod codec;
mod file;

pub use codec::DecodeError;
pub use file::{write_atomic, CheckpointError, FORMAT_VERSION, MAGIC};

use std::path::Path;

use codec::{Reader, Writer};

use crate::optim::{OptimizerKind, OptimizerState};
use crate::replay::Episode;
use crate::rng::RngState;

/// Progress counters of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Counters {
    /// Env (team) steps taken in training episodes.
    pub env_steps: u64,
    /// Training episodes completed.
    pub episodes: u64,
    /// Learner updates done.
    pub updates: u64,
    /// Env steps at which the next evaluation is due.
    pub next_eval_at: u64,
    /// Env steps at which the next periodic checkpoint is due.
    pub next_checkpoint_at: u64,
}

/// Online and target weights of one network, flat.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct NetWeights {
    /// Online network.
    pub online: Vec<f32>,
    /// Target network.
    pub target: Vec<f32>,
}

/// A stored replay buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredReplay {
    /// Buffer capacity in episodes.
    pub capacity: usize,
    /// Episodes, oldest first.
    pub episodes: Vec<Episode>,
}

/// A replay section borrowed from the live buffer, for [`Checkpoint::save_with_replay`].
#[derive(Clone, Debug)]
pub struct ReplayRef<'a> {
    /// The buffer's capacity in episodes.
    pub capacity: usize,
    /// Its episodes, oldest first.
    pub episodes: Vec<&'a Episode>,
}

impl StoredReplay {
    /// The agent count of every stored episode, oldest first (several in a run across swarm
    /// sizes).
    pub fn episode_sizes(&self) -> Vec<usize> {
        self.episodes.iter().map(|e| e.n_agents).collect()
    }
}

/// A complete checkpoint.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The run's [`crate::config::TrainConfig`] as TOML.
    pub config_toml: String,
    /// Progress.
    pub counters: Counters,
    /// Agent network weights.
    pub agent: NetWeights,
    /// Mixer weights (empty for independent learners).
    pub mixer: NetWeights,
    /// Optimizer over `[agent.online ; mixer.online]`.
    pub optimizer: OptimizerState,
    /// Named random-stream positions.
    pub rngs: Vec<(String, RngState)>,
    /// Replay buffer, if kept.
    pub replay: Option<StoredReplay>,
    /// The agent weights the run's L2 anchor pulls toward (`TrainConfig::anchor_l2`), if it
    /// has one. Written after the replay, and only when present, so checkpoints of runs
    /// without an anchor keep the layout (and bytes) they had before anchors existed.
    pub anchor: Option<Vec<f32>>,
}

impl Checkpoint {
    /// The sealed file bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer::default();
        self.encode_head(&mut w);
        match &self.replay {
            None => w.u8(0),
            Some(r) => {
                encode_replay_start(&mut w, r.capacity, r.episodes.len());
                for ep in &r.episodes {
                    encode_episode(&mut w, ep);
                }
            }
        }
        self.encode_tail(&mut w);
        file::seal(&w.bytes)
    }

    /// Everything before the replay section.
    fn encode_head(&self, w: &mut Writer) {
        w.str(&self.config_toml);
        let c = &self.counters;
        for v in [
            c.env_steps,
            c.episodes,
            c.updates,
            c.next_eval_at,
            c.next_checkpoint_at,
        ] {
            w.u64(v);
        }
        for net in [&self.agent, &self.mixer] {
            w.f32s(&net.online);
            w.f32s(&net.target);
        }
        let o = &self.optimizer;
        w.u8(match o.kind {
            OptimizerKind::RmsProp => 0,
            OptimizerKind::Adam => 1,
        });
        w.f32(o.lr);
        w.u64(o.n_steps);
        w.u64(o.slots.len() as u64);
        for s in &o.slots {
            w.f32s(s);
        }
        w.u64(self.rngs.len() as u64);
        for (name, st) in &self.rngs {
            w.str(name);
            w.bytes(&st.seed);
            w.u64(st.stream);
            w.u128(st.word_pos);
        }
    }

    /// Everything after the replay section.
    fn encode_tail(&self, w: &mut Writer) {
        if let Some(anchor) = &self.anchor {
            w.u8(ANCHOR_TAG);
            w.f32s(anchor);
        }
    }

    /// Decodes sealed file bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CheckpointError> {
        let payload = file::unseal(bytes)?;
        let mut r = Reader::new(payload);
        let config_toml = r.string("config")?;
        let counters = Counters {
            env_steps: r.u64("counters.env_steps")?,
            episodes: r.u64("counters.episodes")?,
            updates: r.u64("counters.updates")?,
            next_eval_at: r.u64("counters.next_eval_at")?,
            next_checkpoint_at: r.u64("counters.next_checkpoint_at")?,
        };
        let agent = NetWeights {
            online: r.f32s("agent.online")?,
            target: r.f32s("agent.target")?,
        };
        let mixer = NetWeights {
            online: r.f32s("mixer.online")?,
            target: r.f32s("mixer.target")?,
        };
        let kind = match r.u8("optimizer.kind")? {
            0 => OptimizerKind::RmsProp,
            1 => OptimizerKind::Adam,
            t => {
                return Err(DecodeError::Invalid {
                    field: "optimizer.kind",
                    reason: format!("unknown tag {t}"),
                }
                .into())
            }
        };
        let lr = r.f32("optimizer.lr")?;
        let n_steps = r.u64("optimizer.n_steps")?;
        let n_slots = r.u64("optimizer.slots")?;
        if n_slots > 2 {
            return Err(invalid(
                "optimizer.slots",
                format!("{n_slots} slots (at most 2)"),
            ));
        }
        let mut slots = Vec::new();
        for _ in 0..n_slots {
            slots.push(r.f32s("optimizer.slot")?);
        }
        let n_rngs = r.u64("rngs")?;
        if n_rngs > 64 {
            return Err(invalid("rngs", format!("{n_rngs} streams")));
        }
        let mut rngs = Vec::new();
        for _ in 0..n_rngs {
            let name = r.string("rng.name")?;
            let seed_bytes = r.bytes("rng.seed")?;
            let seed: [u8; 32] = seed_bytes
                .try_into()
                .map_err(|_| invalid("rng.seed", format!("{} bytes, need 32", seed_bytes.len())))?;
            let stream = r.u64("rng.stream")?;
            let word_pos = r.u128("rng.word_pos")?;
            rngs.push((
                name,
                RngState {
                    seed,
                    stream,
                    word_pos,
                },
            ));
        }
        let replay = match r.u8("replay.present")? {
            0 => None,
            1 => {
                let capacity = r.u64("replay.capacity")? as usize;
                let n = r.u64("replay.len")?;
                if n > capacity as u64 || n as usize > r.remaining() {
                    return Err(invalid(
                        "replay.len",
                        format!("{n} episodes, capacity {capacity}"),
                    ));
                }
                let mut episodes = Vec::with_capacity(n as usize);
                for _ in 0..n {
                    episodes.push(decode_episode(&mut r)?);
                }
                Some(StoredReplay { capacity, episodes })
            }
            t => return Err(invalid("replay.present", format!("tag {t}"))),
        };
        let anchor = match r.remaining() {
            0 => None,
            _ => match r.u8("anchor.tag")? {
                ANCHOR_TAG => Some(r.f32s("anchor")?),
                t => return Err(invalid("anchor.tag", format!("tag {t}"))),
            },
        };
        if r.remaining() != 0 {
            return Err(invalid(
                "payload",
                format!("{} bytes left over", r.remaining()),
            ));
        }
        Ok(Checkpoint {
            config_toml,
            counters,
            agent,
            mixer,
            optimizer: OptimizerState {
                kind,
                lr,
                n_steps,
                slots,
            },
            rngs,
            replay,
            anchor,
        })
    }

    /// Writes the checkpoint to `path` atomically.
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        let replay = self.replay.as_ref().map(|r| ReplayRef {
            capacity: r.capacity,
            episodes: r.episodes.iter().collect(),
        });
        self.save_with_replay(path, replay)
    }

    /// Writes the checkpoint to `path` atomically with `replay` as its replay section (or
    /// none), the same bytes as [`Checkpoint::to_bytes`] of the checkpoint holding those
    /// episodes. The episodes are encoded one at a time straight into the file: a training
    /// run's replay (gigabytes at 16 UAVs) is neither copied nor held encoded in memory.
    /// A checkpoint has one replay section: `self.replay` is not written, and one that holds
    /// a replay may not be saved without one (asserted).
    pub fn save_with_replay(
        &self,
        path: &Path,
        replay: Option<ReplayRef<'_>>,
    ) -> Result<(), CheckpointError> {
        assert!(
            self.replay.is_none() || replay.is_some(),
            "save_with_replay takes the replay from its argument, not from the checkpoint"
        );
        file::write_atomic_streamed(path, |sink| {
            let mut w = Writer::default();
            self.encode_head(&mut w);
            match &replay {
                None => w.u8(0),
                Some(r) => encode_replay_start(&mut w, r.capacity, r.episodes.len()),
            }
            sink.write(&w.bytes)?;
            for ep in replay.iter().flat_map(|r| &r.episodes) {
                w.bytes.clear();
                encode_episode(&mut w, ep);
                sink.write(&w.bytes)?;
            }
            w.bytes.clear();
            self.encode_tail(&mut w);
            sink.write(&w.bytes)
        })
        .map_err(CheckpointError::Io)
    }

    /// Reads and validates a checkpoint file.
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let bytes = std::fs::read(path).map_err(CheckpointError::Io)?;
        Checkpoint::from_bytes(&bytes)
    }

    /// The stored state of the random stream `name`.
    pub fn rng(&self, name: &str) -> Option<RngState> {
        self.rngs.iter().find(|(n, _)| n == name).map(|(_, s)| *s)
    }
}

/// Whether `bytes` start like a checkpoint (used by `inspect` to pick a reader).
pub fn looks_like_checkpoint(bytes: &[u8]) -> bool {
    bytes.starts_with(&MAGIC)
}

/// Marks the optional anchor section after the replay.
const ANCHOR_TAG: u8 = 0xA1;

fn invalid(field: &'static str, reason: String) -> CheckpointError {
    CheckpointError::Decode(DecodeError::Invalid { field, reason })
}

/// The replay section's start: present, capacity, episode count.
fn encode_replay_start(w: &mut Writer, capacity: usize, n_episodes: usize) {
    w.u8(1);
    w.u64(capacity as u64);
    w.u64(n_episodes as u64);
}

fn encode_episode(w: &mut Writer, ep: &Episode) {
    w.u64(ep.n_agents as u64);
    w.u64(ep.d_global as u64);
    w.f32s(&ep.own);
    w.u32s(&ep.ent_offsets);
    w.f32s(&ep.ent_rows);
    w.bytes(&ep.ent_kinds);
    w.f32s(&ep.global);
    w.bools(&ep.alive);
    w.bytes(&ep.actions);
    w.f32s(&ep.rewards);
    w.f32s(&ep.agent_rewards);
    w.bools(&ep.terminal);
}

fn decode_episode(r: &mut Reader<'_>) -> Result<Episode, CheckpointError> {
    let ep = Episode {
        n_agents: r.u64("episode.n_agents")? as usize,
        d_global: r.u64("episode.d_global")? as usize,
        own: r.f32s("episode.own")?,
        ent_offsets: r.u32s("episode.ent_offsets")?,
        ent_rows: r.f32s("episode.ent_rows")?,
        ent_kinds: r.bytes("episode.ent_kinds")?.to_vec(),
        global: r.f32s("episode.global")?,
        alive: r.bools("episode.alive")?,
        actions: r.bytes("episode.actions")?.to_vec(),
        rewards: r.f32s("episode.rewards")?,
        agent_rewards: r.f32s("episode.agent_rewards")?,
        terminal: r.bools("episode.terminal")?,
    };
    if !ep.is_consistent() {
        return Err(invalid("episode", "inconsistent lengths".into()));
    }
    Ok(ep)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        let mut ep = Episode::new(2, 2);
        let f = dsrnet_runtime::Features::default();
        ep.push_frame(&[f.clone(), f.clone()], &[0.5; 4], &[true, true]);
        ep.push_step(&[1, 2], 0.25, &[0.5, 0.0], true);
        ep.push_frame(&[f.clone(), f], &[0.0; 4], &[false, false]);
        Checkpoint {
            config_toml: "seed = 3\n".into(),
            counters: Counters {
                env_steps: 10,
                episodes: 2,
                updates: 1,
                next_eval_at: 20,
                next_checkpoint_at: 30,
            },
            agent: NetWeights {
                online: vec![1.0, 2.0],
                target: vec![3.0, 4.0],
            },
            mixer: NetWeights::default(),
            optimizer: OptimizerState {
                kind: OptimizerKind::Adam,
                lr: 1e-3,
                n_steps: 4,
                slots: vec![vec![0.1, 0.2], vec![0.3, 0.4]],
            },
            rngs: vec![(
                "explore".into(),
                RngState {
                    seed: [7; 32],
                    stream: 2,
                    word_pos: 99,
                },
            )],
            replay: Some(StoredReplay {
                capacity: 5,
                episodes: vec![ep],
            }),
            anchor: None,
        }
    }

    #[test]
    fn a_streamed_save_writes_the_sealed_bytes_and_loads_back() {
        let dir = tempfile::tempdir().unwrap();
        let ck = sample();
        let path = dir.path().join("ck.bin");
        ck.save(&path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), ck.to_bytes());
        assert_eq!(Checkpoint::load(&path).unwrap(), ck);
        // The replay borrowed from elsewhere gives the same file as the one it holds.
        let stored = ck.replay.clone().unwrap();
        let bare = Checkpoint {
            replay: None,
            ..ck.clone()
        };
        let replay = ReplayRef {
            capacity: stored.capacity,
            episodes: stored.episodes.iter().collect(),
        };
        let path2 = dir.path().join("ck2.bin");
        bare.save_with_replay(&path2, Some(replay)).unwrap();
        assert_eq!(std::fs::read(&path2).unwrap(), ck.to_bytes());
        // Without a replay: the bare checkpoint's bytes; no temporary file is left behind.
        bare.save(&path2).unwrap();
        assert_eq!(std::fs::read(&path2).unwrap(), bare.to_bytes());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
        // A checkpoint holding a replay cannot be saved without one.
        let dropped = std::panic::catch_unwind(|| ck.save_with_replay(&path2, None));
        assert!(dropped.is_err());
    }

    #[test]
    fn round_trip() {
        let ck = sample();
        assert_eq!(Checkpoint::from_bytes(&ck.to_bytes()).unwrap(), ck);
        let small = Checkpoint { replay: None, ..ck };
        assert_eq!(Checkpoint::from_bytes(&small.to_bytes()).unwrap(), small);
    }

    #[test]
    fn a_replay_of_episodes_of_different_sizes_round_trips() {
        // Every stored episode carries its own agent count, so a run over several swarm
        // sizes needs no new format: the payload is the one of version 1.
        let mut ck = sample();
        let mut three = Episode::new(3, 2);
        let f = dsrnet_runtime::Features::default();
        three.push_frame(&[f.clone(), f.clone(), f.clone()], &[0.25; 6], &[true; 3]);
        three.push_step(&[0, 1, 2], -1.0, &[0.0, -1.0, -2.0], false);
        three.push_frame(&[f.clone(), f.clone(), f], &[0.5; 6], &[true, false, true]);
        if let Some(r) = &mut ck.replay {
            r.episodes.push(three);
        }
        let back = Checkpoint::from_bytes(&ck.to_bytes()).unwrap();
        assert_eq!(back.replay.as_ref().unwrap().episode_sizes(), [2, 3]);
        assert_eq!(back, ck);
    }

    #[test]
    fn the_anchor_section_is_optional_and_checked() {
        let plain = sample();
        let anchored = Checkpoint {
            anchor: Some(vec![0.5, -0.25]),
            ..sample()
        };
        let bytes = anchored.to_bytes();
        assert_eq!(Checkpoint::from_bytes(&bytes).unwrap(), anchored);
        // Without an anchor the payload is the one written before anchors existed: the anchor
        // section is a pure suffix (tag + length-prefixed floats) of the anchored payload.
        let (p, a) = (plain.to_bytes(), bytes);
        let (p, a) = (file::unseal(&p).unwrap(), file::unseal(&a).unwrap());
        assert!(a.len() > p.len() && a.starts_with(p));
        // Anything else after the replay is an error that names the field.
        let mut odd = p.to_vec();
        odd.push(0x55);
        let err = Checkpoint::from_bytes(&file::seal(&odd)).unwrap_err();
        assert!(err.to_string().contains("anchor.tag"), "{err}");
        let small = Checkpoint {
            replay: None,
            ..anchored
        };
        assert_eq!(Checkpoint::from_bytes(&small.to_bytes()).unwrap(), small);
    }

    #[test]
    fn atomic_save_and_load() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ck.bin");
        let ck = sample();
        ck.save(&path).unwrap();
        ck.save(&path).unwrap();
        assert_eq!(Checkpoint::load(&path).unwrap(), ck);
        let leftovers = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(leftovers, 1, "temp file left behind");
    }
}
