//! Standard output for reports: explicit writes to the locked stdout, so
//! a reader that goes away (`| head -c1`, `| true`) ends the command
//! quietly instead of panicking inside `println!`.

use std::fmt;
use std::io::{self, Write};

use serde::Serialize;

/// Stdout was closed by its reader; `main` exits 0 without a message.
#[derive(Debug)]
pub struct StdoutClosed;

impl fmt::Display for StdoutClosed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("standard output was closed")
    }
}

impl std::error::Error for StdoutClosed {}

/// Whether `e` (or anything in its chain) is a closed stdout.
pub fn is_stdout_closed(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.is::<StdoutClosed>())
}

fn classify(e: io::Error) -> anyhow::Error {
    if e.kind() == io::ErrorKind::BrokenPipe {
        anyhow::Error::new(StdoutClosed)
    } else {
        anyhow::Error::new(e).context("writing to standard output")
    }
}

/// The locked standard output; `write!`/`writeln!` on it give
/// `anyhow::Result`.
pub struct Stdout {
    out: io::StdoutLock<'static>,
}

impl Stdout {
    /// Locks stdout for the command's whole run.
    pub fn new() -> Self {
        Stdout {
            out: io::stdout().lock(),
        }
    }

    /// Writes formatted text (what `write!` and `writeln!` call).
    pub fn write_fmt(&mut self, args: fmt::Arguments<'_>) -> anyhow::Result<()> {
        self.out.write_fmt(args).map_err(classify)
    }

    /// Writes text as it is.
    pub fn text(&mut self, s: &str) -> anyhow::Result<()> {
        self.out.write_all(s.as_bytes()).map_err(classify)
    }

    /// Writes `report` as one line of compact JSON.
    pub fn json<T: Serialize>(&mut self, report: &T) -> anyhow::Result<()> {
        let mut ser = serde_json::Serializer::with_formatter(&mut self.out, DisplayFloats);
        report
            .serialize(&mut ser)
            .map_err(|e| classify(io::Error::from(e)))?;
        self.text("\n")
    }

    /// Flushes what is still buffered.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.out.flush().map_err(classify)
    }
}

/// serde_json's compact format with floats printed by Rust's `Display`
/// (`36`, `0.0001`, never an exponent), as the reports always printed
/// them; non-finite numbers are `null` (serde_json writes those itself).
struct DisplayFloats;

impl serde_json::ser::Formatter for DisplayFloats {
    fn write_f64<W: ?Sized + Write>(&mut self, writer: &mut W, value: f64) -> io::Result<()> {
        write!(writer, "{value}")
    }

    fn write_f32<W: ?Sized + Write>(&mut self, writer: &mut W, value: f32) -> io::Result<()> {
        write!(writer, "{value}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Sample {
        whole: f64,
        small: f64,
        nan: f64,
        count: u64,
        name: &'static str,
    }

    #[test]
    fn floats_print_as_display_and_non_finite_as_null() {
        let mut buf = Vec::new();
        let mut ser = serde_json::Serializer::with_formatter(&mut buf, DisplayFloats);
        Sample {
            whole: 36.0,
            small: 1e-7,
            nan: f64::NAN,
            count: 7,
            name: "a\"b",
        }
        .serialize(&mut ser)
        .unwrap();
        assert_eq!(
            String::from_utf8(buf).unwrap(),
            r#"{"whole":36,"small":0.0000001,"nan":null,"count":7,"name":"a\"b"}"#
        );
    }

    #[test]
    fn a_broken_pipe_is_recognised_through_context() {
        let e = classify(io::Error::from(io::ErrorKind::BrokenPipe)).context("writing the report");
        assert!(is_stdout_closed(&e));
        let e = classify(io::Error::from(io::ErrorKind::PermissionDenied));
        assert!(!is_stdout_closed(&e));
    }
}
