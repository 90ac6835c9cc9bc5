//! The DSRNet-QMIX trainer: a library that trains, transfers and distills the DSRNet agent
//! network on the `dsrnet-sim` world and exports it as a runtime `.dsr` file.
//!
//! Roles as PyMARL splits them: [`env`](mod@env) (the sim world of a scenario), [`controller`]
//! (batched ε-greedy acting), [`runner`] (collecting episodes), [`replay`] (episode buffer),
//! [`learner`] (QMIX and independent Double DQN updates), [`nn`] (agent network and mixer,
//! with hand-written backward passes), plus [`config`] (one typed [`config::TrainConfig`]),
//! [`optim`], [`swarm`] (the swarm size of each training episode), [`train`] (the loop),
//! [`eval`], [`logger`], [`checkpoint`], [`best`], [`export`], [`inspect`] and [`distill`]
//! (teacher → student).
//!
//! What it is not: a command line. It parses no arguments and draws no progress bars; the
//! `dsrnet` binary does both and calls the plain entry points here ([`train::train`],
//! [`train::transfer`], [`distill::distill`], [`inspect::describe`]), which report progress
//! through the [`progress::Progress`] callbacks. Nor is it a general deep-learning framework:
//! the network is fixed and small, and every layer's backward pass is written by hand.
//!
//! ```no_run
//! use dsrnet_trainer::config::TrainConfig;
//! use dsrnet_trainer::progress::Silent;
//! use dsrnet_trainer::train::{train, TrainOptions};
//! let opts = TrainOptions { out_dir: "runs/teacher".into(), resume: false };
//! let summary = train(TrainConfig::default(), &opts, Some(10_000), &Silent)?;
//! println!("last validation success {:?}", summary.last_eval_success);
//! # Ok::<(), anyhow::Error>(())
//! ```
//!
//! Features: `clap` derives `clap::ValueEnum` on the configs' choice enums, for a command
//! line that offers them (off by default).
#![deny(missing_docs)]

pub mod best;
pub mod checkpoint;
pub mod config;
pub mod controller;
pub mod distill;
pub mod env;
pub mod eval;
pub mod export;
pub mod inspect;
pub mod learner;
pub mod logger;
pub mod nn;
pub mod optim;
pub mod phases;
pub mod progress;
pub mod replay;
pub mod rng;
pub mod runner;
pub mod schedule;
pub mod swarm;
pub mod train;
