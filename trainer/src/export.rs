//! Export of the agent network to a runtime `.dsr` file, through the runtime's own writer
//! (which re-validates what it wrote), so every exported file loads on the UAV.

use std::path::Path;

use anyhow::Context;
use dsrnet_runtime::{write_model, Architecture};

use crate::nn::{DsrNet, ParametersExt};

/// The `.dsr` bytes of `net`.
pub fn dsr_bytes(net: &DsrNet) -> anyhow::Result<Vec<u8>> {
    let cfg = net.config();
    let narrow = |x: usize, what: &str| {
        u16::try_from(x).with_context(|| format!("{what} {x} does not fit the model format"))
    };
    let hidden = cfg
        .mlp_hidden
        .iter()
        .map(|&h| narrow(h, "MLP width"))
        .collect::<anyhow::Result<Vec<u16>>>()?;
    let arch = Architecture::new(
        narrow(cfg.d_model, "d_model")?,
        narrow(cfg.n_heads, "n_heads")?,
        &hidden,
    )
    .map_err(|e| anyhow::anyhow!("architecture not supported by the runtime: {e}"))?;
    let tensors = net.named_tensors();
    let refs: Vec<(&str, &[f32])> = tensors
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    write_model(&arch, &refs).map_err(|e| anyhow::anyhow!("writing the model failed: {e}"))
}

/// Writes `net` to `path` as `.dsr` (atomically).
pub fn export_dsr(net: &DsrNet, path: &Path) -> anyhow::Result<()> {
    let bytes = dsr_bytes(net)?;
    crate::checkpoint::write_atomic(path, &bytes)
        .with_context(|| format!("writing {}", path.display()))
}
