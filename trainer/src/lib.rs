//! The DSRNet-QMIX trainer (see issue 4).
