//! The per-step CSV, streamed as the run goes. It is written under a `.partial`
//! name and renamed only when the run completes, so a failed or interrupted run
//! never leaves a file that looks complete.

use super::{Columns, Sink, StepRow};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub struct CsvSink<W: Write> {
    out: W,
    physics: bool,
    obstacles: bool,
    payload: Option<super::PayloadColumn>,
    human: bool,
    /// The row being written, and ryu's buffer: kept, so a row allocates nothing.
    line: Vec<u8>,
    digits: ryu::Buffer,
}

impl<W: Write> CsvSink<W> {
    pub fn new(mut out: W, columns: &Columns) -> std::io::Result<Self> {
        let mut header = String::from("step,t,s,sp,dsp");
        for c in &columns.coordinates {
            header.push(',');
            header.push_str(c);
        }
        for c in &columns.coordinates {
            header.push_str(",ref_");
            header.push_str(c);
        }
        header.push_str(",err_norm");
        for c in &columns.coordinates {
            header.push_str(",err_");
            header.push_str(c);
        }
        header.push_str(",distance,planar_distance");
        let per_cvt = |header: &mut String, prefix: &str| {
            (0..columns.cvts).for_each(|i| header.push_str(&format!(",{prefix}_{i}")))
        };
        for prefix in ["phi", "phi_rate", "phi_rate_measured"] {
            per_cvt(&mut header, prefix);
        }
        header.push_str(",speed,alignment,disagreement,mode,fixture,penetration");
        if columns.physics {
            for prefix in ["slip", "force", "skid"] {
                per_cvt(&mut header, prefix);
            }
            header.push_str(if columns.coordinates.len() >= 3 {
                ",fx,fy,tz"
            } else {
                ",fx,fy"
            });
            header.push_str(",kinetic_energy");
            if columns.obstacles {
                header.push_str(",contact,contact_force,clearance");
            }
            if let Some(p) = columns.payload {
                header.push(',');
                header.push_str(p.name());
            }
            if columns.human {
                header.push_str(
                    ",hand_x,hand_y,intent_x,intent_y,path_error,human_power,human_work,passivity_margin",
                );
            }
        }
        header.push('\n');
        out.write_all(header.as_bytes())?;
        Ok(CsvSink {
            out,
            physics: columns.physics,
            obstacles: columns.obstacles,
            payload: columns.payload,
            human: columns.human,
            line: Vec::with_capacity(1024),
            digits: ryu::Buffer::new(),
        })
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write, const N: usize, const C: usize> Sink<N, C> for CsvSink<W> {
    fn row(&mut self, r: &StepRow<N, C>) -> std::io::Result<()> {
        // The row is built in a buffer kept between rows, then written at once.
        let mut line = std::mem::take(&mut self.line);
        line.clear();
        let digits = &mut self.digits;
        let mut put = |o: &mut Vec<u8>, v: f64| {
            o.push(b',');
            write_number(o, digits, v);
        };
        let o = &mut line;
        let _ = write!(o, "{}", r.step);
        for v in [r.time, r.s, r.sp, r.dsp] {
            put(o, v);
        }
        for v in r.config.iter().chain(r.reference.iter()) {
            put(o, *v);
        }
        put(o, r.error.norm());
        for v in r.error.iter() {
            put(o, *v);
        }
        put(o, r.distance);
        put(o, r.planar_distance);
        for v in r
            .steering
            .iter()
            .chain(r.steering_rate.iter())
            .chain(r.plant.steering_rate.iter())
        {
            put(o, *v);
        }
        for v in [
            r.speed,
            r.alignment,
            r.plant.disagreement,
            r.mode,
            r.fixture,
            r.penetration,
        ] {
            put(o, v);
        }
        if self.physics {
            let p = &r.plant;
            for v in p
                .slip
                .iter()
                .chain(p.force.iter())
                .chain(p.skid.iter())
                .chain(p.wrench.iter())
            {
                put(o, *v);
            }
            put(o, p.kinetic_energy);
            if self.obstacles {
                for v in [p.contacts, p.contact_force, p.clearance] {
                    put(o, v);
                }
            }
            if let Some(c) = self.payload {
                put(o, c.value(p));
            }
            if self.human {
                let h = &r.hand;
                for v in [
                    h.point[0],
                    h.point[1],
                    h.intent[0],
                    h.intent[1],
                    h.path_error,
                    h.power,
                    r.energy_in,
                    r.passivity_margin,
                ] {
                    put(o, v);
                }
            }
        }
        line.push(b'\n');
        let written = self.out.write_all(&line);
        self.line = line;
        written
    }
}

/// Appends `x` exactly as `format!("{x}")` writes it (positional notation, the
/// shortest digits that read back to `x`), from ryu's shortest digits: core's
/// formatting of a float costs about 80 ns, ryu's about 25. Both take the
/// shortest digits nearest to `x`; they differ only on a tie, where `x` lies
/// exactly halfway between two candidates (685047179210286.25: ryu writes .2,
/// core .3), and those few values go to core.
fn write_number(out: &mut Vec<u8>, buf: &mut ryu::Buffer, x: f64) {
    if !x.is_finite() || may_tie(x) {
        let _ = write!(out, "{x}");
        return;
    }
    let s = buf.format_finite(x).as_bytes();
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
    if -e > 26 {
        return false;
    }
    (m as u128) * 5u128.pow((-e) as u32) < 1_000_000_000_000_000_000
}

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

    fn both(x: f64) -> (String, String) {
        let mut out = Vec::new();
        write_number(&mut out, &mut ryu::Buffer::new(), x);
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
