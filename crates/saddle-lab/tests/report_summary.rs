//! summary.json schema (keys present, types) and metrics of synthetic traces with known
//! answers; report.md tables and embedded figures.

use saddle_lab::report::markdown::render_report;
use saddle_lab::report::summary::SUMMARY_SCHEMA_VERSION;
use saddle_lab::report::trace::position_error_stats;
use saddle_lab::report::{RunFacts, RunSummary, Settings, StudyInfo, Summary, Trace, Written};
use serde_json::Value;

/// A run whose position error is `a sin(ω t)` in x only, with a constant adversary `d` on
/// channel 1 and a running cost `c t`: RMS over whole periods is a/√2, max a, attenuation
/// ratio c/d², slack γ² d² T + V0 − c T.
fn known(a: f64, omega: f64, c: f64, d: f64, seconds: f64) -> Trace {
    let mut tr = Trace::new("known", "known");
    let dt = 1e-3;
    for k in 0..=((seconds / dt).round() as usize) {
        let t = k as f64 * dt;
        let xd = [0.0; 12];
        let mut x = xd;
        x[0] = a * (omega * t).sin();
        x[4] = 0.1 * (omega * t).cos();
        tr.push(t, x, xd, [0.0; 4], [d, 0.0, 0.0, 0.0], c * t, d * d * t);
    }
    tr
}

fn settings() -> Settings {
    Settings {
        vehicle: "bebop2".into(),
        tilt_limit_deg: 40.0,
        u_bar: Some([4.0, 0.3, 0.3, 0.1]),
        adversary_bound: Some([2.0, 0.15, 0.15, 0.05]),
        tilt_mechanism: "error clip".into(),
        gamma: 4.0,
        learning_rates: [10.0, 2.0, 2.0],
        exploration_s: 10.0,
        control_rate_hz: 500.0,
        plant_step_s: 1e-3,
        log_rate_hz: 100.0,
        duration_s: 60.0,
        window_s: 30.0,
        adversary: "learned worst case".into(),
        reference: "circle r = 5 m".into(),
    }
}

#[test]
fn metrics_match_known_answers() {
    let (a, omega, c, d) = (2.0, 2.0 * std::f64::consts::PI, 3.0, 0.5);
    let tr = known(a, omega, c, d, 40.0);
    let stats = position_error_stats(&tr, 30.0).unwrap();
    // Trapezoidal rule on a smooth periodic integrand over 30 whole periods with 1000 samples
    // per period is exact to round-off (~1e-12 relative); 1e-9 leaves room for summation.
    assert!(
        (stats.rms - a / 2f64.sqrt()).abs() < 1e-9 * a,
        "rms {}",
        stats.rms
    );
    // The sampled max misses the peak by at most a(1 − cos(ω dt / 2)) ≈ a 5e-6.
    assert!((stats.max - a).abs() < 1e-5, "max {}", stats.max);
    assert!((stats.from - 10.0).abs() < 1e-9);
    let facts = RunFacts {
        study: saddle_lab::report::Study::Main,
        controller: "learned".into(),
        gamma: 4.0,
        value_at_start: Some(7.0),
        critic_rel_error_vs_gare: Some(0.01),
        critic_rel_error_vs_gare_initial: Some(0.9),
        wall_time_s: 2.0,
        ..Default::default()
    };
    let s = RunSummary::from_trace(&tr, facts, 30.0);
    // Ratio of two exact linear ramps: round-off only.
    assert!((s.attenuation_ratio.unwrap() - c / (d * d)).abs() < 1e-12);
    let slack = 16.0 * d * d * 40.0 + 7.0 - c * 40.0;
    assert!(
        (s.l2_gain_slack.unwrap() - slack).abs() < 1e-9,
        "{:?}",
        s.l2_gain_slack
    );
    // Without a value column there is no in-region slack, even with a region.
    assert!(s.l2_gain_slack_in_region.is_none());
    let mut with_value = tr.clone();
    with_value.value = vec![7.0; tr.len()];
    let region = RunSummary::from_trace(
        &with_value,
        RunFacts {
            gamma: 4.0,
            policy_region: Some([f64::INFINITY; 12]),
            ..Default::default()
        },
        30.0,
    );
    // An unbounded region is entered at t = 0, where V̂ = 7: the slack from e(0) again.
    assert_eq!(region.policy_region_entry_s, Some(0.0));
    assert!((region.l2_gain_slack_in_region.unwrap() - slack).abs() < 1e-9);
    // The running minimum from t = 0 needs V̂(e(0)) (a run that starts its own game). With
    // the supply γ²d² − c = +1 per second the slack only grows: the minimum is V̂(e(0)) = 7
    // at t = 0 (relative 1). With c = 5 it falls at 1 per second to 7 − 40 at the end.
    assert!(region.l2_gain_slack_from_start_min.is_none(), "no V̂(e(0))");
    let from_start = |c: f64| {
        let mut tr = known(a, omega, c, d, 40.0);
        tr.value = vec![7.0; tr.len()];
        let facts = RunFacts {
            gamma: 4.0,
            value_at_start: Some(7.0),
            ..Default::default()
        };
        let s = RunSummary::from_trace(&tr, facts, 30.0);
        (
            s.l2_gain_slack_from_start_min.unwrap(),
            s.l2_gain_slack_from_start_min_relative.unwrap(),
        )
    };
    let (m, r) = from_start(3.0);
    assert!(
        (m - 7.0).abs() < 1e-12 && (r - 1.0).abs() < 1e-12,
        "{m} {r}"
    );
    let (m, r) = from_start(5.0);
    // Exact linear ramps summed over 40 000 samples: 1e-9.
    assert!(
        (m + 33.0).abs() < 1e-9 && (r + 33.0 / 7.0).abs() < 1e-9,
        "{m} {r}"
    );
    // max |θ| = 0.1 rad exactly at t = 0.
    assert!((s.max_tilt_deg - 0.1f64.to_degrees()).abs() < 1e-12);
    assert!((s.sim_time_s - 40.0).abs() < 1e-9);
    assert!((s.real_time_factor - 20.0).abs() < 1e-9);
    assert!(!s.diverged);
}

#[test]
fn summary_json_has_the_issue_keys_with_their_types() {
    let tr = known(1.0, 1.0, 1.0, 0.1, 35.0);
    let mut learned = RunSummary::from_trace(
        &tr,
        RunFacts {
            study: saddle_lab::report::Study::Main,
            controller: "learned".into(),
            gamma: 4.0,
            value_at_start: Some(1.0),
            critic_rel_error_vs_gare: Some(0.02),
            critic_rel_error_vs_gare_initial: Some(0.8),
            wall_time_s: 1.0,
            ..Default::default()
        },
        30.0,
    );
    learned.name = "main".into();
    let mut diverged = RunSummary::from_trace(
        &tr,
        RunFacts {
            study: saddle_lab::report::Study::Baselines,
            controller: "pid".into(),
            divergence: Some("t = 3 s: tilt above 80°".into()),
            gamma: 4.0,
            wall_time_s: 0.5,
            ..Default::default()
        },
        30.0,
    );
    diverged.name = "pid".into();
    let summary = Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        settings: settings(),
        total_wall_time_s: 1.5,
        threads: 2,
        runs: vec![learned, diverged],
        attack: None,
        gamma_attack: None,
        value_check: None,
    };
    let json: Value = serde_json::from_str(&summary.to_json().unwrap()).unwrap();
    let runs = json["runs"].as_array().expect("runs array");
    assert_eq!(runs.len(), 2);
    for r in runs {
        for key in ["name", "controller", "study"] {
            assert!(r[key].is_string(), "{key}");
        }
        assert!(r["diverged"].is_boolean());
        for key in [
            "max_tilt_deg",
            "gamma",
            "sim_time_s",
            "wall_time_s",
            "real_time_factor",
        ] {
            assert!(r[key].is_f64(), "{key}: {}", r[key]);
        }
        for key in [
            "rms_position_error_m",
            "max_position_error_m",
            "attenuation_ratio",
            "critic_rel_error_vs_gare",
            "critic_rel_error_vs_gare_initial",
            "l2_gain_slack",
            "policy_region_entry_s",
            "l2_gain_slack_in_region",
            "l2_gain_slack_in_region_min",
            "l2_gain_slack_in_region_worst_start",
        ] {
            assert!(r[key].is_f64() || r[key].is_null(), "{key}: {}", r[key]);
        }
    }
    assert_eq!(runs[1]["diverged"], Value::Bool(true));
    assert!(runs[1]["critic_rel_error_vs_gare"].is_null());
    assert!(runs[0]["critic_rel_error_vs_gare"].is_f64());
    let st = &json["settings"];
    assert_eq!(st["vehicle"], "bebop2");
    assert_eq!(st["tilt_limit_deg"], 40.0);
    assert_eq!(st["u_bar"].as_array().unwrap().len(), 4);
    // Round trip through the typed form (deny_unknown_fields keeps the schema honest).
    // (serde_json's default float parser may be 1 ulp off, so compare the exact fields.)
    let back: Summary = serde_json::from_value(json).unwrap();
    assert_eq!(back.settings, summary.settings);
    assert_eq!(back.runs.len(), 2);
    assert_eq!(back.runs[1].divergence, summary.runs[1].divergence);

    let studies = [
        StudyInfo {
            key: saddle_lab::report::Study::Main,
            title: "Main mission".into(),
            description: "d".into(),
            figures: vec!["fig03_position_errors".into()],
        },
        StudyInfo {
            key: saddle_lab::report::Study::Baselines,
            title: "Baselines".into(),
            description: "b".into(),
            figures: vec![],
        },
        StudyInfo {
            key: saddle_lab::report::Study::Noise,
            title: "Noise".into(),
            description: "n".into(),
            figures: vec![],
        },
    ];
    let figs = [Written {
        stem: "fig03_position_errors".into(),
        title: "Fig. 3".into(),
        files: vec![],
    }];
    let md = render_report(&summary, &studies, &figs);
    assert!(md.contains("| bebop2 |"));
    assert!(md.contains("40°"));
    assert!(md.contains("## Main mission") && md.contains("## Baselines"));
    assert!(md.contains("![Fig. 3](figures/fig03_position_errors.png)"));
    assert!(md.contains("**diverged** (t = 3 s: tilt above 80°)"));
    assert!(md.contains("0.800 → 0.020"));
    assert!(md.contains("_No run of this study was produced._"));

    // Acceptance checks come from the numbers: the critic at 2 % passes; the slack check needs
    // both value forms (only V̂ is given here) and the absent studies are "not run".
    let checks = saddle_lab::report::markdown::checks(&summary);
    let find = |w: &str| checks.iter().find(|c| c.what.contains(w)).unwrap();
    assert_eq!(find("critic within 5 %").pass, Some(true));
    assert_eq!(
        find("L2-gain slack").pass,
        None,
        "no GARE-value slack in this summary"
    );
    assert_eq!(find("attenuation ratio below").pass, None);
    assert_eq!(find("H∞ baseline").pass, None);
    assert_eq!(find("never exceeds 40").pass, Some(true));
    assert!(md.contains("## Checks"));
}

#[test]
fn attack_check_fails_plainly_when_the_learned_gain_exceeds_gamma() {
    use saddle_lab::report::markdown::checks;
    use saddle_lab::report::{AttackRow, AttackStudy};
    let row = |gain: f64| AttackRow {
        run: "cmp_learned".into(),
        controller: "learned".into(),
        gamma: 4.0,
        linear_bound: Some(1.47),
        linear_peak_rad_s: Some(0.82),
        linear_bound_source: Some(saddle_lab::attack::BoundSource::Analytic),
        sinusoid_start_gain: 1.46,
        sinusoid_best_gain: 1.46,
        pulse: Some([4.0, -2.449, 0.05]),
        pulse_gain: Some(gain),
        gain,
        diverged_at_s: None,
        max_tilt_deg: 0.9,
        flights: 189,
        wall_time_s: 1.0,
    };
    let summary = |gain: f64| Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        settings: settings(),
        total_wall_time_s: 1.5,
        threads: 2,
        runs: vec![],
        attack: Some(AttackStudy {
            energy: 0.3,
            budget: 200,
            seed: 0,
            window_s: 20.0,
            tail_s: 10.0,
            rows: vec![row(gain)],
        }),
        gamma_attack: None,
        value_check: None,
    };
    let find = |s: &Summary| {
        checks(s)
            .into_iter()
            .find(|c| c.what.starts_with("attack study"))
            .unwrap()
    };
    let bad = find(&summary(6.164));
    assert_eq!(bad.pass, Some(false));
    assert!(bad.detail.contains("claim fails"), "{}", bad.detail);
    assert!(
        bad.detail.contains("channel 4 for 0.05 s"),
        "{}",
        bad.detail
    );
    let good = find(&summary(3.9));
    assert_eq!(good.pass, Some(true));
    assert!(!good.detail.contains("fails"));
    // The study round-trips through summary.json.
    let s = summary(6.164);
    let back: Summary = serde_json::from_str(&s.to_json().unwrap()).unwrap();
    assert_eq!(back, s);
}

/// The γ study's two checks: convergence at every level (the critic against the GARE at that
/// level's γ) and the empirical gain below each γ, each naming the levels that fail; and the
/// section's table, one row per γ in increasing order.
#[test]
fn gamma_checks_name_each_level_that_fails() {
    use saddle_lab::report::markdown::{checks, render_report};
    use saddle_lab::report::{AttackRow, AttackStudy, Study};
    let tr = known(1.0, 1.0, 1.0, 0.1, 35.0);
    let run = |i: usize, gamma: f64, critic: f64| {
        let mut r = RunSummary::from_trace(
            &tr,
            RunFacts {
                study: Study::Gamma,
                controller: "learned".into(),
                gamma,
                critic_rel_error_vs_gare: Some(critic),
                critic_rel_error_vs_gare_initial: Some(0.3),
                critic_learned: Some(true),
                wall_time_s: 1.0,
                ..Default::default()
            },
            30.0,
        );
        r.name = format!("gamma-{i}");
        r
    };
    let row = |i: usize, gamma: f64, gain: f64, diverged: Option<f64>| AttackRow {
        run: format!("gamma-{i}"),
        controller: "learned".into(),
        gamma,
        linear_bound: Some(gamma.min(1.47)),
        linear_peak_rad_s: Some(0.8),
        linear_bound_source: Some(saddle_lab::attack::BoundSource::Identified),
        sinusoid_start_gain: 1.0,
        sinusoid_best_gain: 1.0,
        pulse: Some([4.0, -2.449, 0.05]),
        pulse_gain: Some(gain),
        gain,
        diverged_at_s: diverged,
        max_tilt_deg: 1.0,
        flights: 63,
        wall_time_s: 1.0,
    };
    let summary = |critic_at_105: f64, rows: Vec<AttackRow>| Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        settings: settings(),
        total_wall_time_s: 1.5,
        threads: 2,
        runs: vec![run(0, 4.0, 0.02), run(1, 1.05, critic_at_105)],
        attack: None,
        gamma_attack: Some(AttackStudy {
            energy: 0.3,
            budget: 63,
            seed: 0,
            window_s: 20.0,
            tail_s: 10.0,
            rows,
        }),
        value_check: None,
    };
    let find = |s: &Summary, w: &str| {
        checks(s)
            .into_iter()
            .find(|c| c.what.starts_with(w))
            .unwrap()
    };
    let good = summary(0.04, vec![row(0, 4.0, 3.9, None), row(1, 1.05, 1.0, None)]);
    assert_eq!(find(&good, "γ study: the online").pass, Some(true));
    assert_eq!(find(&good, "γ study: the empirical").pass, Some(true));
    // Just over the 5 % tolerance at γ = 1.05; a gain above γ = 4 and a divergence at 1.05.
    let bad = summary(
        0.051,
        vec![row(0, 4.0, 6.16, None), row(1, 1.05, 0.5, Some(2.1))],
    );
    let conv = find(&bad, "γ study: the online");
    assert_eq!(conv.pass, Some(false));
    assert_eq!(conv.detail, "not converged: γ = 1.05");
    let gain = find(&bad, "γ study: the empirical");
    assert_eq!(gain.pass, Some(false));
    assert!(
        gain.detail.contains("γ = 4 (gain 6.160)"),
        "{}",
        gain.detail
    );
    assert!(
        gain.detail
            .contains("γ = 1.05 (gain ∞, diverged at 2.100 s)"),
        "{}",
        gain.detail
    );
    let md = render_report(&bad, &[], &[]);
    let at = |needle: &str| {
        md.find(needle)
            .unwrap_or_else(|| panic!("{needle} in\n{md}"))
    };
    assert!(at("| 1.05 | learned | 5.1 % |") < at("| 4 | learned | 2.0 % |"));
    // The γ table round-trips through summary.json (the runs' floats are written shortest,
    // which serde_json's default parser may read back one ulp off).
    let back: Summary = serde_json::from_str(&bad.to_json().unwrap()).unwrap();
    assert_eq!(back.gamma_attack, bad.gamma_attack);
}

#[test]
fn a_crashed_run_says_so_in_summary_and_report() {
    let tr = known(1.0, 1.0, 1.0, 0.1, 35.0);
    let facts = |crash: Option<&str>| RunFacts {
        study: saddle_lab::report::Study::Main,
        controller: "learned".into(),
        crash: crash.map(str::to_string),
        gamma: 4.0,
        wall_time_s: 1.0,
        ..Default::default()
    };
    let mut crashed = RunSummary::from_trace(&tr, facts(Some("t = 1.64 s at 6.15 m/s")), 30.0);
    crashed.name = "main".into();
    let mut flown = RunSummary::from_trace(&tr, facts(None), 30.0);
    flown.name = "noise1".into();
    let summary = Summary {
        schema_version: SUMMARY_SCHEMA_VERSION,
        settings: settings(),
        total_wall_time_s: 2.0,
        threads: 2,
        runs: vec![crashed, flown],
        attack: None,
        gamma_attack: None,
        value_check: None,
    };
    let json: Value = serde_json::from_str(&summary.to_json().unwrap()).unwrap();
    assert_eq!(json["runs"][0]["crash"], "t = 1.64 s at 6.15 m/s");
    // Absent, not null, where nothing crashed: the summaries of flights that did not crash keep
    // their bytes.
    assert!(json["runs"][1].get("crash").is_none());
    let back: Summary = serde_json::from_value(json).unwrap();
    assert_eq!(back.runs[0].crash, summary.runs[0].crash);
    let studies = [StudyInfo {
        key: saddle_lab::report::Study::Main,
        title: "Main mission".into(),
        description: "d".into(),
        figures: vec![],
    }];
    let md = render_report(&summary, &studies, &[]);
    assert!(md.contains("**crashed** (t = 1.64 s at 6.15 m/s)"), "{md}");
    let checks = saddle_lab::report::markdown::checks(&summary);
    let c = checks
        .iter()
        .find(|c| c.what.contains("does not diverge"))
        .unwrap();
    assert_eq!(c.pass, Some(false));
    assert!(c.detail.contains("main (crashed)"), "{}", c.detail);
}
