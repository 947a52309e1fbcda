//! The SE(3) baseline keeps the mission's 40° tilt limit (DESIGN.md §3) under the adversary of
//! the baselines study: the shipped `scenarios/paper/cmp_se3.toml` (the hover-GARE worst case
//! `u_a = γ⁻² Dᵀ P e`, actuator-matched, norm-bounded at its value at the learned
//! controller's error clip, on the paper's circle from the paper's start, 24 m below it).
//!
//! Why: without its thrust floor the controller braked the climb with zero collective thrust
//! while `b3_d` sat on its 36° cap, the adversary's torques met rotors that could not push back,
//! and the vehicle reached 47.7° at t = 2.13 s; with the floor alone, rotor clamping distorted
//! the torques and it reached 38.6°; with attitude-priority allocation as well, 31.0° at
//! t = 1.86 s (se3.rs module docs). The limit is a hard bound, so no tolerance: the tilt over
//! every control period must be at most 40°.

use saddle_lab::scenario;
use saddle_lab::sim::SimStatus;
use saddle_quad::flatness::DEFAULT_MAX_TILT;
use std::path::Path;

#[test]
fn se3_respects_the_tilt_limit_under_the_bounded_worst_case_adversary() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/cmp_se3.toml");
    // The tilt peaks while the climb from the start is braked (measured: t ≈ 1.9-2.1 s, with a
    // second, smaller swing when the altitude overshoots); 10 s covers both and the settling
    // onto the circle, and keeps the debug build fast.
    let s = scenario::load(&file).unwrap().with_duration(10.0).unwrap();
    let f = scenario::fly::fly(&s, None).unwrap_or_else(|e| panic!("{e}"));
    let r = &f.result;
    let peak = r
        .log
        .rows
        .iter()
        .max_by(|a, b| a.tilt.total_cmp(&b.tilt))
        .unwrap();
    println!(
        "se3 under the bounded GARE adversary: max tilt {:.2} deg at t = {:.3} s (u = {:?}, u_a = {:?})",
        r.stats.max_tilt.to_degrees(),
        peak.t,
        peak.u,
        peak.u_a,
    );
    assert!(matches!(r.status, SimStatus::Completed), "{:?}", r.status);
    // The adversary must be active at the peak, or the test would not exercise it.
    assert!(peak.u_a.iter().any(|x| x.abs() > 0.1), "{:?}", peak.u_a);
    assert!(
        r.stats.max_tilt <= DEFAULT_MAX_TILT,
        "max tilt {} deg",
        r.stats.max_tilt.to_degrees()
    );
}

/// The attitude-priority allocation is what keeps the margin: the same flight with the plain
/// per-rotor clamp (`controller.attitude_priority = false`) peaks higher. Measured over 60 s:
/// 31.0° with it, 38.6° without; both are printed.
#[test]
fn attitude_priority_lowers_the_peak_tilt() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/cmp_se3.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let peak = |extra: &str| {
        let edited = text.replace("[controller]\n", &format!("[controller]\n{extra}"));
        let s = scenario::parse(&edited, "cmp_se3_allocation")
            .unwrap()
            .with_duration(10.0)
            .unwrap();
        let f = scenario::fly::fly(&s, None).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            matches!(f.result.status, SimStatus::Completed),
            "{:?}",
            f.result.status
        );
        f.result.stats.max_tilt.to_degrees()
    };
    let (on, off) = (peak(""), peak("attitude_priority = false\n"));
    println!(
        "se3 peak tilt: {on:.2} deg with attitude priority, {off:.2} deg with the plain clamp"
    );
    assert!(on < off - 1.0, "with {on} deg, without {off} deg");
}
