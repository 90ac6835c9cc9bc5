//! Policy distillation: compress a trained DSRNet teacher (a `.dsr` file) into a small
//! student DSRNet by gradient-based policy distillation (`docs/DISTILLATION.md`).
//!
//! 1. [`collect`] (driven round by round by [`dagger`]): fly the swarm at N = 2..32 on training seeds and label every flying UAV's
//!    features with the teacher's Q-values (through the runtime); from round 1 on the
//!    student flies part of the decisions (DAgger β-mixture), the labels stay the teacher's.
//! 2. [`dataset`]: aggregate everything in a bounded reservoir, held-out split by episode.
//! 3. [`train`]: minibatch Adam on one of the [`loss`]es — KL on the τ-sharpened teacher
//!    distribution (default), NLL on the teacher's argmax, or MSE on the Q-values.
//! 4. Optionally final fits on the whole dataset ([`fit`]: fresh or from the DAgger student,
//!    several seeds on parallel threads, plus the loss comparison), and [`select`] among them
//!    and the DAgger student on validation worlds.
//! 5. [`run`]: the whole pipeline, export of `student.dsr`, evaluation of teacher and
//!    student through `Model::decide` and [`report`] (the `dsrnet distill` command parses
//!    its flags into a [`DistillConfig`] and calls [`distill`]).
//!
//! ```no_run
//! use dsrnet_trainer::distill::{distill, DistillConfig, DistillOptions};
//! use dsrnet_trainer::progress::Silent;
//! let teacher = std::fs::read("models/pathway-v1/teacher.dsr")?;
//! let opts = DistillOptions {
//!     out_dir: "runs/distill".into(),
//!     compare_losses: false,
//!     teacher_name: "teacher.dsr".into(),
//!     jobs: 2,
//! };
//! let summary = distill(&DistillConfig::default(), &teacher, &opts, &Silent)?;
//! println!("agreement {:.3}", summary.held_out.agreement);
//! # Ok::<(), anyhow::Error>(())
//! ```

pub mod collect;
pub mod config;
pub mod dagger;
pub mod dataset;
pub mod eval;
pub mod fit;
pub mod loss;
pub mod report;
pub mod run;
pub mod select;
pub mod train;

pub use collect::{Behaviour, CollectPlan, CollectStats, Teacher};
pub use config::{
    candidate_seed, parse_student_spec, DistillConfig, DistillConfigError, FinalFit, FitStart,
};
pub use dataset::{Dataset, Sample, StratifiedReservoir};
pub use loss::{batch_loss_and_grad, weighted_batch_loss_and_grad, DistillLoss, SampleWeighting};
pub use run::{distill, DistillOptions, DistillSummary};
pub use select::Selection;
pub use train::{held_out_stats, HeldOutStats, StudentTrainer, TrainSettings};
