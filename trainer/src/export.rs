//! Writing the agent network to a runtime `.dsr` file. The bytes come from
//! [`DsrNet::export_dsr`] (the runtime's own writer, which re-validates what it wrote, so
//! every exported file loads on the UAV); this module only puts them on disk atomically.

use std::path::Path;

use anyhow::Context;

use crate::nn::DsrNet;

/// Writes `net` to `path` as `.dsr` (atomically: a reader never sees half a file).
pub fn export_dsr(net: &DsrNet, path: &Path) -> anyhow::Result<()> {
    let bytes = net
        .export_dsr()
        .with_context(|| format!("exporting the network for {}", path.display()))?;
    crate::checkpoint::write_atomic(path, &bytes)
        .with_context(|| format!("writing {}", path.display()))
}
