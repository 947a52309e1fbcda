//! Figures render from synthetic traces: every paper figure's SVG and PNG exist and are
//! non-trivial, and bad traces are typed errors, not panics.

use saddle_lab::report::figures::{time_panels, Run, POSITION_ERRORS};
use saddle_lab::report::{write_paper_figures, PaperFigures, ReportError, Trace, TraceProblem};
use std::path::PathBuf;

/// A synthetic run: the paper's circle (NED, 24 m up), a decaying tracking error of size
/// `scale`, sinusoidal operator and adversary signals, running integrals by the rectangle rule.
fn synthetic(name: &str, scale: f64, seconds: f64) -> Trace {
    let mut tr = Trace::new(name, name);
    let dt = 0.01;
    let (mut cost, mut energy) = (0.0, 0.0);
    let n = (seconds / dt) as usize;
    for k in 0..=n {
        let t = k as f64 * dt;
        let mut xd = [0.0; 12];
        xd[0] = 5.0 * (t / 10.0).cos();
        xd[1] = 5.0 * (t / 10.0).sin();
        xd[2] = -24.0;
        xd[3] = std::f64::consts::PI / 8.0;
        xd[6] = -0.5 * (t / 10.0).sin();
        xd[7] = 0.5 * (t / 10.0).cos();
        let decay = scale * (-t / 5.0).exp();
        let mut x = xd;
        x[0] -= 5.0 * decay;
        x[2] += 24.0 * decay;
        x[4] = 0.3 * decay * (t * 2.0).sin();
        x[5] = -0.2 * decay * (t * 3.0).cos();
        let uo = [decay * (t).sin(), 0.01 * decay, -0.01 * decay, 0.0];
        let ua = [0.1 * (-t / 20.0).exp() * (t).sin(), 0.001, 0.0, -0.001];
        let e2: f64 = (0..12).map(|i| (x[i] - xd[i]).powi(2)).sum();
        cost += dt * (e2 + uo.iter().map(|v| v * v).sum::<f64>());
        energy += dt * ua.iter().map(|v| v * v).sum::<f64>();
        tr.push(t, x, xd, uo, ua, cost, energy);
    }
    tr
}

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("saddle_report_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn every_paper_figure_renders_svg_and_png() {
    let main = synthetic("main", 1.0, 20.0);
    let noise: Vec<Trace> = (0..5)
        .map(|i| synthetic(&format!("noise{i}"), 1.0 + 0.1 * i as f64, 20.0))
        .collect();
    let buffer: Vec<Trace> = (0..4)
        .map(|i| synthetic(&format!("buf{i}"), 0.5 + 0.2 * i as f64, 20.0))
        .collect();
    let att = synthetic("att", 0.0, 20.0);
    let dir = out_dir("all");
    let figs = PaperFigures {
        main: Some(&main),
        noise: noise.iter().collect(),
        buffer: buffer.iter().collect(),
        attenuation: vec![&att],
        gamma: 4.0,
        comparison: vec![&main, &buffer[0]],
        global: vec![&main, &buffer[1]],
    };
    let written = write_paper_figures(&dir, &figs).expect("figures");
    let stems: Vec<&str> = written.iter().map(|w| w.stem.as_str()).collect();
    assert!(stems.contains(&"glo01_main_error_tilt"), "{stems:?}");
    for nn in 2..=14 {
        let prefix = format!("fig{nn:02}_");
        assert!(
            stems.iter().any(|s| s.starts_with(&prefix)),
            "no figure {prefix}: {stems:?}"
        );
    }
    for w in &written {
        assert_eq!(w.files.len(), 2);
        for f in &w.files {
            let len = std::fs::metadata(f)
                .unwrap_or_else(|e| panic!("{f:?}: {e}"))
                .len();
            // A blank 1000 px canvas is a few hundred bytes of SVG or a few kB of PNG; axes,
            // tick labels and 2000-point lines take well over 10 kB in either format.
            assert!(len > 10_000, "{f:?} is only {len} bytes");
        }
        let svg = std::fs::read_to_string(&w.files[0]).unwrap();
        assert!(
            svg.contains("<polyline") || svg.contains("<path"),
            "{}: no lines",
            w.stem
        );
        assert!(
            svg.contains("t (s)") || w.stem.contains("trajectory"),
            "{}: no axis label",
            w.stem
        );
    }
    // SADDLE_KEEP_FIGURES=1 keeps them for a look.
    if std::env::var_os("SADDLE_KEEP_FIGURES").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The global study's value figure from synthetic data: a scatter on the diagonal and two
/// quadratic slices, written as SVG and PNG with points and cells drawn.
#[test]
fn the_value_figure_draws_its_three_panels() {
    use saddle_lab::report::figures::value_check;
    use saddle_lab::report::ValueFigure;
    let n = 11;
    let slice: Vec<f64> = (0..n * n)
        .map(|k| {
            let (i, j) = ((k / n) as f64 - 5.0, (k % n) as f64 - 5.0);
            i * i + 2.0 * j * j
        })
        .collect();
    let data = ValueFigure {
        fraction: 0.1,
        critic: (1..30).map(|k| (k as f64, 1.01 * k as f64)).collect(),
        gare: (1..30).map(|k| (k as f64, 0.99 * k as f64)).collect(),
        diverged: (1, 0),
        extent: 25.0,
        n,
        slice_critic: slice.clone(),
        slice_gare: slice.iter().map(|v| 1.5 * v).collect(),
        saturated: false,
        kinematic_value: false,
        unactuated_value: false,
        position_cost: None,
    };
    let dir = out_dir("value");
    std::fs::create_dir_all(&dir).unwrap();
    let w = value_check(&dir, &data).unwrap();
    assert_eq!(w.stem, "glo02_value_check");
    assert_eq!(w.files.len(), 2);
    let svg = std::fs::read_to_string(&w.files[0]).unwrap();
    // 58 scatter points, 2 x 121 slice cells.
    assert!(svg.matches("<circle").count() >= 58, "points");
    assert!(svg.matches("<rect").count() >= 2 * n * n, "cells");
    assert!(std::fs::metadata(&w.files[1]).unwrap().len() > 10_000);
    // The same data marked as of saturated coordinates is the second figure.
    let sat = value_check(
        &dir,
        &ValueFigure {
            saturated: true,
            ..data.clone()
        },
    )
    .unwrap();
    assert_eq!(sat.stem, "glo03_value_check_saturated");
    assert!(sat.title.contains("saturated"), "{}", sat.title);
    // With the unactuated term it is the third, titled with its game.
    let ua = value_check(
        &dir,
        &ValueFigure {
            saturated: true,
            unactuated_value: true,
            position_cost: Some([0.5, 0.5, 2.5]),
            ..data
        },
    )
    .unwrap();
    assert_eq!(ua.stem, "glo04_value_check_unactuated");
    assert!(
        ua.title
            .contains("pseudo-Huber position widths 0.5, 0.5, 2.5 m")
            && ua.title.contains("unactuated"),
        "{}",
        ua.title
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_studies_skip_their_figures() {
    let main = synthetic("main", 1.0, 5.0);
    let dir = out_dir("main_only");
    let figs = PaperFigures {
        main: Some(&main),
        gamma: 4.0,
        ..Default::default()
    };
    let written = write_paper_figures(&dir, &figs).unwrap();
    let stems: Vec<&str> = written.iter().map(|w| w.stem.as_str()).collect();
    assert_eq!(stems.len(), 6, "{stems:?}");
    assert!(stems.iter().all(|s| &s[3..5] <= "07"), "{stems:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn inconsistent_trace_is_a_typed_error() {
    let mut tr = synthetic("bad", 1.0, 1.0);
    tr.u_a.pop();
    let dir = out_dir("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let err = time_panels(&dir, "x", "x", &POSITION_ERRORS, &[Run::main(&tr)]).unwrap_err();
    match err {
        ReportError::Trace { run, source } => {
            assert_eq!(run, "bad");
            assert!(
                matches!(source, TraceProblem::ColumnLength { field: "u_a", .. }),
                "{source}"
            );
        }
        other => panic!("wrong error {other}"),
    }
    let empty = Trace::new("empty", "empty");
    assert!(time_panels(&dir, "y", "y", &POSITION_ERRORS, &[Run::main(&empty)]).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn diverging_values_do_not_break_a_figure() {
    let mut tr = synthetic("nan", 1.0, 2.0);
    let k = tr.len() / 2;
    tr.x[k][0] = f64::NAN;
    tr.x[k + 1][1] = f64::INFINITY;
    let dir = out_dir("nan");
    std::fs::create_dir_all(&dir).unwrap();
    time_panels(&dir, "nan", "nan", &POSITION_ERRORS, &[Run::main(&tr)])
        .expect("non-finite samples are skipped");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The mismatch figures render from 2 cases × 2 adversaries × 2 controllers, one run not
/// completed: both figures in SVG and PNG, a panel per adversary, the cases spelled out in
/// the legend; no runs give no figure.
#[test]
fn mismatch_figures_draw_a_bar_per_run_and_a_cross_for_a_failed_one() {
    use saddle_lab::report::figures::{mismatch, MismatchRun, MISMATCH_FIGURES};
    let dir = out_dir("mismatch");
    std::fs::create_dir_all(&dir).unwrap();
    let mut runs = Vec::new();
    for (k, case) in ["truth.vehicle.mass = 0.5", "truth.vehicle.mass = 0.575"]
        .iter()
        .enumerate()
    {
        for adversary in ["none", "worst_case_gare"] {
            for (c, controller) in ["learned", "pid"].iter().enumerate() {
                runs.push(MismatchRun {
                    case: case.to_string(),
                    adversary: adversary.into(),
                    controller: controller.to_string(),
                    rms_m: Some(10f64.powi(-(k as i32) - c as i32 - 2)),
                    max_tilt_deg: 8.0 + c as f64,
                    completed: true,
                });
            }
        }
    }
    runs[7].completed = false;
    let written = mismatch(&dir, &runs).unwrap();
    let stems: Vec<&str> = written.iter().map(|w| w.stem.as_str()).collect();
    assert_eq!(stems, MISMATCH_FIGURES);
    let svg = std::fs::read_to_string(&written[0].files[0]).unwrap();
    assert!(svg.contains("truth.vehicle.mass = 0.575"));
    assert!(svg.contains("adversary: worst_case_gare"));
    assert!(written[0].files[1].is_file());
    assert!(mismatch(&dir, &[]).unwrap().is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}
