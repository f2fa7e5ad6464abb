//! Streaming CSV writers: [`StatesWriter`] for `states.csv` and [`TableWriter`] for any other
//! table (`tracking.csv`, `collisions.csv`, `sweep.csv`).
//!
//! Rows are formatted into one reused line buffer (no heap allocation per row once the buffer has
//! grown to the longest row), handed whole to a [`BufWriter`], and the file is flushed when at
//! least [`FLUSH_INTERVAL`] of wall time has passed since the last flush (checked at every row and
//! by [`StatesWriter::flush_if_due`]), by `finish`, and on drop — so a run that fails, panics or is
//! interrupted keeps every row it wrote.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use nalgebra::DVector;

use super::summary::{EnergyDrift, TipMax};
use super::OutputError;
use crate::kane;
use crate::model::Model;

/// Longest time rows may wait in memory before they are flushed to the file, when rows keep
/// coming (1 s of wall time, as issue 5 asks).
pub const FLUSH_INTERVAL: Duration = Duration::from_secs(1);

/// Size of the write buffer [bytes]: large enough that a 1 ms sample interval costs about one
/// `write` system call per hundred rows.
const BUFFER_BYTES: usize = 1 << 16;

/// Appends the decimal form of `x` to `buf`: the *shortest* digit string that parses back to
/// exactly the same `f64` (Ryū, as the `ryu` crate and Rust's own `{}` produce it: deterministic
/// and platform independent). Plain notation for 1e-5 ≤ |x| < 1e16 and for zero, without a
/// trailing `.0` (`0.25`, `-3`, `0`, `-0`), scientific otherwise (`1.5e-7`, `2e16`, `1e-300`);
/// `NaN`, `inf`, `-inf` for non-finite values. All of these parse with Rust's
/// `str::parse::<f64>`, Python's `float` and NumPy/pandas. The output has the notation and length
/// of Rust's `{}` in the plain range and of `{:e}` outside it (the last digit may differ when two
/// shortest strings are equally close), and is about twice as fast (see `benches/output.rs`).
pub fn format_f64(buf: &mut String, x: f64) {
    let mut b = ryu::Buffer::new();
    let s = b.format(x);
    buf.push_str(s.strip_suffix(".0").unwrap_or(s));
}

/// Appends a text field, quoted per RFC 4180 when it contains a comma, a quote, a line break or
/// leading/trailing spaces.
fn push_text(buf: &mut String, s: &str) {
    let needs_quotes = s.contains([',', '"', '\n', '\r']) || s.starts_with(' ') || s.ends_with(' ');
    if needs_quotes {
        buf.push('"');
        for c in s.chars() {
            if c == '"' {
                buf.push('"');
            }
            buf.push(c);
        }
        buf.push('"');
    } else {
        buf.push_str(s);
    }
}

/// The buffered file behind both writers.
#[derive(Debug)]
struct Sink {
    path: PathBuf,
    out: BufWriter<File>,
    line: String,
    last_flush: Instant,
    rows: u64,
}

impl Sink {
    fn create(path: &Path, header: &[String]) -> Result<Self, OutputError> {
        let file = File::create(path).map_err(|source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut sink = Sink {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(BUFFER_BYTES, file),
            line: String::with_capacity(64 * header.len().max(1)),
            last_flush: Instant::now(),
            rows: 0,
        };
        for (i, name) in header.iter().enumerate() {
            if i > 0 {
                sink.line.push(',');
            }
            push_text(&mut sink.line, name);
        }
        sink.end_line()?;
        // The header goes to disk at once: a run that dies in its first second still leaves a
        // file that says what it would have contained.
        sink.flush()?;
        Ok(sink)
    }

    fn io_error(&self, source: std::io::Error) -> OutputError {
        OutputError::Io {
            path: self.path.clone(),
            source,
        }
    }

    /// Terminates the line in the buffer, writes it whole and flushes if due.
    fn end_line(&mut self) -> Result<(), OutputError> {
        self.line.push('\n');
        let result = self.out.write_all(self.line.as_bytes());
        self.line.clear();
        result.map_err(|e| self.io_error(e))?;
        self.flush_if_due()
    }

    fn flush_if_due(&mut self) -> Result<(), OutputError> {
        if self.last_flush.elapsed() >= FLUSH_INTERVAL {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        self.out.flush().map_err(|e| self.io_error(e))?;
        self.last_flush = Instant::now();
        Ok(())
    }
}

/// Tip-deflection columns of one flexible link: the beam-frame (y, z) tip displacement per unit
/// of each of its modal coordinates. The assumed-modes tip displacement is linear in the modal
/// coordinates, so these factors, taken once from [`kane::tip_deflections`] at unit coordinates,
/// give the same numbers as calling it at every row, without evaluating shape functions.
#[derive(Clone, Debug)]
struct TipColumns {
    /// (modal coordinate index, y per unit coordinate [m/m], z per unit coordinate [m/m]).
    factors: Vec<(usize, f64, f64)>,
}

/// Running energy statistics over the written samples (non-finite values are skipped).
#[derive(Clone, Copy, Debug, Default)]
struct EnergyTracker {
    initial: Option<f64>,
    last: f64,
    max_abs_drift: f64,
}

impl EnergyTracker {
    fn add(&mut self, e: f64) {
        if !e.is_finite() {
            return;
        }
        let e0 = *self.initial.get_or_insert(e);
        self.last = e;
        self.max_abs_drift = self.max_abs_drift.max((e - e0).abs());
    }

    fn drift(&self) -> Option<EnergyDrift> {
        let initial = self.initial?;
        Some(EnergyDrift {
            initial,
            final_: self.last,
            max_abs_drift: self.max_abs_drift,
            max_rel_drift: (initial != 0.0).then(|| self.max_abs_drift / initial.abs()),
        })
    }
}

/// What a finished [`StatesWriter`] hands back for the summary.
#[derive(Clone, Debug, PartialEq)]
pub struct StatesTotals {
    /// Data rows written (the header not counted).
    pub rows: u64,
    /// Largest tip deflection per flexible link over the written samples.
    pub max_tip: Vec<TipMax>,
    /// Energy drift over the written samples; `None` when no row had a finite energy. Meaningful
    /// only for undamped, unforced runs — the driver decides whether to report it.
    pub energy_drift: Option<EnergyDrift>,
}

/// Streaming writer of `states.csv` (columns in the [module docs](super)).
///
/// ```no_run
/// # fn demo(model: &flexkane::Model, q: &[f64], v: &[f64], tau: &[f64]) -> Result<(), flexkane::output::OutputError> {
/// use flexkane::output::StatesWriter;
/// let mut w = StatesWriter::create(model, "out/states.csv")?;
/// w.write_row(0.0, q, v, tau, -1234.5)?;
/// let totals = w.finish()?; // or just drop it: the rows are flushed either way
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct StatesWriter {
    sink: Sink,
    columns: Vec<String>,
    dof: usize,
    /// Index into the generalized-force vector of each `tau.<joint>` column.
    tau_index: Vec<usize>,
    tips: Vec<TipColumns>,
    tip_max: Vec<TipMax>,
    energy: EnergyTracker,
}

impl StatesWriter {
    /// Column names of `states.csv` for `model`, in file order.
    pub fn header(model: &Model) -> Vec<String> {
        let names = &model.coordinates.names;
        let mut h =
            Vec::with_capacity(2 + 2 * names.len() + model.n_joints() + 2 * model.bodies.len());
        h.push("t".to_string());
        h.extend(names.iter().cloned());
        h.extend(names.iter().map(|n| format!("{n}_dot")));
        h.extend(actuated(model).map(|(name, _)| format!("tau.{name}")));
        for (_, b) in model.flexible_bodies() {
            h.push(format!("tip.{}.y", b.name));
            h.push(format!("tip.{}.z", b.name));
        }
        h.push("energy.total".to_string());
        h
    }

    /// Creates (truncates) the file at `path` and writes the header. The directory must exist.
    pub fn create(model: &Model, path: impl AsRef<Path>) -> Result<Self, OutputError> {
        let columns = Self::header(model);
        let sink = Sink::create(path.as_ref(), &columns)?;
        let dof = model.dof();
        let tau_index = actuated(model).map(|(_, i)| i).collect();
        let mut tips = Vec::new();
        let mut tip_max = Vec::new();
        let mut unit = DVector::zeros(dof);
        for (body, b) in model.flexible_bodies() {
            let (start, count) = b.mode_coords;
            let mut factors = Vec::with_capacity(count);
            // The transverse tip deflection is linear in the modes (the foreshortening is along
            // the beam's x): each mode's factor from a small deflection of that mode alone
            // (small, so that the exact kinematics' slopes stay below a right angle).
            const PROBE: f64 = 1e-3;
            for c in start..start + count {
                unit[c] = PROBE;
                if let Some(d) = kane::tip_deflections_of(model, &unit).find(|d| d.body == body) {
                    let f = d.displacement_beam / PROBE;
                    factors.push((c, f.y, f.z));
                }
                unit[c] = 0.0;
            }
            tips.push(TipColumns { factors });
            tip_max.push(TipMax::new(&b.name));
        }
        Ok(StatesWriter {
            sink,
            columns,
            dof,
            tau_index,
            tips,
            tip_max,
            energy: EnergyTracker::default(),
        })
    }

    /// Writes one sample: time `t` \[s\], coordinates `q` and speeds `v` (length dof, layout order),
    /// the applied generalized forces `tau` (length dof; only the actuated coordinates' entries
    /// are written — pass zeros for an unforced run) and the total energy \[J\]. The tip columns are
    /// computed from `q`. Wrong lengths are an error and write nothing.
    pub fn write_row(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        tau: &[f64],
        energy_total: f64,
    ) -> Result<(), OutputError> {
        for (what, got) in [("q", q.len()), ("v", v.len()), ("tau", tau.len())] {
            if got != self.dof {
                return Err(OutputError::Length {
                    path: self.sink.path.clone(),
                    what,
                    expected: self.dof,
                    got,
                });
            }
        }
        let line = &mut self.sink.line;
        format_f64(line, t);
        for &x in q.iter().chain(v) {
            line.push(',');
            format_f64(line, x);
        }
        for &i in &self.tau_index {
            line.push(',');
            format_f64(line, tau[i]);
        }
        for (tip, max) in self.tips.iter().zip(&mut self.tip_max) {
            let (mut y, mut z) = (0.0, 0.0);
            for &(c, fy, fz) in &tip.factors {
                y += fy * q[c];
                z += fz * q[c];
            }
            line.push(',');
            format_f64(line, y);
            line.push(',');
            format_f64(line, z);
            max.add(t, y, z);
        }
        line.push(',');
        format_f64(line, energy_total);
        self.energy.add(energy_total);
        self.sink.end_line()?;
        self.sink.rows += 1;
        Ok(())
    }

    /// Column names, in file order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.sink.path
    }

    /// Data rows written so far.
    pub fn rows(&self) -> u64 {
        self.sink.rows
    }

    /// Largest tip deflection per flexible link over the rows written so far.
    pub fn max_tip(&self) -> &[TipMax] {
        &self.tip_max
    }

    /// Energy drift over the rows written so far (`None` before the first finite energy).
    pub fn energy_drift(&self) -> Option<EnergyDrift> {
        self.energy.drift()
    }

    /// Flushes if [`FLUSH_INTERVAL`] has passed since the last flush. Rows trigger this check
    /// themselves; a driver whose samples may be far apart in wall time (a stiff stretch, a long
    /// sample interval) calls it from its step loop too.
    pub fn flush_if_due(&mut self) -> Result<(), OutputError> {
        self.sink.flush_if_due()
    }

    /// Flushes everything written so far to the file.
    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.sink.flush()
    }

    /// Flushes and closes the file; returns the row count and the running statistics.
    pub fn finish(mut self) -> Result<StatesTotals, OutputError> {
        self.sink.flush()?;
        Ok(StatesTotals {
            rows: self.sink.rows,
            max_tip: std::mem::take(&mut self.tip_max),
            energy_drift: self.energy.drift(),
        })
    }
}

/// Moving joints in tree order with the index of their actuated coordinate (motor coordinate of a
/// flexible joint, joint coordinate of a rigid one).
fn actuated(model: &Model) -> impl Iterator<Item = (&str, usize)> {
    model.bodies.iter().filter_map(|b| {
        let j = b.joint.as_ref()?;
        b.joint_coord?;
        Some((j.name.as_str(), b.motor_coord.or(b.joint_coord)?))
    })
}

/// One cell of a [`TableWriter`] row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Field<'a> {
    /// A number, written by [`format_f64`].
    F64(f64),
    /// An unsigned integer (counts, indices).
    U64(u64),
    /// A signed integer (status codes).
    I64(i64),
    /// Text, quoted when needed.
    Str(&'a str),
}

impl From<f64> for Field<'_> {
    fn from(x: f64) -> Self {
        Field::F64(x)
    }
}
impl From<u64> for Field<'_> {
    fn from(x: u64) -> Self {
        Field::U64(x)
    }
}
impl From<usize> for Field<'_> {
    fn from(x: usize) -> Self {
        Field::U64(x as u64)
    }
}
impl From<i64> for Field<'_> {
    fn from(x: i64) -> Self {
        Field::I64(x)
    }
}
impl<'a> From<&'a str> for Field<'a> {
    fn from(s: &'a str) -> Self {
        Field::Str(s)
    }
}

/// Streaming writer of a table with a fixed header and rows of numbers and text (`tracking.csv`,
/// `collisions.csv`, `sweep.csv`). Same buffering, flushing and number format as
/// [`StatesWriter`].
#[derive(Debug)]
pub struct TableWriter {
    sink: Sink,
    columns: Vec<String>,
}

impl TableWriter {
    /// Creates (truncates) the file at `path` and writes `header`.
    pub fn create<S: AsRef<str>>(
        path: impl AsRef<Path>,
        header: &[S],
    ) -> Result<Self, OutputError> {
        let columns: Vec<String> = header.iter().map(|s| s.as_ref().to_string()).collect();
        let sink = Sink::create(path.as_ref(), &columns)?;
        Ok(TableWriter { sink, columns })
    }

    /// Writes one row; it must have one field per column.
    pub fn write_row(&mut self, fields: &[Field<'_>]) -> Result<(), OutputError> {
        self.check(fields.len())?;
        let line = &mut self.sink.line;
        for (i, f) in fields.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            match *f {
                Field::F64(x) => format_f64(line, x),
                Field::U64(x) => {
                    let _ = write!(line, "{x}");
                }
                Field::I64(x) => {
                    let _ = write!(line, "{x}");
                }
                Field::Str(s) => push_text(line, s),
            }
        }
        self.sink.end_line()?;
        self.sink.rows += 1;
        Ok(())
    }

    /// Writes a row of numbers only.
    pub fn write_f64_row(&mut self, values: &[f64]) -> Result<(), OutputError> {
        self.check(values.len())?;
        let line = &mut self.sink.line;
        for (i, &x) in values.iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            format_f64(line, x);
        }
        self.sink.end_line()?;
        self.sink.rows += 1;
        Ok(())
    }

    fn check(&self, got: usize) -> Result<(), OutputError> {
        if got != self.columns.len() {
            return Err(OutputError::Length {
                path: self.sink.path.clone(),
                what: "row",
                expected: self.columns.len(),
                got,
            });
        }
        Ok(())
    }

    /// Column names.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.sink.path
    }

    /// Data rows written so far.
    pub fn rows(&self) -> u64 {
        self.sink.rows
    }

    /// Flushes if [`FLUSH_INTERVAL`] has passed since the last flush.
    pub fn flush_if_due(&mut self) -> Result<(), OutputError> {
        self.sink.flush_if_due()
    }

    /// Flushes everything written so far.
    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.sink.flush()
    }

    /// Flushes and closes the file; returns the number of data rows.
    pub fn finish(mut self) -> Result<u64, OutputError> {
        self.sink.flush()?;
        Ok(self.sink.rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(x: f64) -> String {
        let mut s = String::new();
        format_f64(&mut s, x);
        s
    }

    /// The documented rule, spelled with Rust's own formatting as the independent reference.
    fn reference(x: f64) -> String {
        let a = x.abs();
        if a == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&a) {
            format!("{x}")
        } else {
            format!("{x:e}")
        }
    }

    #[test]
    fn numbers_are_shortest_round_trip() {
        assert_eq!(fmt(0.0), "0");
        assert_eq!(fmt(-0.0), "-0");
        assert_eq!(fmt(0.1), "0.1");
        assert_eq!(fmt(-3.0), "-3");
        assert_eq!(fmt(1.5e-7), "1.5e-7");
        assert_eq!(fmt(2e16), "2e16");
        assert_eq!(fmt(1e-5), "0.00001");
        assert_eq!(fmt(f64::NAN), "NaN");
        assert_eq!(fmt(f64::NEG_INFINITY), "-inf");
        for v in [
            1.0,
            3.0,
            1e15,
            9.999999999999998e15,
            123456.0,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
            0.1 + 0.2,
        ] {
            assert_eq!(fmt(v), reference(v));
            assert_eq!(fmt(v).parse::<f64>().unwrap(), v);
        }
        let mut x = 0.123456789e-300_f64;
        while x < 1e300 {
            for v in [x, -x, x * (1.0 + f64::EPSILON), x / 3.0] {
                assert_eq!(
                    fmt(v).parse::<f64>().unwrap().to_bits(),
                    v.to_bits(),
                    "{v:e}"
                );
                // Same notation and length as Rust's formatting; when two shortest strings are
                // equally close (a tie in the last digit) Ryū and Rust may pick different ones.
                let (a, b) = (fmt(v), reference(v));
                assert_eq!(
                    (a.len(), a.contains('e')),
                    (b.len(), b.contains('e')),
                    "{a} vs {b}"
                );
            }
            x *= 7.77;
        }
    }

    #[test]
    fn text_is_quoted_when_needed() {
        let mut s = String::new();
        push_text(&mut s, "plain");
        s.push('|');
        push_text(&mut s, "a,b \"c\"");
        assert_eq!(s, "plain|\"a,b \"\"c\"\"\"");
    }
}
