//! A progress bar for long renders: drawn on a terminal, silent when stderr is piped.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A tile-progress bar; hidden unless stderr is a terminal.
pub struct TileProgress {
    bar: ProgressBar,
}

impl TileProgress {
    /// A bar labelled `label`; shown only on a terminal.
    pub fn new(label: &str) -> TileProgress {
        let bar = ProgressBar::hidden();
        if std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::stderr_with_hz(10));
            bar.set_style(
                ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} tiles {elapsed}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            bar.set_message(label.to_string());
            bar.enable_steady_tick(Duration::from_millis(200));
        }
        TileProgress { bar }
    }

    /// The callback the renderer calls per tile.
    pub fn update(&self, done: usize, total: usize) {
        if self.bar.length() != Some(total as u64) {
            self.bar.set_length(total as u64);
        }
        self.bar.set_position(done as u64);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
