//! The game with the vehicle's bounds (DESIGN.md §10): the operator saturates at the rotors'
//! authority about hover, and the adversary is held to a box of half of it. Near γ* this is
//! what keeps the game well posed: the same mission with the box opened (an unbounded
//! adversary against the bounded operator) diverges within a second.

use saddle_lab::scenario::{self, fly};
use saddle_quad::controllers::learned::Learning;

fn main_at(gamma: f64, extra: &str) -> scenario::Scenario {
    let path = scenario::shipped_dir().join("paper").join("main.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("gamma = 4.0", &format!("gamma = {gamma}\n{extra}"));
    scenario::parse(&text, "main.toml").unwrap()
}

/// At γ = 1.05 (γ* = 1.000) with the default bounds the main mission completes, learns
/// (the critic ends within 5 % of the hover GARE at that γ: the value near the reference,
/// where neither player saturates, is the GARE quadratic), and every applied adversary
/// input stays in the box.
#[test]
fn near_gamma_star_the_bounded_game_learns_and_the_adversary_stays_in_its_box() {
    let s = main_at(1.05, "");
    let f = fly::fly(&s, None).unwrap();
    assert!(!f.metrics.diverged, "{:?}", f.result.status);
    assert_eq!(f.stack.map(|d| d.learning()), Some(Learning::Learned));
    let (_, end) = f.critic_rel_error.unwrap();
    assert!(end < 0.05, "critic {end}");
    let bound = s.vehicle.hover_authority().map(|b| 0.5 * b);
    for row in &f.result.log.rows {
        for (v, b) in row.u_a.iter().zip(bound) {
            assert!(v.abs() <= b, "t = {}: {v} outside {b}", row.t);
        }
    }
    // The box binds: the learned worst case asks for more at the start (24 m away).
    assert!(f
        .result
        .log
        .rows
        .iter()
        .any(|r| (r.u_a[1].abs() - bound[1]).abs() < 1e-12));
}

/// The same mission with the adversary's box opened diverges within a second (measured
/// 0.49 s): its worst case `γ⁻²kᵀ∇V` asks for many times the operator's torque bound.
#[test]
fn an_unbounded_adversary_beats_the_bounded_operator_near_gamma_star() {
    let s = main_at(1.05, "adversary_bound = [inf, inf, inf, inf]")
        .with_duration(2.0)
        .unwrap();
    let f = fly::fly(&s, None).unwrap();
    let t = f.result.status.stopped_at().expect("diverges");
    assert!(t < 1.0, "diverged at {t}");
}

/// `HoverGame::unsaturated_scale`: at the scaled box's worst corner for each channel (the
/// signs of that channel's gain row) the GARE saddle point asks for at most each bound, and
/// exactly the bound on the binding channel; infinite bounds leave the box as it is. The
/// identity is `|(K e)_j| = Σ_i |K_ji| s h_i` at that corner, so round-off (1e-12) is the
/// tolerance.
#[test]
fn the_unsaturated_scale_puts_the_saddle_point_on_the_binding_bound() {
    use saddle_lab::quad_game::{GameSettings, HoverGame};
    use saddle_quad::controllers::learned::SAMPLE_BOX;
    let plant = saddle_quad::dynamics::Plant::bebop2();
    let ub = plant.vehicle().hover_authority();
    let ab = ub.map(|b| 0.5 * b);
    for gamma in [1.05, 1.5, 4.0] {
        let g = HoverGame::new(
            &plant,
            GameSettings {
                gamma,
                ..Default::default()
            },
        )
        .unwrap();
        let s = g.unsaturated_scale(&SAMPLE_BOX, &ub, &ab);
        assert!(s > 0.0 && s <= 1.0, "{s}");
        let mut binding: f64 = 0.0;
        for (gain, bounds) in [(&g.solution.k, &ub), (&g.solution.l, &ab)] {
            for (j, b) in bounds.iter().enumerate() {
                let corner: Vec<f64> = (0..12)
                    .map(|i| gain[(j, i)].signum() * s * SAMPLE_BOX[i])
                    .collect();
                let v: f64 = (0..12).map(|i| gain[(j, i)] * corner[i]).sum();
                assert!(
                    v.abs() <= b * (1.0 + 1e-12),
                    "γ {gamma} channel {j}: {v} > {b}"
                );
                binding = binding.max(v.abs() / b);
            }
        }
        if s < 1.0 {
            assert!((binding - 1.0).abs() < 1e-12, "γ {gamma}: {binding}");
        }
        assert_eq!(
            g.unsaturated_scale(&SAMPLE_BOX, &[f64::INFINITY; 4], &[f64::INFINITY; 4]),
            1.0
        );
    }
}
