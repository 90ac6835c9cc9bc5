//! The DSRNet-QMIX trainer (see issue 4).
#![deny(missing_docs)]

pub mod nn;
