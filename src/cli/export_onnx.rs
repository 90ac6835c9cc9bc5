//! `dsrnet export-onnx`: a `.dsr` policy as a standard ONNX graph (`dsrnet-onnx`).
//!
//! ```text
//! dsrnet export-onnx models/pathway-v1/student.dsr student.onnx
//! ```
//! Inputs `own (batch, 13)`, `entities (batch, 16, 10)`, `kind (batch, 16)`, `mask (batch,
//! 16)`, output `q_values (batch, 9)`; see `docs/PYTHON.md`.

use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `dsrnet export-onnx`.
#[derive(clap::Args, Debug)]
pub struct ExportOnnxArgs {
    /// The `.dsr` model to export.
    pub model: PathBuf,
    /// Where to write the ONNX file.
    pub out: PathBuf,
}

/// Runs `dsrnet export-onnx`.
pub fn run(args: &ExportOnnxArgs) -> anyhow::Result<()> {
    let dsr =
        std::fs::read(&args.model).with_context(|| format!("reading {}", args.model.display()))?;
    let onnx = dsrnet_onnx::export_dsr(&dsr)
        .with_context(|| format!("exporting {}", args.model.display()))?;
    std::fs::write(&args.out, &onnx).with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {} ({} bytes)", args.out.display(), onnx.len());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_the_library_export_and_rejects_a_corrupt_file() {
        let dir = tempfile::tempdir().unwrap();
        let dsr = dsrnet_runtime::random_model_bytes(&dsrnet_runtime::Architecture::student(), 2)
            .unwrap();
        let model = dir.path().join("m.dsr");
        std::fs::write(&model, &dsr).unwrap();
        let out = dir.path().join("m.onnx");
        run(&ExportOnnxArgs {
            model: model.clone(),
            out: out.clone(),
        })
        .unwrap();
        assert_eq!(
            std::fs::read(&out).unwrap(),
            dsrnet_onnx::export_dsr(&dsr).unwrap()
        );

        std::fs::write(&model, b"garbage").unwrap();
        let err = run(&ExportOnnxArgs { model, out }).unwrap_err();
        assert!(
            format!("{err:#}").contains("cannot load the model"),
            "{err:#}"
        );
    }
}
