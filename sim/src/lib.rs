//! The `pathway-v1` UAV swarm world (see issue 3).
