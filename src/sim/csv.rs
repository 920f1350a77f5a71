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
        }
        header.push('\n');
        out.write_all(header.as_bytes())?;
        Ok(CsvSink {
            out,
            physics: columns.physics,
            obstacles: columns.obstacles,
            payload: columns.payload,
        })
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write, const N: usize, const C: usize> Sink<N, C> for CsvSink<W> {
    fn row(&mut self, r: &StepRow<N, C>) -> std::io::Result<()> {
        let o = &mut self.out;
        // `{}` prints the shortest representation that round-trips: exact and deterministic.
        write!(o, "{},{},{},{},{}", r.step, r.time, r.s, r.sp, r.dsp)?;
        for v in r.config.iter().chain(r.reference.iter()) {
            write!(o, ",{v}")?;
        }
        write!(o, ",{}", r.error.norm())?;
        for v in r.error.iter() {
            write!(o, ",{v}")?;
        }
        write!(o, ",{},{}", r.distance, r.planar_distance)?;
        for v in r
            .steering
            .iter()
            .chain(r.steering_rate.iter())
            .chain(r.plant.steering_rate.iter())
        {
            write!(o, ",{v}")?;
        }
        write!(
            o,
            ",{},{},{},{},{},{}",
            r.speed, r.alignment, r.plant.disagreement, r.mode, r.fixture, r.penetration
        )?;
        if self.physics {
            let p = &r.plant;
            for v in p
                .slip
                .iter()
                .chain(p.force.iter())
                .chain(p.skid.iter())
                .chain(p.wrench.iter())
            {
                write!(o, ",{v}")?;
            }
            write!(o, ",{}", p.kinetic_energy)?;
            if self.obstacles {
                write!(o, ",{},{},{}", p.contacts, p.contact_force, p.clearance)?;
            }
            if let Some(c) = self.payload {
                write!(o, ",{}", c.value(p))?;
            }
        }
        writeln!(o)
    }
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
