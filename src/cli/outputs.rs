//! What `cobot run` shows beside its summary: the progress bar.

use cobot::sim::Sink;
use std::time::Instant;

/// A progress bar on stderr, shown only once a run has taken two seconds (and never
/// with `--quiet` or when stderr is not a terminal).
pub(super) struct Progress {
    pub(super) bar: indicatif::ProgressBar,
    start: Instant,
    quiet: bool,
    shown: bool,
}

impl Progress {
    pub(super) fn new(total: u64, quiet: bool) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(total),
            indicatif::ProgressDrawTarget::hidden(),
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} steps, {elapsed} elapsed, {eta} left",
        ) {
            bar.set_style(style);
        }
        Progress {
            bar,
            start: Instant::now(),
            quiet,
            shown: false,
        }
    }
}

impl<const N: usize, const C: usize> Sink<N, C> for Progress {
    fn row(&mut self, row: &cobot::sim::StepRow<N, C>) -> std::io::Result<()> {
        if row.step >= self.bar.position() + 4096 {
            if !self.shown && !self.quiet && self.start.elapsed().as_secs_f64() > 2.0 {
                self.bar
                    .set_draw_target(indicatif::ProgressDrawTarget::stderr_with_hz(4));
                self.shown = true;
            }
            self.bar.set_position(row.step);
        }
        Ok(())
    }
}
