//! `report.md`: the defaults stated, a table per study, the figures embedded.

use crate::attack::BoundSource;
use crate::report::figures::Written;
use crate::report::summary::{RunSummary, Summary};
use crate::report::{ReportError, Study};
use std::fmt::Write as _;
use std::path::Path;

/// A study as the report presents it.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyInfo {
    /// The study, matching [`RunSummary::study`].
    pub key: Study,
    /// Section title.
    pub title: String,
    /// What the study does and how to read it (markdown).
    pub description: String,
    /// Figure stems shown under its table.
    pub figures: Vec<String>,
}

fn num(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => {
            if x != 0.0 && (x.abs() >= 1e5 || x.abs() < 10f64.powi(-(digits as i32))) {
                format!("{x:.2e}")
            } else {
                format!("{x:.digits$}")
            }
        }
        _ => "–".into(),
    }
}

fn row(r: &RunSummary) -> String {
    let critic = match (
        r.critic_rel_error_vs_gare_initial,
        r.critic_rel_error_vs_gare,
    ) {
        (None, None) => "–".to_string(),
        (a, b) => format!("{} → {}", num(a, 3), num(b, 3)),
    };
    // Least-squares updates the critic skipped (stack could not identify it; target with
    // negative value): a critic that did not move says why here.
    let skipped = [
        ("held", r.critic_held_updates),
        ("rejected", r.critic_rejected_targets),
    ]
    .iter()
    .filter_map(|(what, n)| n.filter(|n| *n > 0).map(|n| format!("{what} {n}")))
    .collect::<Vec<_>>();
    let critic = if skipped.is_empty() {
        critic
    } else {
        format!("{critic} ({})", skipped.join(", "))
    };
    let status = match (&r.error, &r.divergence) {
        (Some(e), _) => format!("**not flown** ({e})"),
        (None, Some(d)) => format!("**diverged** ({d})"),
        (None, None) if r.crash.is_some() => {
            format!("**crashed** ({})", r.crash.as_deref().unwrap_or_default())
        }
        (None, None) if r.critic_learned == Some(false) => "completed, **not learned**".into(),
        (None, None) => "completed".into(),
    };
    let in_region = match (r.l2_gain_slack_in_region_min, r.policy_region_entry_s) {
        (Some(m), Some(t)) => format!("{} (from {t:.2} s)", num(Some(m), 4)),
        _ => "–".into(),
    };
    format!(
        "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
        r.name,
        r.controller,
        status,
        num(r.rms_position_error_m, 3),
        num(r.max_position_error_m, 3),
        num(Some(r.max_tilt_deg), 1),
        num(r.attenuation_ratio, 3),
        critic,
        num(r.l2_gain_slack, 2),
        num(r.l2_gain_slack_gare_value, 2),
        in_region,
        num(Some(r.sim_time_s), 1),
        num(Some(r.real_time_factor), 1),
    )
}

/// The vehicles study's bound on the learned controller's RMS position error over the last
/// window (m): the tracking a user may expect of it on any shipped vehicle.
pub const VEHICLE_RMS_M: f64 = 0.05;

/// One acceptance check of the paper reproduction, evaluated on the summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// What is checked.
    pub what: String,
    /// Whether it holds; `None` when the runs it needs are missing.
    pub pass: Option<bool>,
    /// The measured numbers behind it.
    pub detail: String,
}

fn run<'a>(s: &'a Summary, name: &str) -> Option<&'a RunSummary> {
    s.runs.iter().find(|r| r.name == name)
}

/// The acceptance checks on the default learned controller, computed from the
/// summary (never asserted by hand).
pub fn checks(s: &Summary) -> Vec<Check> {
    let mut out = Vec::new();
    let tilt = s.settings.tilt_limit_deg;
    // The global study's random starts begin at up to 36° of tilt and 3 rad/s; its own
    // checks (`global_checks`) judge them.
    let learned: Vec<&RunSummary> = s
        .runs
        .iter()
        .filter(|r| r.controller == "learned" && r.error.is_none() && r.study != Study::Global)
        .collect();
    let paper = [Study::Main, Study::Noise, Study::Buffer];
    let paper_runs: Vec<&&RunSummary> = learned
        .iter()
        .filter(|r| paper.contains(&r.study))
        .collect();
    // A crash stops a run as surely as a divergence does.
    let diverged: Vec<String> = paper_runs
        .iter()
        .filter(|r| r.diverged || r.crash.is_some())
        .map(|r| match r.crash {
            Some(_) => format!("{} (crashed)", r.name),
            None => r.name.clone(),
        })
        .collect();
    out.push(Check {
        what: "default learned controller does not diverge in any of the paper's runs".into(),
        pass: (!paper_runs.is_empty()).then_some(diverged.is_empty()),
        detail: if diverged.is_empty() {
            format!("{} runs completed", paper_runs.len())
        } else {
            format!("diverged: {}", diverged.join(", "))
        },
    });
    let worst = learned
        .iter()
        .map(|r| r.max_tilt_deg)
        .fold(f64::NAN, f64::max);
    let over: Vec<&str> = learned
        .iter()
        .filter(|r| r.max_tilt_deg > tilt)
        .map(|r| r.name.as_str())
        .collect();
    out.push(Check {
        what: format!("default learned controller never exceeds {tilt}° tilt"),
        pass: (!learned.is_empty()).then_some(over.is_empty()),
        detail: if over.is_empty() {
            format!("largest tilt {worst:.1}°")
        } else {
            format!("above the limit: {}", over.join(", "))
        },
    });
    let main = run(s, "main");
    let critic = main.and_then(|m| {
        m.critic_rel_error_vs_gare
            .zip(m.critic_rel_error_vs_gare_initial)
    });
    out.push(Check {
        what: "main mission ends with the critic within 5 % of the hover GARE weights".into(),
        pass: critic.map(|c| c.0 <= 0.05),
        detail: critic.map_or("–".into(), |(f, i)| {
            format!("{:.1} % (from {:.1} %)", 100.0 * f, 100.0 * i)
        }),
    });
    let att = s
        .runs
        .iter()
        .find(|r| r.study == Study::Attenuation)
        .and_then(|r| r.attenuation_ratio);
    let g2 = s.settings.gamma * s.settings.gamma;
    out.push(Check {
        what: format!("attenuation ratio below γ² = {g2} on the attenuation test"),
        pass: att.map(|a| a < g2),
        detail: att.map_or("–".into(), |a| format!("{a:.3}")),
    });
    let slack = main.and_then(|m| {
        Some((
            m.l2_gain_slack_in_region_min?,
            m.policy_region_entry_s?,
            m.l2_gain_slack_in_region_worst_start?,
            m.l2_gain_slack?,
        ))
    });
    out.push(Check {
        what: "main run: L2-gain slack stays ≥ 0 where the policy is the game's (from the entry into the error clip; report::dissipation)"
            .into(),
        pass: slack.map(|(min, ..)| min >= 0.0),
        detail: slack.map_or("–".into(), |(min, t0, worst, whole)| {
            format!(
                "running minimum {} from t₀ = {t0:.2} s; worst over later starts {} (the learned adversary is the worst case, so the inequality is an equality up to the critic's error); from e(0), 24 m outside the clip: {whole:.1}",
                num(Some(min), 4),
                num(Some(worst), 4)
            )
        }),
    });
    let att_slack = s
        .runs
        .iter()
        .find(|r| r.study == Study::Attenuation)
        .and_then(|r| r.l2_gain_slack_in_region_min.zip(r.l2_gain_slack_in_region));
    out.push(Check {
        what: "attenuation test: L2-gain slack stays ≥ 0 (e(0) = 0, not the worst-case adversary)"
            .into(),
        pass: att_slack.map(|(m, _)| m >= 0.0),
        detail: att_slack.map_or("–".into(), |(m, end)| {
            format!(
                "running minimum {} (V̂(e(0)) = 0), final {}",
                num(Some(m), 4),
                num(Some(end), 3)
            )
        }),
    });
    let rms = run(s, "cmp_learned")
        .and_then(|r| r.rms_position_error_m)
        .zip(run(s, "cmp_hinf").and_then(|r| r.rms_position_error_m));
    out.push(Check {
        what: "RMS position error (last window) within 5 % of the saturated H∞ baseline or better"
            .into(),
        pass: rms.map(|(l, h)| l <= 1.05 * h),
        detail: rms.map_or("–".into(), |(l, h)| {
            format!("learned {l:.3e} m, H∞ {h:.3e} m")
        }),
    });
    let vehicles: Vec<&&RunSummary> = learned
        .iter()
        .filter(|r| r.study == Study::Vehicles)
        .collect();
    let failing: Vec<&str> = vehicles
        .iter()
        .filter(|r| {
            r.diverged
                || r.max_tilt_deg > tilt
                || !r.rms_position_error_m.is_some_and(|e| e <= VEHICLE_RMS_M)
        })
        .map(|r| r.name.as_str())
        .collect();
    out.push(Check {
        what: format!(
            "vehicles study: the learned controller completes on every vehicle with motor lag, \
             within {tilt}° and {} cm RMS over the last window",
            100.0 * VEHICLE_RMS_M
        ),
        pass: (!vehicles.is_empty()).then_some(failing.is_empty()),
        detail: if failing.is_empty() {
            let worst = vehicles
                .iter()
                .filter_map(|r| r.rms_position_error_m)
                .fold(0.0, f64::max);
            format!(
                "{} vehicles; largest RMS {}",
                vehicles.len(),
                num(Some(worst), 3)
            )
        } else {
            format!("failing: {}", failing.join(", "))
        },
    });
    let gamma_runs: Vec<&RunSummary> = s.runs.iter().filter(|r| r.study == Study::Gamma).collect();
    let unlearned: Vec<String> = gamma_runs
        .iter()
        .filter(|r| {
            r.error.is_some()
                || r.diverged
                || r.crash.is_some()
                || !r
                    .critic_rel_error_vs_gare
                    .is_some_and(|e| e <= GAMMA_CRITIC_TOLERANCE)
        })
        .map(|r| format!("γ = {}", r.gamma))
        .collect();
    out.push(Check {
        what: format!(
            "γ study: the online learner converges at every γ (critic within {} % of the hover \
             GARE at that γ)",
            100.0 * GAMMA_CRITIC_TOLERANCE
        ),
        pass: (!gamma_runs.is_empty()).then_some(unlearned.is_empty()),
        detail: if unlearned.is_empty() {
            let worst = gamma_runs
                .iter()
                .filter_map(|r| r.critic_rel_error_vs_gare)
                .fold(0.0, f64::max);
            format!(
                "{} levels; largest error {:.1} %",
                gamma_runs.len(),
                100.0 * worst
            )
        } else {
            format!("not converged: {}", unlearned.join(", "))
        },
    });
    if let Some(a) = &s.gamma_attack {
        let broken: Vec<String> = a
            .rows
            .iter()
            .filter(|r| !(r.diverged_at_s.is_none() && r.gain <= r.gamma))
            .map(|r| format!("γ = {} (gain {})", r.gamma, gain_text(r)))
            .collect();
        out.push(Check {
            what: "γ study: the empirical gain ≤ γ at every γ (eq. 62)".into(),
            pass: Some(broken.is_empty()),
            detail: if broken.is_empty() {
                format!("{} levels, ∫|u_a|² = {}", a.rows.len(), a.energy)
            } else {
                format!("the claim fails at {}", broken.join(", "))
            },
        });
    }
    if let Some(a) = &s.attack {
        let row = a.rows.iter().find(|r| r.controller == "learned");
        out.push(Check {
            what: "attack study: the learned controller's empirical gain ≤ γ (eq. 62)".into(),
            pass: row.map(|r| r.diverged_at_s.is_none() && r.gain <= r.gamma),
            detail: row.map_or("–".into(), |r| {
                let verdict = if r.diverged_at_s.is_none() && r.gain <= r.gamma {
                    String::new()
                } else {
                    "; the paper's claim fails on this plant, broken by ".into()
                };
                let attack = if verdict.is_empty() {
                    String::new()
                } else if r.pulse_gain == Some(r.gain) {
                    r.pulse.map_or(String::new(), |p| {
                        format!("a pulse of {:+.3} on channel {} for {} s", p[1], p[0], p[2])
                    })
                } else {
                    "a sum of windowed sinusoids (CMA-ES)".into()
                };
                format!(
                    "gain {}{} vs γ = {} (∫|u_a|² = {}, {} flights){verdict}{attack}",
                    num(Some(r.gain), 3),
                    r.diverged_at_s
                        .map_or(String::new(), |t| format!(" (diverged at {t:.3} s)")),
                    r.gamma,
                    a.energy,
                    r.flights
                )
            }),
        });
    }
    out.extend(global_checks(s));
    out
}

/// The value check's bound on the median relative error of `V̂(e₀)` against the rollout
/// return over the whole envelope.
pub const GLOBAL_VALUE_TOLERANCE: f64 = 0.1;

/// The dissipation inequality's allowance from `t = 0` against the worst-case adversary,
/// for which it is an equality up to the critic's error: `min_t s(0, t) >= −5 % V̂(e(0))`.
pub const GLOBAL_DISSIPATION_TOLERANCE: f64 = 0.05;

/// The bound on the flown value's Hessian at the reference against the hover GARE's `2P`
/// (relative, Frobenius): the near-reference game must survive the pre-training, to within
/// about twice the 1.7 % the quadratic critic reaches on the main mission.
pub const GLOBAL_HESSIAN_TOLERANCE: f64 = 0.03;

/// The global study's checks, of the pre-trained critic of the game with a saturating
/// position cost, in saturated coordinates with its unactuated value term, without the error
/// clip: the main mission and every random start (against the quadratic critic with and
/// without the clip, and the other critics), the value at held-out points, the dissipation
/// inequality from `t = 0` against the learned and the exogenous adversary, and the Hessian
/// at the reference. Each run's cost integral and each return is of its own game.
fn global_checks(s: &Summary) -> Vec<Check> {
    let tilt = s.settings.tilt_limit_deg;
    let of = |prefix: &str, controller: &str| -> Vec<&RunSummary> {
        s.runs
            .iter()
            .filter(|r| {
                r.study == Study::Global && r.name.starts_with(prefix) && r.controller == controller
            })
            .collect()
    };
    let flies = |r: &RunSummary| {
        r.error.is_none() && !r.diverged && r.crash.is_none() && r.max_tilt_deg <= tilt
    };
    // The deep critic without the governor: the saturating-position-cost game's file in
    // saturated coordinates with its unactuated value term; beside it the quadratic game's
    // file there with its kinematic term (the others' counts are in the details).
    let (deep, quadratic_game) = (
        "learned-deep-huber-sat-ua-noclip",
        "learned-deep-sat-kv-noclip",
    );
    let named = "the pre-trained critic of the saturating-position-cost game in saturated \
                 coordinates with its unactuated value term";
    let mut out = Vec::new();
    let (main_deep, main_quad) = (of("global_main", deep), of("global_main", "learned"));
    if let (Some(d), Some(q)) = (main_deep.first(), main_quad.first()) {
        let rms = d.rms_position_error_m.zip(q.rms_position_error_m);
        out.push(Check {
            what: format!(
                "global study: {named} flies the main mission without the error clip, within \
                 {tilt}° and to the RMS of the quadratic critic with its clip or better"
            ),
            pass: Some(flies(d) && rms.is_some_and(|(a, b)| a <= b)),
            detail: format!(
                "{}, max tilt {}°, RMS {} m against {} m",
                if flies(d) { "flies" } else { "does not fly it" },
                num(Some(d.max_tilt_deg), 1),
                num(d.rms_position_error_m, 3),
                num(q.rms_position_error_m, 3)
            ),
        });
    }
    let starts = of("global_starts", deep);
    if !starts.is_empty() {
        let count = |c: &str| of("global_starts", c).iter().filter(|r| flies(r)).count();
        let n = starts.len();
        out.push(Check {
            what: format!(
                "global study: from every random start over the envelope {named}, without the \
                 error clip, completes within {tilt}°"
            ),
            pass: Some(count(deep) == n),
            detail: format!(
                "{} of {n}; the quadratic critic with the clip {}, without it {}, in saturated \
                 coordinates without it {}; the quadratic game's pre-trained critic with the \
                 clip {}, without it {}, in saturated coordinates without it with its kinematic \
                 value term {}",
                count(deep),
                count("learned"),
                count("learned-noclip"),
                count("learned-sat-noclip"),
                count("learned-deep"),
                count("learned-deep-noclip"),
                count(quadratic_game)
            ),
        });
    }
    if let Some(rows) = &s.value_check {
        let pct = |v: Option<f64>| v.map_or("∞".to_string(), |v| format!("{:.2} %", 100.0 * v));
        // The critic the other checks are of: with the unactuated term when checked so,
        // else in saturated coordinates with the kinematic term when checked so.
        let whole = rows
            .iter()
            .filter(|r| r.fraction == 1.0)
            .max_by_key(|r| (r.unactuated_value, r.saturated, r.kinematic_value));
        let coordinates = match whole {
            Some(r) if r.unactuated_value => {
                " in its game, in saturated coordinates, with its unactuated value term"
            }
            Some(r) if r.kinematic_value => {
                " in saturated coordinates, with its kinematic value term"
            }
            Some(r) if r.saturated => " in saturated coordinates",
            _ => "",
        };
        out.push(Check {
            what: format!(
                "global study: the value is the value, median |V̂(e₀) − J|/J ≤ {} % at the \
                 held-out points of the whole envelope (J the return of the pre-trained \
                 critic's own greedy pair against its own worst case{coordinates})",
                100.0 * GLOBAL_VALUE_TOLERANCE
            ),
            pass: whole.map(|r| r.critic_median.is_some_and(|m| m <= GLOBAL_VALUE_TOLERANCE)),
            detail: rows
                .iter()
                .map(|r| {
                    format!(
                        "{} % of the envelope{}, {} points: median {}{}, worst {}, {} \
                         diverged, {} under (GARE quadratic: {}, {}, {})",
                        100.0 * r.fraction,
                        match (r.unactuated_value, r.saturated, r.kinematic_value) {
                            (true, _, _) => {
                                " in the saturating-position-cost game, in saturated \
                                 coordinates, its pre-trained critic with its unactuated value \
                                 term"
                            }
                            (_, true, true) => {
                                " in saturated coordinates, the pre-trained critic with its \
                                 kinematic value term"
                            }
                            (_, true, false) => " in saturated coordinates",
                            _ => "",
                        },
                        r.points,
                        pct(r.critic_median),
                        match (r.critic_median_low, r.critic_median_high) {
                            (Some(lo), hi) => format!(
                                " (95 % interval over the envelope {}–{})",
                                pct(Some(lo)),
                                pct(hi)
                            ),
                            _ => String::new(),
                        },
                        pct(r.critic_worst),
                        r.critic_diverged,
                        r.critic_under,
                        pct(r.gare_median),
                        pct(r.gare_worst),
                        r.gare_diverged
                    )
                })
                .chain([format!(
                    "\"under\": (1 + {} %) V̂(e₀) < J, so that from there the dissipation \
                     inequality from t = 0 along the critic's own pair fails its allowance",
                    100.0 * GLOBAL_DISSIPATION_TOLERANCE
                )])
                .collect::<Vec<_>>()
                .join("; "),
        });
    }
    // A run that diverged proves nothing by its slack up to the divergence.
    let slack = |runs: &[&RunSummary]| -> Vec<Option<f64>> {
        runs.iter()
            .filter(|r| flies(r))
            .map(|r| r.l2_gain_slack_from_start_min_relative)
            .collect()
    };
    let lowest = |rel: &[Option<f64>]| rel.iter().flatten().fold(f64::INFINITY, |a, &b| a.min(b));
    let pct_of_v0 = |v: f64| {
        if v.is_finite() {
            format!("{:.1} % of V̂(e(0))", 100.0 * v)
        } else {
            "–".into()
        }
    };
    let flown: Vec<&RunSummary> = main_deep.iter().copied().chain(starts).collect();
    if !flown.is_empty() {
        let rel = slack(&flown);
        let worst = lowest(&rel);
        let other: Vec<&RunSummary> = of("global_main", quadratic_game)
            .into_iter()
            .chain(of("global_starts", quadratic_game))
            .collect();
        let within = |rel: &[Option<f64>]| {
            rel.iter()
                .filter(|v| v.is_some_and(|v| v >= -GLOBAL_DISSIPATION_TOLERANCE))
                .count()
        };
        let holds = within(&rel);
        let other_rel = slack(&other);
        out.push(Check {
            what: format!(
                "global study: {named}, without the clip, keeps the dissipation inequality \
                 from t = 0, min s(0, t) ≥ −{} % of V̂(e(0)) against the learned adversary \
                 (main mission and every random start)",
                100.0 * GLOBAL_DISSIPATION_TOLERANCE
            ),
            pass: Some(holds == flown.len()),
            detail: format!(
                "holds in {holds} of {} runs ({} completed within the tilt limit); worst over \
                 those {}, main mission {}; the quadratic game's file with its kinematic value \
                 term holds in {} of {}, worst {}",
                flown.len(),
                rel.len(),
                pct_of_v0(worst),
                pct_of_v0(
                    main_deep
                        .first()
                        .filter(|r| flies(r))
                        .and_then(|r| r.l2_gain_slack_from_start_min_relative)
                        .unwrap_or(f64::NAN)
                ),
                within(&other_rel),
                other.len(),
                pct_of_v0(lowest(&other_rel))
            ),
        });
    }
    let attenuation = of("global_attenuation", deep);
    // Near the reference nothing is lost: the curvature of the flown value at e = 0.
    if let Some(d) = main_deep.first() {
        let pct = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{:.2} %", 100.0 * v));
        let file = attenuation
            .first()
            .and_then(|r| r.critic_hessian_rel_error_vs_gare);
        out.push(Check {
            what: format!(
                "global study: near the reference nothing is lost, the Hessian of V̂ at e = 0 \
                 within {} % of the hover GARE's 2P at the end of the main mission ({named}, \
                 without the clip)",
                100.0 * GLOBAL_HESSIAN_TOLERANCE
            ),
            pass: d
                .critic_hessian_rel_error_vs_gare
                .map(|h| flies(d) && h <= GLOBAL_HESSIAN_TOLERANCE),
            detail: format!(
                "{} (the file's weights: {}); quadratic terms {} → {} from the GARE's",
                pct(d.critic_hessian_rel_error_vs_gare),
                pct(file),
                pct(d.critic_rel_error_vs_gare_initial),
                pct(d.critic_rel_error_vs_gare)
            ),
        });
    }
    // The attenuation test from e(0) = 0 (V̂(e(0)) = 0) with the file's weights frozen.
    if let Some(r) = attenuation.first() {
        let min = r.l2_gain_slack_from_start_min;
        let other = of("global_attenuation", quadratic_game)
            .first()
            .and_then(|p| p.l2_gain_slack_from_start_min);
        out.push(Check {
            what: format!(
                "global study: {named}, frozen, keeps the dissipation inequality from t = 0, \
                 min s(0, t) ≥ 0, against the attenuation test's exogenous adversary (e(0) = 0)"
            ),
            pass: Some(flies(r) && min.is_some_and(|m| m >= 0.0)),
            detail: format!(
                "running minimum {} (never below its value at t = 0), final {}, attenuation \
                 ratio {} (γ² = {}); the quadratic game's file with its kinematic value term: \
                 minimum {}",
                num(min, 4),
                num(r.l2_gain_slack, 3),
                num(r.attenuation_ratio, 3),
                num(Some(r.gamma * r.gamma), 3),
                num(other, 4)
            ),
        });
    }
    out
}

/// The γ study's convergence bound on the critic's relative error against the hover GARE at
/// each run's γ: the main mission's check (5 %), applied at every level.
pub const GAMMA_CRITIC_TOLERANCE: f64 = 0.05;

/// A row's gain as the tables print it (a diverged flight has none).
fn gain_text(r: &crate::report::AttackRow) -> String {
    match r.diverged_at_s {
        Some(t) => format!("∞, diverged at {t:.3} s"),
        None => num(Some(r.gain), 3),
    }
}

/// The γ study's attack section: per γ, whether the learner converged and whether the worst
/// attack found stays below γ.
fn gamma_section(
    md: &mut String,
    s: &Summary,
    a: &crate::report::AttackStudy,
    figures: &[Written],
) {
    let _ = writeln!(md, "## γ study: the worst attack at each γ\n");
    let _ = writeln!(
        md,
        "The attack search of the attack study (∫\\|u_a\\|² = {}, {} flights, seed {}) on each \
         run of the γ study, frozen at the end of its 60 s mission. The claim of eq. (62) holds \
         at a γ when the empirical gain, a lower bound on the true gain, stays ≤ γ; the linear \
         bound is the hover-linearised loop's H∞ norm, which the game bounds by γ when the \
         critic is the GARE's and the plant is the rigid model (with the motor lag it is \
         identified from impulse responses, and the game's bound does not apply).\n",
        a.energy, a.budget, a.seed
    );
    let _ = writeln!(
        md,
        "| γ | status | critic err vs GARE(γ) | RMS (m) | linear bound (peak rad/s) | best pulse (channel, value, s) | empirical gain | gain ≤ γ |\n|---|---|---|---|---|---|---|---|"
    );
    let mut rows: Vec<&crate::report::AttackRow> = a.rows.iter().collect();
    rows.sort_by(|x, y| x.gamma.total_cmp(&y.gamma));
    for r in rows {
        let flown = s.runs.iter().find(|f| f.name == r.run);
        let status = flown.map_or("–".to_string(), |f| match (&f.error, &f.divergence) {
            (Some(_), _) => "not flown".into(),
            (None, Some(_)) => "diverged".into(),
            _ if f.crash.is_some() => "crashed".into(),
            _ if f.critic_learned == Some(false) => "not learned".into(),
            _ => "learned".into(),
        });
        let lin = match (r.linear_bound, r.linear_peak_rad_s) {
            (Some(b), Some(w)) => format!("{b:.4} ({w:.3})"),
            _ => "–".into(),
        };
        let pulse = match r.pulse {
            Some(p) => format!("{}, {:+.3}, {}", p[0], p[1], p[2]),
            None => "–".into(),
        };
        let holds = r.diverged_at_s.is_none() && r.gain <= r.gamma;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            r.gamma,
            status,
            flown
                .and_then(|f| f.critic_rel_error_vs_gare)
                .map_or("–".into(), |e| format!("{:.1} %", 100.0 * e)),
            num(flown.and_then(|f| f.rms_position_error_m), 3),
            lin,
            pulse,
            gain_text(r),
            if holds { "yes" } else { "**no**" }
        );
    }
    md.push('\n');
    for stem in crate::report::figures::GAMMA_FIGURES {
        if let Some(f) = figures.iter().find(|f| f.stem == stem) {
            let _ = writeln!(
                md,
                "![{}](figures/{}.png)\n\n*{}* ([SVG](figures/{}.svg))\n",
                f.title, f.stem, f.title, f.stem
            );
        }
    }
}

/// The attack study's section: the table and what each number assumes.
fn attack_section(md: &mut String, a: &crate::report::AttackStudy, figures: &[Written]) {
    let _ = writeln!(
        md,
        "## Attack study
"
    );
    let _ = writeln!(
        md,
        "Each controller of the comparison flown from e(0) = 0 on its mission (the learned one \
         frozen at the end of its comparison flight) with no game adversary and one attack u_a \
         of energy ∫\\|u_a\\|² = {} in the matched channels [T, τ_φ, τ_θ, τ_ψ], counted at the \
         command before the rotor clamp; {} s window and {} s tail; {} flights per controller \
         (a scan of 48 rectangular pulses, then CMA-ES over three windowed sinusoids from the \
         linear bound's worst one, seed {}). The linear bound is the H∞ norm of the loop \
         linearised at hover (no saturation, no rotor clamp, no tilt limit): from the \
         controller's gain where it has a linear model and the plant no motor lag, else \
         identified from the loop's impulse responses at hover (SE(3), PID, every loop of a \
         lagged plant; within 2e-4 of the analytic bound on the lag-free LQR and H∞ loops; the \
         table marks an identified one); the empirical gain \
         sqrt(∫(Q + R_s)/∫\\|u_a\\|²) is a lower bound on the true gain, from a finite search at \
         one energy. A diverged flight has no finite gain.\n",
        a.energy, a.window_s, a.tail_s, a.budget, a.seed
    );
    let _ = writeln!(
        md,
        "| controller | γ | linear bound (peak rad/s) | sinusoids, start → best | best pulse (channel, value, s) | empirical gain | max tilt (°) |\n|---|---|---|---|---|---|---|"
    );
    for r in &a.rows {
        let lin = match (r.linear_bound, r.linear_peak_rad_s) {
            (Some(b), Some(w)) if r.linear_bound_source == Some(BoundSource::Identified) => {
                format!("{b:.4} ({w:.3}, identified)")
            }
            (Some(b), Some(w)) => format!("{b:.4} ({w:.3})"),
            _ => "–".into(),
        };
        let pulse = match (r.pulse, r.pulse_gain) {
            (Some(p), Some(g)) => format!("{}, {:+.3}, {}: {}", p[0], p[1], p[2], num(Some(g), 3)),
            _ => "–".into(),
        };
        let gain = match r.diverged_at_s {
            Some(t) => format!("**∞** (diverged at {t:.3} s)"),
            None => num(Some(r.gain), 3),
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} → {} | {} | {} | {} |",
            r.controller,
            r.gamma,
            lin,
            num(Some(r.sinusoid_start_gain), 3),
            num(Some(r.sinusoid_best_gain), 3),
            pulse,
            gain,
            num(Some(r.max_tilt_deg), 1)
        );
    }
    md.push('\n');
    for stem in crate::report::figures::ATTACK_FIGURES {
        if let Some(f) = figures.iter().find(|f| f.stem == stem) {
            let _ = writeln!(
                md,
                "![{}](figures/{}.png)\n\n*{}* ([SVG](figures/{}.svg))\n",
                f.title, f.stem, f.title, f.stem
            );
        }
    }
}

/// The report text. `figures` are the written figures (embedded by relative path
/// `figures/<stem>.png`, with a link to the SVG).
pub fn render_report(summary: &Summary, studies: &[StudyInfo], figures: &[Written]) -> String {
    let s = &summary.settings;
    let mut md = String::new();
    let _ = writeln!(md, "# saddle paper: the experiments of Section VI\n");
    let _ = writeln!(
        md,
        "Generated by `saddle paper`. Every number below is in `summary.json` (schema version {}); \
         every run's time series is in `logs/<run>.csv`.\n",
        summary.schema_version
    );
    let _ = writeln!(md, "## Defaults\n");
    let _ = writeln!(md, "| setting | value |\n|---|---|");
    let _ = writeln!(md, "| vehicle | {} |", s.vehicle);
    let _ = writeln!(md, "| reference | {} |", s.reference);
    let _ = writeln!(md, "| adversary | {} |", s.adversary);
    let _ = writeln!(
        md,
        "| tilt limit (\\|θ\\|, \\|φ\\|) | {}° |",
        s.tilt_limit_deg
    );
    let bound = |b: Option<[f64; 4]>, none: &str| match b {
        Some(u) if u.iter().any(|v| v.is_finite()) => format!(
            "[{:.4} N, {:.4} N m, {:.4} N m, {:.4} N m]",
            u[0], u[1], u[2], u[3]
        ),
        _ => none.to_string(),
    };
    let _ = writeln!(
        md,
        "| learned operator bounds ū = [T, τ_φ, τ_θ, τ_ψ] around u_d (eq. 16) | {} |",
        bound(s.u_bar, "none (quadratic R)")
    );
    let _ = writeln!(
        md,
        "| adversary's admissible box (every applied u_a) | {} |",
        bound(s.adversary_bound, "none")
    );
    let _ = writeln!(md, "| tilt-limit mechanism | {} |", s.tilt_mechanism);
    let _ = writeln!(md, "| γ | {} |", s.gamma);
    let _ = writeln!(
        md,
        "| learning rates α, α_uo, α_ua | {}, {}, {} |",
        s.learning_rates[0], s.learning_rates[1], s.learning_rates[2]
    );
    let _ = writeln!(md, "| exploration | first {} s |", s.exploration_s);
    let _ = writeln!(md, "| control rate | {} Hz |", s.control_rate_hz);
    let _ = writeln!(md, "| plant step (RK4) | {} s |", s.plant_step_s);
    let _ = writeln!(md, "| log rate | {} Hz |", s.log_rate_hz);
    let _ = writeln!(md, "| mission duration | {} s |", s.duration_s);
    let _ = writeln!(md, "| error window (RMS, max) | last {} s |", s.window_s);
    let _ = writeln!(
        md,
        "| wall time of the whole command | {:.1} s on {} threads |\n",
        summary.total_wall_time_s, summary.threads
    );
    let _ = writeln!(
        md,
        "Columns: RMS and max of \\|ξ − ξ_d\\| over the error window (m); max tilt (deg); \
         attenuation ratio ∫(Q + R_s)/∫\\|u_a\\|² over the run (eq. 62; only the attenuation test, \
         started on the reference with frozen weights, makes it a test of the bound γ² = {}); \
         critic relative error vs the hover GARE weights, initial → final (with the \
         least-squares updates it skipped: held while the stack could not identify the critic, \
         rejected when the fit's value was negative; DESIGN.md §4); L2-gain slack \
         γ²∫\\|u_a\\|² + V(e(0)) − ∫(Q + R_s) from the start, with V the controller's own \
         estimate V̂ (learned runs; the learned controller values its clipped game state, so V̂(e(0)) \
         is far below the value of the true 24 m initial error) and with the hover-GARE value \
         e(0)ᵀPe(0); the running minimum of the same slack from the entry t₀ into the region \
         where the learned policy is the game's (its error clip; all of the state without \
         it), with V̂(e(t₀)) (the inequality holds there, as an equality against the \
         worst-case adversary); simulated time (s); \
         real-time factor.\n",
        s.gamma * s.gamma
    );
    let _ = writeln!(md, "## Checks (computed from summary.json)\n");
    let _ = writeln!(md, "| check | result | measured |\n|---|---|---|");
    for c in checks(summary) {
        let result = match c.pass {
            Some(true) => "pass",
            Some(false) => "**FAIL**",
            None => "not run",
        };
        let _ = writeln!(md, "| {} | {} | {} |", c.what, result, c.detail);
    }
    md.push('\n');
    let header = "| run | controller | status | RMS (m) | max (m) | tilt (°) | att. ratio | critic err | slack (V̂) | slack (GARE V) | slack in region (min) | sim (s) | RTF |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|";
    for st in studies {
        let runs: Vec<&RunSummary> = summary.runs.iter().filter(|r| r.study == st.key).collect();
        let _ = writeln!(md, "## {}\n", st.title);
        let _ = writeln!(md, "{}\n", st.description.trim_end());
        if runs.is_empty() {
            let _ = writeln!(md, "_No run of this study was produced._\n");
        } else {
            let _ = writeln!(md, "{header}");
            for r in &runs {
                let _ = writeln!(md, "{}", row(r));
            }
            md.push('\n');
            for r in runs.iter().filter(|r| !r.description.is_empty()) {
                let _ = writeln!(md, "- `{}`: {}", r.name, r.description);
            }
            md.push('\n');
        }
        for stem in &st.figures {
            if let Some(f) = figures.iter().find(|f| &f.stem == stem) {
                let _ = writeln!(
                    md,
                    "![{}](figures/{}.png)\n\n*{}* ([SVG](figures/{}.svg))\n",
                    f.title, f.stem, f.title, f.stem
                );
            }
        }
    }
    if let Some(a) = &summary.attack {
        attack_section(&mut md, a, figures);
    }
    if let Some(a) = &summary.gamma_attack {
        gamma_section(&mut md, summary, a, figures);
    }
    md
}

/// Writes `report.md` at `path`, atomically.
pub fn write_report(
    path: &Path,
    summary: &Summary,
    studies: &[StudyInfo],
    figures: &[Written],
) -> Result<(), ReportError> {
    let text = render_report(summary, studies, figures);
    crate::output::write_atomic(path, text.as_bytes()).map_err(|e| ReportError::Io {
        path: path.to_owned(),
        source: e,
    })
}
