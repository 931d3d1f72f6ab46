//! Progress on stderr for long work: an indicatif bar when stderr is a
//! terminal, nothing (or plain note lines) in pipes, logs and tests.

use std::io::{IsTerminal, Write};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// Prints a line on stderr (a closed stderr is ignored: the line is only
/// a note).
pub fn note(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// A progress bar that exists only on a terminal.
pub struct Progress {
    bar: Option<ProgressBar>,
}

impl Progress {
    fn on_terminal(make: impl FnOnce() -> ProgressBar) -> Self {
        Progress {
            bar: std::io::stderr().is_terminal().then(make),
        }
    }

    /// A bar counting `len` steps of `what`.
    pub fn bar(len: u64, what: &str) -> Self {
        let what = what.to_owned();
        Self::on_terminal(|| {
            let style = ProgressStyle::with_template(
                "{msg} [{bar:32}] {pos}/{len} ({elapsed}, {eta} left)",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
            ProgressBar::new(len).with_style(style).with_message(what)
        })
    }

    /// A spinner for work of unknown length.
    pub fn spinner(what: &str) -> Self {
        let what = what.to_owned();
        Self::on_terminal(|| {
            let style = ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner());
            let bar = ProgressBar::new_spinner()
                .with_style(style)
                .with_message(what);
            bar.enable_steady_tick(Duration::from_millis(100));
            bar
        })
    }

    /// Whether a bar is drawn (stderr is a terminal).
    pub fn is_drawn(&self) -> bool {
        self.bar.is_some()
    }

    /// Sets the total and the steps done.
    pub fn set(&self, done: u64, total: u64) {
        if let Some(bar) = &self.bar {
            bar.set_length(total);
            bar.set_position(done);
        }
    }

    /// One step done.
    pub fn step(&self) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
    }

    /// Prints a line on stderr, above the bar when there is one.
    pub fn note(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.suspend(|| note(line)),
            None => note(line),
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
