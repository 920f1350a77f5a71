//! The per-step CSV, streamed as the run goes. It is written under a `.partial`
//! name and renamed only when the run completes, so a failed or interrupted run
//! never leaves a file that looks complete.

use super::columns::Columns;
use crate::sim::{Sink, StepRow};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The CSV sink: each logged row's numbers in the header's order, as text. Wrap
/// it in [`super::Background`] to format on a thread of its own.
pub struct CsvSink<W: Write> {
    out: W,
    columns: Columns,
    /// The row's numbers and text: kept, so a row allocates nothing.
    values: Vec<f64>,
    text: RowText,
}

impl<W: Write> CsvSink<W> {
    pub fn new(mut out: W, columns: &Columns) -> std::io::Result<Self> {
        out.write_all(header(columns).as_bytes())?;
        Ok(CsvSink {
            out,
            columns: columns.clone(),
            values: Vec::with_capacity(row_width(columns)),
            text: RowText::default(),
        })
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write, const N: usize, const C: usize> Sink<N, C> for CsvSink<W> {
    fn row(&mut self, r: &StepRow<N, C>) -> std::io::Result<()> {
        self.values.clear();
        self.columns.push_values(r, &mut self.values);
        self.out.write_all(self.text.row(&self.values))
    }
}

/// The header line: the registry's names for this run.
fn header(columns: &Columns) -> String {
    let mut header = columns.names().join(",");
    header.push('\n');
    header
}

/// Numbers in a row: one per header column.
fn row_width(columns: &Columns) -> usize {
    columns.names().len()
}

/// A row's text, built in a buffer kept between rows.
#[derive(Default)]
struct RowText {
    line: Vec<u8>,
    digits: zmij::Buffer,
}

impl RowText {
    /// The step (an integer), then every other number, comma-separated.
    fn row(&mut self, values: &[f64]) -> &[u8] {
        let line = &mut self.line;
        line.clear();
        let _ = write!(line, "{}", values[0] as u64);
        for &v in &values[1..] {
            line.push(b',');
            write_number(line, &mut self.digits, v);
        }
        line.push(b'\n');
        line
    }
}

/// Appends `x` exactly as `format!("{x}")` writes it (positional notation, the
/// shortest digits that read back to `x`), from zmij's shortest digits (Schubfach):
/// core's formatting of a float costs about 80 ns, ryu's about 25, zmij's less.
/// They all take the shortest digits nearest to `x` and differ only on a tie,
/// where `x` lies exactly halfway between two candidates (685047179210286.25: ryu
/// writes .2, core .3), and those few values go to core.
fn write_number(out: &mut Vec<u8>, buf: &mut zmij::Buffer, x: f64) {
    if !x.is_finite() || may_tie(x) {
        let _ = write!(out, "{x}");
        return;
    }
    let s = buf.format_finite(x).as_bytes();
    // In its fixed range zmij writes positional digits as core does, but for an
    // integer's ".0": those are copied (most of a run's numbers).
    // An exponent is in the last five bytes ("e-324"), if anywhere.
    if !s[s.len().saturating_sub(5)..].contains(&b'e') {
        out.extend_from_slice(s.strip_suffix(b".0").unwrap_or(s));
        return;
    }
    let (neg, s) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, s),
    };
    // The digits without the point, where the point goes (digits before it), and
    // the exponent.
    let mut digits = [0u8; 24];
    let mut n = 0;
    let mut point: Option<i32> = None;
    let mut exp = 0i32;
    let mut i = 0;
    while i < s.len() {
        match s[i] {
            b'.' => point = Some(n as i32),
            b'e' => {
                let (sign, rest) = match s.get(i + 1) {
                    Some(b'-') => (-1, &s[i + 2..]),
                    Some(b'+') => (1, &s[i + 2..]),
                    _ => (1, &s[i + 1..]),
                };
                exp = sign * rest.iter().fold(0i32, |a, d| a * 10 + (d - b'0') as i32);
                break;
            }
            d => {
                if n < digits.len() {
                    digits[n] = d;
                    n += 1;
                }
            }
        }
        i += 1;
    }
    let mut point = point.unwrap_or(n as i32);
    let mut first = 0;
    while first < n && digits[first] == b'0' {
        first += 1;
        point -= 1;
    }
    while n > first && digits[n - 1] == b'0' {
        n -= 1;
    }
    if neg {
        out.push(b'-');
    }
    let digits = &digits[first..n];
    if digits.is_empty() {
        out.push(b'0');
        return;
    }
    let point = point + exp;
    let len = digits.len() as i32;
    if point <= 0 {
        out.extend_from_slice(b"0.");
        out.resize(out.len() + (-point) as usize, b'0');
        out.extend_from_slice(digits);
    } else if point >= len {
        out.extend_from_slice(digits);
        out.resize(out.len() + (point - len) as usize, b'0');
    } else {
        out.extend_from_slice(&digits[..point as usize]);
        out.push(b'.');
        out.extend_from_slice(&digits[point as usize..]);
    }
}

/// Whether `x` could lie exactly halfway between two shortest decimal candidates:
/// only when its exact decimal expansion has at most 18 significant digits
/// (`x = m 2^e` with `m` odd and `m 5^-e < 10^18`), or it is an integer beyond
/// 2^53. Such values have few significant bits (0.5, 1.25, 2^60); a simulated
/// quantity almost never does.
fn may_tie(x: f64) -> bool {
    let bits = x.abs().to_bits();
    let biased = (bits >> 52) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    let (mut m, mut e) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    };
    if m == 0 {
        return false;
    }
    let tz = m.trailing_zeros();
    m >>= tz;
    e += tz as i32;
    if e >= 0 {
        return x.abs() >= 9_007_199_254_740_992.0;
    }
    match POW5.get((-e) as usize) {
        Some(&p) => (m as u128) * (p as u128) < 1_000_000_000_000_000_000,
        None => false,
    }
}

/// `5^k` for `k` up to 26 (the last below `10^19`): a tie needs `m 5^k < 10^18`.
const POW5: [u64; 27] = {
    let mut p = [1u64; 27];
    let mut k = 1;
    while k < 27 {
        p[k] = p[k - 1] * 5;
        k += 1;
    }
    p
};

/// A file written under `NAME.partial` and renamed to `NAME` by [`PartialFile::commit`].
pub struct PartialFile {
    pub target: PathBuf,
    pub partial: PathBuf,
}

impl PartialFile {
    pub fn create(target: &Path) -> std::io::Result<(Self, BufWriter<File>)> {
        let mut partial = target.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let file = File::create(&partial)?;
        Ok((
            PartialFile {
                target: target.to_owned(),
                partial,
            },
            BufWriter::with_capacity(1 << 16, file),
        ))
    }

    pub fn commit(&self, mut w: BufWriter<File>) -> std::io::Result<()> {
        w.flush()?;
        w.get_ref().sync_all()?;
        drop(w);
        std::fs::rename(&self.partial, &self.target)
    }
}

#[cfg(test)]
mod tests {
    use super::write_number;
    use crate::sim::{MemorySink, Sink};
    use std::sync::{Arc, Mutex};

    /// A shared buffer that refuses writes beyond `limit` bytes.
    #[derive(Clone)]
    struct Shared {
        bytes: Arc<Mutex<Vec<u8>>>,
        limit: usize,
    }

    impl std::io::Write for Shared {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            let mut b = self.bytes.lock().unwrap();
            if b.len() + buf.len() > self.limit {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "disk full",
                ));
            }
            b.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn jib_rows() -> (crate::sim::Columns, Vec<crate::sim::StepRow<2, 1>>) {
        let text = crate::world::bundled::WORLDS
            .iter()
            .find(|(n, _)| *n == "jib_line")
            .unwrap()
            .1;
        let world = crate::world::World::from_text("jib_line", text, &[]).unwrap();
        let crate::world::AnyScenario::Jib(s) = world.build().unwrap() else {
            unreachable!()
        };
        let mut sink = MemorySink::default();
        s.run(&s.settings, &mut sink, None).unwrap();
        (s.coordinates(), sink.rows)
    }

    /// Through [`crate::sim::Background`]: every row arrives, in order, one number
    /// per column; a sink dropped without being finished still writes them all; a
    /// write that fails stops the rows within a few batches and `into_inner` gives
    /// its error, the lines before it whole.
    #[test]
    fn a_background_csv_writes_every_row_and_reports_a_failure() {
        use crate::sim::Background;
        let (columns, rows) = jib_rows();
        let width = super::row_width(&columns);
        let out = Shared {
            bytes: Arc::default(),
            limit: usize::MAX,
        };
        let mut sink =
            Background::new(super::CsvSink::new(out.clone(), &columns).unwrap()).unwrap();
        for r in &rows {
            sink.row(r).unwrap();
        }
        drop(sink);
        let text = String::from_utf8(out.bytes.lock().unwrap().clone()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), rows.len() + 1);
        for (k, line) in lines[1..].iter().enumerate() {
            assert_eq!(line.split(',').count(), width);
            assert_eq!(line.split(',').next().unwrap(), rows[k].step.to_string());
        }
        assert!(rows.len() > 8000, "{}", rows.len());

        let out = Shared {
            bytes: Arc::default(),
            limit: 20_000,
        };
        let mut sink =
            Background::new(super::CsvSink::new(out.clone(), &columns).unwrap()).unwrap();
        let refused = rows.iter().position(|r| sink.row(r).is_err());
        let refused = refused.expect("the failed write stops the rows");
        assert!(refused < 20 * 256, "{refused}");
        let err = sink.into_inner().err().expect("the write's error");
        assert_eq!(err.kind(), std::io::ErrorKind::StorageFull);
        let kept = out.bytes.lock().unwrap().clone();
        assert!(
            kept.len() > 10_000 && kept.len() <= 20_000,
            "{}",
            kept.len()
        );
        assert_eq!(kept.last(), Some(&b'\n'));
    }

    fn both(x: f64) -> (String, String) {
        let mut out = Vec::new();
        write_number(&mut out, &mut zmij::Buffer::new(), x);
        (String::from_utf8(out).unwrap(), format!("{x}"))
    }

    /// Byte for byte what `{}` prints, over special values, every power of ten,
    /// subnormals, integers, and a million random bit patterns and magnitudes.
    #[test]
    fn numbers_are_written_as_display_writes_them() {
        let mut checked = 0;
        let mut check = |x: f64| {
            let (a, b) = both(x);
            assert_eq!(a, b, "bits {:#x}", x.to_bits());
            checked += 1;
        };
        for x in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.5,
            1.5,
            10.0,
            100.0,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            123456789.0,
            0.000001,
            1e-7,
            5e-324,
            -5e-324,
            2.2250738585072014e-308,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            f64::EPSILON,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            4.445517498970155e-162,
            0.3,
            2.0 / 3.0,
            f64::from_bits(0x4303_785f_ce2b_7172), // 685047179210286.25, a tie
            f64::from_bits(0x430f_4004_a194_67ca), // 1099514114116857.25
            0.25,
            2f64.powi(60),
            2f64.powi(54) + 2.0,
        ] {
            check(x);
        }
        for e in -325..=308 {
            check(10f64.powi(e));
            check(-1.2345678901234567 * 10f64.powi(e));
        }
        let mut rng = crate::rng::SplitMix::new(42);
        for _ in 0..500_000 {
            check(f64::from_bits(rng.next_u64()));
        }
        // Values with few significant bits, where ties live.
        for _ in 0..200_000 {
            let m = (rng.next_u64() >> (11 + rng.next_u64() % 50)) as f64;
            let e = (rng.next_u64() % 80) as i32 - 40;
            check(m * 2f64.powi(e));
        }
        for _ in 0..500_000 {
            let m = rng.unit() * 2.0 - 1.0;
            let e = (rng.next_u64() % 40) as i32 - 20;
            check(m * 10f64.powi(e));
            check((m * 1e6).round());
        }
        assert!(checked > 1_700_000, "{checked}");
    }
}
