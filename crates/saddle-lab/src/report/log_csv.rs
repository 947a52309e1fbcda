//! `logs/<run>.csv` from a [`Trace`], for runs whose simulation did not write its own log.
//!
//! Columns (SI units, radians, NED): `t`, the true state `x y z psi theta phi vx vy vz p q r`,
//! the desired state with a `_d` suffix, `uo_T uo_tphi uo_ttheta uo_tpsi`, `ua_1..ua_4`,
//! `cost_int` (running ∫ Q + R_s) and `ua_energy_int` (running ∫ |u_a|²).

use crate::report::trace::Trace;
use crate::report::ReportError;
use std::io::Write;
use std::path::Path;

const STATE: [&str; 12] = [
    "x", "y", "z", "psi", "theta", "phi", "vx", "vy", "vz", "p", "q", "r",
];

/// The header line, comma-separated.
pub fn header() -> String {
    let mut cols = vec!["t".to_string()];
    cols.extend(STATE.iter().map(|s| s.to_string()));
    cols.extend(STATE.iter().map(|s| format!("{s}_d")));
    cols.extend(
        [
            "uo_T",
            "uo_tphi",
            "uo_ttheta",
            "uo_tpsi",
            "ua_1",
            "ua_2",
            "ua_3",
            "ua_4",
        ]
        .map(String::from),
    );
    cols.extend(["cost_int", "ua_energy_int"].map(String::from));
    cols.join(",")
}

/// Writes `trace` to `path` with the [`header`] and one row per sample.
pub fn write_trace_csv(trace: &Trace, path: &Path) -> Result<(), ReportError> {
    trace.validate()?;
    let io = |e: std::io::Error| ReportError::Io {
        path: path.to_owned(),
        source: e,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "{}", header()).map_err(io)?;
    for k in 0..trace.len() {
        let mut row = String::with_capacity(512);
        let mut put = |v: f64| {
            if !row.is_empty() {
                row.push(',');
            }
            row.push_str(&format!("{v}"));
        };
        put(trace.t[k]);
        trace.x[k].iter().for_each(|&v| put(v));
        trace.x_d[k].iter().for_each(|&v| put(v));
        trace.u_o[k].iter().for_each(|&v| put(v));
        trace.u_a[k].iter().for_each(|&v| put(v));
        put(trace.cost[k]);
        put(trace.adversary_energy[k]);
        writeln!(w, "{row}").map_err(io)?;
    }
    w.flush().map_err(io)
}
