//! Raw observations: what one UAV senses about itself and its surroundings.
//!
//! All vectors are in the world frame (x east along the corridor, y north, z up), metres and
//! metres per second. The sim produces these types and a UAV's perception stack would too;
//! [`crate::featurize()`] turns them into the network's feature vectors.

/// What kind of thing a sensed entity is; each kind has its own embedding in the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EntityKind {
    /// Another UAV of the swarm (a cooperative, reciprocal agent).
    Uav,
    /// A non-cooperative obstacle: a moving ball, or the nearest point of a pillar.
    Obstacle,
}

impl EntityKind {
    /// Stable index of the kind (0 = Uav, 1 = Obstacle), used by the model's kind tables.
    pub const fn index(self) -> usize {
        match self {
            EntityKind::Uav => 0,
            EntityKind::Obstacle => 1,
        }
    }
}

/// One sensed entity, relative to the observing UAV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Entity {
    /// Neighbour or obstacle.
    pub kind: EntityKind,
    /// Centre of the entity minus centre of the observer, world frame, metres.
    pub rel_pos_m: [f32; 3],
    /// Velocity of the entity minus velocity of the observer, world frame, m/s.
    pub rel_vel_mps: [f32; 3],
    /// Radius of the entity's bounding sphere, metres (0 for a point, e.g. a pillar's nearest point).
    pub radius_m: f32,
}

/// The observing UAV's own state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OwnState {
    /// Own velocity, world frame, m/s.
    pub vel_mps: [f32; 3],
    /// Goal position minus own position, world frame, metres.
    pub goal_rel_m: [f32; 3],
    /// Free distance from own centre to the flight box's faces, metres:
    /// `[x_low, x_high, y_low, y_high, z_low, z_high]` (in the corridor: end walls, side walls,
    /// floor, ceiling). Negative means outside the box.
    pub wall_clearance_m: [f32; 6],
    /// Own bounding-sphere radius, metres.
    pub radius_m: f32,
}

/// One UAV's raw observation: own state plus any number of sensed entities.
///
/// The entity slice may hold more entities than the network's capacity; the featurizer keeps
/// the nearest of each kind (ties broken by position in the slice), so the result does not
/// depend on anything but the slice's contents and order.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// Own state.
    pub own: OwnState,
    /// Sensed entities, any order, any count.
    pub entities: &'a [Entity],
}
