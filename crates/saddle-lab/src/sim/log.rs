//! The run's time series: an in-memory [`Log`] (for metrics and figures) and the
//! [`Observer`]s that see each sample as it is taken, among them the [`CsvWriter`] of
//! `logs/<run>.csv`.
//!
//! # Columns (in this order; SI units, radians unless the name says `deg`)
//!
//! | columns | meaning |
//! |---|---|
//! | `t` | time (s) |
//! | `x y z psi theta phi vx vy vz p q r` | true rigid state `[X; V]` (NED, body rates) |
//! | `x_d ... r_d` | desired state `[X_d; V_d]` (same order) |
//! | `e_x ... e_r` | tracking error `e = [X - X_d; V - V_d]`, yaw wrapped (eq. 12) |
//! | `u_T u_tau_phi u_tau_theta u_tau_psi` | controller command `u` (N, N m) |
//! | `ud_T ... ud_tau_psi` | feed-forward `u_d` (eq. 11) |
//! | `uo_T ... uo_tau_psi` | operator deviation `u_o = u - u_d` (eq. 13) |
//! | `ua_1 ... ua_6` | applied adversary `u_a` in the map's channels (actuator: 1-4 = `[T, τ]`, 5-6 = 0; force/torque: `[F (N, NED); τ (N m, body)]`), signals included, after the `max_norm` clip and the `channel_bound` box, before the rotor limits |
//! | `thrust_1 ... thrust_4` | rotor thrusts at the sample (N), after limits, lag and faults |
//! | `tilt_deg` | tilt `acos(cos θ cos φ)` (deg) |
//! | `value` | controller's value estimate `V̂(e)` (eq. 30), empty if it has none |
//! | `cost_integral` | running `∫ Q(e) + R_s(u_o) dt` from 0 to `t` |
//! | `ua_energy` | running `∫ ‖u_a‖² dt` from 0 to `t` |
//! | `meas_x ... meas_r` | measured state the controller saw (only when attacked, see [`super::config::LogConfig::measured`]) |
//!
//! The command columns of a sample hold the command computed at that sample and held over
//! the next control period; the last sample of a run (at the end or at a divergence) repeats
//! the command held over the period before it (zeros if there was none).

use std::io::{self, Write};
use std::path::Path;

use super::float_text::write_f64;
use super::SimStatus;

/// Names of the 12 rigid-state entries, in state order.
pub const STATE_NAMES: [&str; 12] = [
    "x", "y", "z", "psi", "theta", "phi", "vx", "vy", "vz", "p", "q", "r",
];
/// Names of the 4 wrench channels.
pub const WRENCH_NAMES: [&str; 4] = ["T", "tau_phi", "tau_theta", "tau_psi"];

/// One sample.
#[derive(Clone, Debug, PartialEq)]
pub struct LogRow {
    /// Time (s).
    pub t: f64,
    /// True rigid state `[X; V]`.
    pub state: [f64; 12],
    /// Desired state `[X_d; V_d]`.
    pub desired: [f64; 12],
    /// Tracking error (yaw wrapped).
    pub error: [f64; 12],
    /// Command `u`.
    pub u: [f64; 4],
    /// Feed-forward `u_d`.
    pub u_d: [f64; 4],
    /// `u_o = u - u_d`.
    pub u_o: [f64; 4],
    /// Applied adversary `u_a` (6 channels, unused ones 0).
    pub u_a: [f64; 6],
    /// Rotor thrusts (N).
    pub thrusts: [f64; 4],
    /// Tilt (rad).
    pub tilt: f64,
    /// `V̂(e)`, if the controller reports one.
    pub value: Option<f64>,
    /// `∫ Q + R_s` up to `t`.
    pub cost_integral: f64,
    /// `∫ ‖u_a‖²` up to `t`.
    pub ua_energy: f64,
    /// Measured state, when recorded.
    pub measured: Option<[f64; 12]>,
}

/// The column names of a log, with or without the measured-state block.
pub fn columns(with_measured: bool) -> Vec<String> {
    let mut c = vec!["t".to_string()];
    c.extend(STATE_NAMES.iter().map(|s| s.to_string()));
    c.extend(STATE_NAMES.iter().map(|s| format!("{s}_d")));
    c.extend(STATE_NAMES.iter().map(|s| format!("e_{s}")));
    c.extend(WRENCH_NAMES.iter().map(|s| format!("u_{s}")));
    c.extend(WRENCH_NAMES.iter().map(|s| format!("ud_{s}")));
    c.extend(WRENCH_NAMES.iter().map(|s| format!("uo_{s}")));
    c.extend((1..=6).map(|i| format!("ua_{i}")));
    c.extend((1..=4).map(|i| format!("thrust_{i}")));
    c.extend(["tilt_deg", "value", "cost_integral", "ua_energy"].map(String::from));
    if with_measured {
        c.extend(STATE_NAMES.iter().map(|s| format!("meas_{s}")));
    }
    c
}

/// The in-memory log of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Log {
    /// Whether rows carry the measured state.
    pub with_measured: bool,
    /// Samples in time order.
    pub rows: Vec<LogRow>,
}

/// Rows a run's log reserves before its first sample: 65 536 (655 s at 100 Hz, about
/// 40 MB). A longer log grows by doubling as it fills.
pub const RESERVED_ROWS: usize = 1 << 16;

impl Log {
    /// Rows reserved for a run of `rows` samples: all of them, up to [`RESERVED_ROWS`].
    pub fn reserved_rows(rows: usize) -> usize {
        rows.min(RESERVED_ROWS)
    }

    /// Peak heap bytes of the log of a run of `rows` samples: the reserved rows, and for a
    /// longer run the doubled vector with the one it is copied from while it grows.
    pub fn peak_bytes(rows: usize) -> u64 {
        let row = core::mem::size_of::<LogRow>() as u64;
        let mut cap = Self::reserved_rows(rows) as u64;
        if (rows as u64) <= cap {
            return cap.saturating_mul(row);
        }
        while cap < rows as u64 {
            cap = cap.saturating_mul(2);
        }
        (cap + cap / 2).saturating_mul(row)
    }

    /// An empty log with room for `capacity` rows.
    pub fn with_capacity(capacity: usize, with_measured: bool) -> Self {
        Self {
            with_measured,
            rows: Vec::with_capacity(capacity),
        }
    }

    /// Column names ([`columns`]).
    pub fn columns(&self) -> Vec<String> {
        columns(self.with_measured)
    }

    /// Times of the samples.
    pub fn times(&self) -> Vec<f64> {
        self.rows.iter().map(|r| r.t).collect()
    }

    /// One column by name (as written to CSV; `value` is NaN where absent), or `None` for an
    /// unknown name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let cols = self.columns();
        let idx = cols.iter().position(|c| c == name)?;
        Some(
            self.rows
                .iter()
                .map(|r| flatten(r, self.with_measured)[idx])
                .collect(),
        )
    }

    /// Writes the whole log as CSV (header and rows) to `w`.
    pub fn write_csv<W: Write + Send>(&self, w: W) -> io::Result<()> {
        let mut csv = CsvWriter::new(w, self.with_measured);
        csv.start()?;
        for r in &self.rows {
            csv.sample(r)?;
        }
        csv.flush()
    }
}

/// A row as the flat list of CSV values (`value` NaN when absent).
pub fn flatten(r: &LogRow, with_measured: bool) -> Vec<f64> {
    let mut v = Vec::with_capacity(100);
    v.push(r.t);
    v.extend_from_slice(&r.state);
    v.extend_from_slice(&r.desired);
    v.extend_from_slice(&r.error);
    v.extend_from_slice(&r.u);
    v.extend_from_slice(&r.u_d);
    v.extend_from_slice(&r.u_o);
    v.extend_from_slice(&r.u_a);
    v.extend_from_slice(&r.thrusts);
    v.push(r.tilt.to_degrees());
    v.push(r.value.unwrap_or(f64::NAN));
    v.push(r.cost_integral);
    v.push(r.ua_energy);
    if with_measured {
        v.extend_from_slice(&r.measured.unwrap_or([f64::NAN; 12]));
    }
    v
}

/// Sees every sample of a run as it is taken (argmin-style observers: logs, progress, live
/// metrics). I/O errors are reported in [`super::SimResult::observer_error`] and stop further
/// calls to that observer; the run itself carries on.
pub trait Observer: Send {
    /// Called once before the first sample with whether rows carry the measured state.
    fn begin(&mut self, _with_measured: bool) -> io::Result<()> {
        Ok(())
    }
    /// Called for every sample.
    fn sample(&mut self, row: &LogRow) -> io::Result<()>;
    /// Called once at the end, also after a divergence: flush here.
    fn end(&mut self, _status: &SimStatus) -> io::Result<()> {
        Ok(())
    }
}

/// Streams samples as CSV (header from [`columns`]). Floats are written in Rust's shortest
/// round-trip form (the bytes of `Display`, by [`super::float_text`]), so equal runs give
/// identical bytes; an absent `value` is an empty field.
#[derive(Debug)]
pub struct CsvWriter<W: Write> {
    out: io::BufWriter<W>,
    with_measured: bool,
    started: bool,
}

impl CsvWriter<std::fs::File> {
    /// Creates (truncates) the file at `path`, creating its parent directories.
    pub fn create(path: impl AsRef<Path>) -> io::Result<Self> {
        let path = path.as_ref();
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir)?;
            }
        }
        Ok(CsvWriter::new(std::fs::File::create(path)?, false))
    }
}

impl<W: Write> CsvWriter<W> {
    /// A writer to `w`; `with_measured` is replaced by the run's setting at
    /// [`Observer::begin`].
    pub fn new(w: W, with_measured: bool) -> Self {
        Self {
            out: io::BufWriter::new(w),
            with_measured,
            started: false,
        }
    }

    fn start(&mut self) -> io::Result<()> {
        if !self.started {
            self.started = true;
            writeln!(self.out, "{}", columns(self.with_measured).join(","))?;
        }
        Ok(())
    }

    /// Flushes buffered rows.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// The underlying writer, flushed.
    pub fn into_inner(self) -> io::Result<W> {
        self.out.into_inner().map_err(|e| e.into_error())
    }
}

impl<W: Write + Send> Observer for CsvWriter<W> {
    fn begin(&mut self, with_measured: bool) -> io::Result<()> {
        self.with_measured = with_measured;
        self.start()
    }

    fn sample(&mut self, row: &LogRow) -> io::Result<()> {
        self.start()?;
        // Field by field, without building the row in a Vec: the observer runs in the loop.
        let o = &mut self.out;
        let field = |o: &mut io::BufWriter<W>, v: f64| {
            o.write_all(b",")?;
            write_f64(o, v)
        };
        write_f64(o, row.t)?;
        let blocks: [&[f64]; 8] = [
            &row.state,
            &row.desired,
            &row.error,
            &row.u,
            &row.u_d,
            &row.u_o,
            &row.u_a,
            &row.thrusts,
        ];
        for b in blocks {
            for &v in b {
                field(o, v)?;
            }
        }
        field(o, row.tilt.to_degrees())?;
        match row.value {
            Some(v) => field(o, v)?,
            None => o.write_all(b",")?,
        }
        field(o, row.cost_integral)?;
        field(o, row.ua_energy)?;
        if self.with_measured {
            match &row.measured {
                Some(m) => {
                    for &v in m {
                        field(o, v)?;
                    }
                }
                None => o.write_all(",NaN".repeat(12).as_bytes())?,
            }
        }
        o.write_all(b"\n")
    }

    fn end(&mut self, _status: &SimStatus) -> io::Result<()> {
        self.out.flush()
    }
}

/// Several observers as one (e.g. a CSV writer and a progress bar); each sees every call in
/// order, and the first error stops the fan-out (reported like any observer error).
pub struct Fanout<'a>(pub Vec<&'a mut dyn Observer>);

impl Observer for Fanout<'_> {
    fn begin(&mut self, with_measured: bool) -> io::Result<()> {
        self.0.iter_mut().try_for_each(|o| o.begin(with_measured))
    }
    fn sample(&mut self, row: &LogRow) -> io::Result<()> {
        self.0.iter_mut().try_for_each(|o| o.sample(row))
    }
    fn end(&mut self, status: &SimStatus) -> io::Result<()> {
        self.0.iter_mut().try_for_each(|o| o.end(status))
    }
}
