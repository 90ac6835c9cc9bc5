//! The DSRNet-QMIX trainer (see issue 4).
//!
//! Roles as PyMARL splits them: [`env`] (the sim world of a scenario), [`controller`]
//! (batched ε-greedy acting), [`runner`] (collecting episodes), [`replay`] (episode buffer),
//! [`learner`] (QMIX and independent Double DQN updates), [`nn`] (agent network and mixer),
//! plus [`config`] (one typed [`config::TrainConfig`]), [`optim`], [`train`] (the loop),
//! [`eval`], [`logger`], [`checkpoint`], [`export`] and the [`cli`].
#![deny(missing_docs)]

pub mod best;
pub mod checkpoint;
pub mod cli;
pub mod config;
pub mod controller;
pub mod distill;
pub mod env;
pub mod eval;
pub mod export;
pub mod learner;
pub mod logger;
pub mod nn;
pub mod optim;
pub mod replay;
pub mod rng;
pub mod runner;
pub mod schedule;
pub mod train;
