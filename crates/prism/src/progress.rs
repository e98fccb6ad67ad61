//! A progress bar on stderr that a render core drives through [`RenderProgress`].

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use prism_core::RenderProgress;
use std::io::IsTerminal;

/// An indicatif bar counting a render's work units (tiles × passes) on stderr. It draws only
/// when stderr is a terminal: piped or redirected, it writes nothing at all.
pub struct BarProgress {
    bar: ProgressBar,
}

impl BarProgress {
    /// A bar on stderr, or a hidden one when stderr is not a terminal.
    pub fn stderr() -> Self {
        Self::new(std::io::stderr().is_terminal())
    }

    /// A bar on stderr when `visible`, otherwise one that never draws.
    pub fn new(visible: bool) -> Self {
        let target = if visible {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(0), target);
        let style = ProgressStyle::with_template(
            "{spinner} rendering [{bar:40}] {percent:>3}% {elapsed_precise} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
        bar.set_style(style);
        Self { bar }
    }
}

impl RenderProgress for BarProgress {
    fn begin(&self, work_units: u64) {
        self.bar.set_length(work_units);
        self.bar.set_position(0);
        self.bar.reset_elapsed();
        self.bar.reset_eta();
    }

    fn advance(&self, units: u64) {
        self.bar.inc(units);
    }

    fn finish(&self) {
        // Leave the terminal clean: the summary on stdout follows.
        self.bar.finish_and_clear();
    }
}

impl Drop for BarProgress {
    fn drop(&mut self) {
        // A render that failed half-way must not leave a stale bar behind.
        if !self.bar.is_finished() {
            self.bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_units_from_many_threads() {
        let p = BarProgress::new(false);
        assert!(p.bar.is_hidden());
        p.begin(100);
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| {
                    for _ in 0..25 {
                        p.advance(1);
                    }
                });
            }
        });
        assert_eq!((p.bar.position(), p.bar.length()), (100, Some(100)));
        p.finish();
        // A second render call starts again from zero.
        p.begin(10);
        assert_eq!((p.bar.position(), p.bar.length()), (0, Some(10)));
    }
}
