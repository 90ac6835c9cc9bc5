//! pathway-v1 must not be trivial: flying straight at 32 UAVs loses many UAVs to collisions,
//! and ORCA avoids clearly more UAV–UAV collisions than flying straight.

use dsrnet_sim::baselines::{Orca, OrcaConfig, Straight};
use dsrnet_sim::{evaluate, ScenarioConfig};

#[test]
fn straight_fails_often_at_32_and_orca_does_clearly_better() {
    let c = ScenarioConfig::pathway_v1();
    let straight = evaluate(&mut Straight, &c, 32, 20).unwrap();
    let orca = evaluate(&mut Orca::new(OrcaConfig::default()), &c, 32, 20).unwrap();
    eprintln!("straight: {straight:?}\norca: {orca:?}");
    assert!(
        straight.success.value < 0.5,
        "straight success {}",
        straight.success.value
    );
    // Clearly better: the intervals do not overlap.
    assert!(
        orca.uav_uav_safe.low > straight.uav_uav_safe.high,
        "orca {:?} vs straight {:?}",
        orca.uav_uav_safe,
        straight.uav_uav_safe
    );
}
