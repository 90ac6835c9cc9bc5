//! What a `.dsr` model file or a training checkpoint holds, as text (`dsrnet inspect`
//! prints it; the pipeline's model cards quote it).

use dsrnet_runtime::Model;

use crate::checkpoint::{looks_like_checkpoint, Checkpoint};
use crate::config::TrainConfig;

/// The human-readable description `inspect` prints.
pub fn describe(bytes: &[u8]) -> anyhow::Result<String> {
    let mut s = String::new();
    if looks_like_checkpoint(bytes) {
        let ck = Checkpoint::from_bytes(bytes)?;
        let cfg = TrainConfig::from_toml_str(&ck.config_toml)?;
        let c = ck.counters;
        s += &format!(
            "training checkpoint, format version {}\n",
            crate::checkpoint::FORMAT_VERSION
        );
        let sizes = crate::swarm::SwarmSizes::of(&cfg)?;
        s += &format!(
            "  run: {} ({:?}, {} UAVs{})\n",
            cfg.run_name(),
            cfg.learner,
            sizes.describe(),
            if sizes.is_mixed() {
                ", drawn per episode"
            } else {
                ""
            }
        );
        s += &format!(
            "  agent: d_model {}, heads {}, MLP {:?}; {} parameters\n",
            cfg.agent.d_model,
            cfg.agent.n_heads,
            cfg.agent.mlp_hidden,
            ck.agent.online.len()
        );
        s += &format!("  mixer: {} parameters\n", ck.mixer.online.len());
        s += &format!(
            "  optimizer: {:?}, lr {}, {} steps\n",
            ck.optimizer.kind, ck.optimizer.lr, ck.optimizer.n_steps
        );
        s += &format!(
            "  counters: {} env steps, {} episodes, {} updates\n",
            c.env_steps, c.episodes, c.updates
        );
        match &ck.replay {
            Some(r) => {
                s += &format!(
                    "  replay: {} of {} episodes\n",
                    r.episodes.len(),
                    r.capacity
                )
            }
            None => s += "  replay: not stored\n",
        }
        s += &format!("  size: {} bytes\n", bytes.len());
    } else {
        let mut buffer =
            vec![0.0f32; Model::required_buffer_len(bytes).map_err(|e| anyhow::anyhow!("{e}"))?];
        let model =
            Model::from_bytes_or_copy(bytes, &mut buffer).map_err(|e| anyhow::anyhow!("{e}"))?;
        let a = model.architecture();
        s += "dsr model\n";
        s += &format!(
            "  architecture: d_model {}, heads {}, MLP {:?}, d_own {}, d_ent {}, actions {}\n",
            a.d_model,
            a.n_heads,
            a.mlp_hidden.as_slice(),
            a.d_own,
            a.d_ent,
            a.n_actions
        );
        // Only the new option is named, so a shared model's description is unchanged.
        if a.attention() != dsrnet_runtime::Attention::Shared {
            s += &format!(
                "  attention: {} (format version {})\n",
                a.attention(),
                a.attention().format_version()
            );
        }
        // Likewise only set 2 is named: set-1 descriptions are unchanged.
        if a.action_set() != dsrnet_runtime::ActionSet::V1 {
            s += &format!(
                "  action set: {} (hover, eight directions at full and at half speed)\n",
                a.action_set()
            );
        }
        s += &format!("  parameters: {}\n", model.param_count());
        s += &format!(
            "  size: {} bytes ({} bytes of weights)\n",
            bytes.len(),
            4 * model.param_count()
        );
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::describe;
    use dsrnet_runtime::{random_model_bytes, Architecture, Attention};

    #[test]
    fn per_kind_models_say_so_and_shared_ones_are_described_as_before() {
        let shared = describe(&random_model_bytes(&Architecture::student(), 1).unwrap()).unwrap();
        assert!(!shared.contains("attention"), "{shared}");
        let arch = Architecture::student().with_attention(Attention::PerKind);
        let pk = describe(&random_model_bytes(&arch, 1).unwrap()).unwrap();
        assert!(
            pk.contains("attention: per-kind (format version 2)"),
            "{pk}"
        );
        assert!(pk.contains("parameters: 4313"), "{pk}");
    }

    #[test]
    fn set_2_models_say_so_and_set_1_ones_are_described_as_before() {
        let v1 = describe(&random_model_bytes(&Architecture::student(), 1).unwrap()).unwrap();
        assert!(!v1.contains("action set"), "{v1}");
        assert!(v1.contains("actions 9"), "{v1}");
        let arch = Architecture::student().with_action_set(dsrnet_runtime::ActionSet::V2);
        let v2 = describe(&random_model_bytes(&arch, 1).unwrap()).unwrap();
        assert!(v2.contains("actions 17"), "{v2}");
        assert!(v2.contains("action set: 2 ("), "{v2}");
        assert!(v2.contains("parameters: 4321"), "{v2}");
    }
}
