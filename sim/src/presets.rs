//! The named scenarios: the one place a name (`pathway-v1-noise`, …) becomes a
//! [`ScenarioConfig`]. The CLI, the trainer's config and the Python bindings all resolve
//! names through [`Preset`], so a preset is defined once.
//!
//! The robustness presets are `pathway-v1` with one assumption of a method broken each
//! (`docs/WORLD.md`, "Robustness presets"): ORCA assumes exact, current positions and
//! velocities of reciprocal neighbours; the learned policies were trained on exact, current
//! observations of cooperative UAVs among 6 slow balls.

use crate::config::{Robustness, ScenarioConfig};

impl ScenarioConfig {
    /// `pathway-v1` with Gaussian noise on every sensed entity: σ 0.25 m on each component of
    /// the relative position, σ 0.25 m/s on each of the relative velocity (mid-range of a
    /// UWB / vision relative-localisation error). The world is `pathway-v1`'s.
    pub fn pathway_v1_noise() -> Self {
        let noise = Robustness {
            pos_noise_sigma_m: 0.25,
            vel_noise_sigma_mps: 0.25,
            ..Robustness::default()
        };
        Self::pathway_v1_with("pathway-v1-noise", noise)
    }

    /// `pathway-v1` whose sensed entities arrive 3 steps (0.3 s) late; the own state is
    /// current. The world is `pathway-v1`'s.
    pub fn pathway_v1_latency() -> Self {
        let latency = Robustness {
            latency_steps: 3,
            ..Robustness::default()
        };
        Self::pathway_v1_with("pathway-v1-latency", latency)
    }

    /// `pathway-v1` in which a quarter of the UAVs (at least one) are non-cooperative
    /// intruders flying straight at their goal; they are left out of the metrics. The world
    /// (starts, goals, pillars, balls) is `pathway-v1`'s.
    pub fn pathway_v1_intruders() -> Self {
        let intruders = Robustness {
            intruder_fraction: 0.25,
            ..Robustness::default()
        };
        Self::pathway_v1_with("pathway-v1-intruders", intruders)
    }

    /// `pathway-v1`'s world under `robustness`, called `name`.
    fn pathway_v1_with(name: &'static str, robustness: Robustness) -> Self {
        ScenarioConfig {
            name,
            robustness,
            ..ScenarioConfig::pathway_v1()
        }
    }

    /// `pathway-v1` with 18 balls instead of 6, at 1.0–2.0 m/s instead of 0.5–1.5 m/s (the
    /// fastest as fast as a UAV, so it cannot be outrun). A different world: more balls
    /// change every later draw of the seed's generation.
    pub fn pathway_v1_dense() -> Self {
        ScenarioConfig {
            name: "pathway-v1-dense",
            n_balls: 18,
            ball_speed_mps: [1.0, 2.0],
            ..ScenarioConfig::pathway_v1()
        }
    }
}

/// A named scenario. With the `clap` feature it is a command-line value enum whose names
/// are [`Preset::name`] and whose help is each variant's doc (so the docs below are written
/// for `dsrnet eval --help`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[non_exhaustive]
pub enum Preset {
    /// The frozen benchmark.
    PathwayV1,
    /// pathway-v1 without pillars and balls (a training curriculum stage, not the benchmark).
    PathwayV1NoObstacles,
    /// pathway-v1's worlds, with Gaussian noise (σ 0.25 m, 0.25 m/s) on every sensed UAV's
    /// and obstacle's relative position and velocity; breaks ORCA's exact-state assumption.
    PathwayV1Noise,
    /// pathway-v1's worlds, the sensed UAVs and obstacles 3 steps (0.3 s) old, own state
    /// current; breaks the assumption that neighbours are where they are seen.
    PathwayV1Latency,
    /// pathway-v1's worlds, a quarter of the UAVs (at least one) flying straight at their
    /// goal without yielding, left out of the metrics; breaks ORCA's reciprocity.
    PathwayV1Intruders,
    /// 18 balls at 1.0–2.0 m/s instead of 6 at 0.5–1.5 m/s (other worlds than pathway-v1's);
    /// more and faster traffic than the policies were trained in.
    PathwayV1Dense,
}

impl Preset {
    /// Every preset, the benchmark first.
    pub const ALL: [Preset; 6] = [
        Preset::PathwayV1,
        Preset::PathwayV1NoObstacles,
        Preset::PathwayV1Noise,
        Preset::PathwayV1Latency,
        Preset::PathwayV1Intruders,
        Preset::PathwayV1Dense,
    ];

    /// The preset's config.
    pub fn config(self) -> ScenarioConfig {
        match self {
            Preset::PathwayV1 => ScenarioConfig::pathway_v1(),
            Preset::PathwayV1NoObstacles => ScenarioConfig::pathway_v1().without_obstacles(),
            Preset::PathwayV1Noise => ScenarioConfig::pathway_v1_noise(),
            Preset::PathwayV1Latency => ScenarioConfig::pathway_v1_latency(),
            Preset::PathwayV1Intruders => ScenarioConfig::pathway_v1_intruders(),
            Preset::PathwayV1Dense => ScenarioConfig::pathway_v1_dense(),
        }
    }

    /// Its name, which is also its config's `name` (`pathway-v1-noise`, …).
    pub fn name(self) -> &'static str {
        self.config().name
    }

    /// The preset called `name`, if any.
    pub fn from_name(name: &str) -> Option<Preset> {
        Preset::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Every name, comma-separated, for error messages.
    pub fn names() -> String {
        Preset::ALL.map(Preset::name).join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_validates_and_is_found_by_its_name() {
        for p in Preset::ALL {
            assert!(p.config().validate().is_ok(), "{p:?}");
            assert_eq!(Preset::from_name(p.name()), Some(p));
        }
        assert_eq!(Preset::from_name("pathway-v2"), None);
        assert!(Preset::names().starts_with("pathway-v1, pathway-v1-no-obstacles, "));
    }

    #[test]
    fn pathway_v1_has_no_robustness_faults() {
        assert_eq!(
            ScenarioConfig::pathway_v1().robustness,
            Robustness::default()
        );
        assert!(!ScenarioConfig::pathway_v1().robustness.corrupts_sensing());
    }

    /// Each robustness preset changes only what its doc says, relative to `pathway-v1`.
    #[test]
    fn robustness_presets_change_only_their_part() {
        let base = ScenarioConfig::pathway_v1();
        let same_world = |c: &ScenarioConfig| ScenarioConfig {
            name: base.name,
            robustness: Robustness::default(),
            ..c.clone()
        };
        for c in [
            ScenarioConfig::pathway_v1_noise(),
            ScenarioConfig::pathway_v1_latency(),
            ScenarioConfig::pathway_v1_intruders(),
        ] {
            assert_eq!(same_world(&c), base, "{}", c.name);
            assert_ne!(c.robustness, Robustness::default());
        }
        let dense = ScenarioConfig::pathway_v1_dense();
        assert!(dense.n_balls > base.n_balls);
        assert!(dense.ball_speed_mps[0] > base.ball_speed_mps[0]);
        assert!(dense.ball_speed_mps[1] > base.ball_speed_mps[1]);
        assert_eq!(dense.robustness, Robustness::default());
        assert_eq!(
            ScenarioConfig {
                name: base.name,
                n_balls: base.n_balls,
                ball_speed_mps: base.ball_speed_mps,
                ..dense
            },
            base
        );
    }

    #[test]
    fn bad_robustness_values_are_rejected_with_the_field() {
        let field = |r: Robustness| match (ScenarioConfig {
            robustness: r,
            ..ScenarioConfig::pathway_v1()
        })
        .validate()
        {
            Err(crate::SimError::InvalidConfig { field, .. }) => field,
            other => panic!("accepted: {other:?}"),
        };
        let r = Robustness::default;
        for sigma in [-0.1, f32::NAN, f32::INFINITY, 11.0] {
            assert_eq!(
                field(Robustness {
                    pos_noise_sigma_m: sigma,
                    ..r()
                }),
                "robustness.pos_noise_sigma_m"
            );
            assert_eq!(
                field(Robustness {
                    vel_noise_sigma_mps: sigma,
                    ..r()
                }),
                "robustness.vel_noise_sigma_mps"
            );
        }
        assert_eq!(
            field(Robustness {
                latency_steps: crate::config::MAX_LATENCY_STEPS + 1,
                ..r()
            }),
            "robustness.latency_steps"
        );
        for f in [-0.01, 1.01, f32::NAN] {
            assert_eq!(
                field(Robustness {
                    intruder_fraction: f,
                    ..r()
                }),
                "robustness.intruder_fraction"
            );
        }
        // The ends of every range are accepted.
        let edge = Robustness {
            pos_noise_sigma_m: 10.0,
            vel_noise_sigma_mps: 0.0,
            latency_steps: crate::config::MAX_LATENCY_STEPS,
            intruder_fraction: 1.0,
        };
        assert!(edge.validate().is_ok());
    }
}
