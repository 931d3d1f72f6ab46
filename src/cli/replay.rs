//! `oramg replay`: a recording's UDP payloads sent to a host, each on its
//! recorded destination port, with the recorded timing (or faster).

use std::fs::File;
use std::io::BufReader;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Args;
use oramg::live::replay;

use super::args;
use super::output::Stdout;

/// Replays a recording onto the network.
///
/// Sends every UDP payload of the pcap to HOST on its recorded destination
/// port, at the recorded times (--rate X: X times faster; --max-speed: no
/// waiting).
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording (pcap or pcapng)
    #[arg(long, value_name = "F.pcap")]
    pcap: PathBuf,
    /// Where to send
    #[arg(long, value_name = "HOST")]
    to: String,
    /// Speed relative to the recording
    #[arg(long, value_name = "X", default_value_t = 1.0, value_parser = args::positive, conflicts_with = "max_speed")]
    rate: f64,
    /// Send as fast as possible
    #[arg(long)]
    max_speed: bool,
    /// Wait until this file exists before sending (the file `oramg live
    /// --ready-file` writes once it listens), so no datagram is sent to
    /// a receiver not yet listening
    #[arg(long, value_name = "FILE")]
    wait_for: Option<PathBuf>,
    /// How long --wait-for waits, s
    #[arg(long, value_name = "S", default_value_t = 30.0, value_parser = args::positive, requires = "wait_for")]
    wait_timeout_s: f64,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
}

/// Runs `oramg replay`.
pub fn run(a: &ReplayArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let file = File::open(&a.pcap).with_context(|| format!("cannot open {}", a.pcap.display()))?;
    if let Some(ready) = &a.wait_for {
        let deadline = Instant::now() + Duration::from_secs_f64(a.wait_timeout_s);
        while !ready.exists() {
            if Instant::now() > deadline {
                bail!(
                    "{} did not appear within {} s (--wait-for): is `oramg live --ready-file {}` running?",
                    ready.display(),
                    a.wait_timeout_s,
                    ready.display()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let rate = (!a.max_speed).then_some(a.rate);
    let s = replay(BufReader::new(file), &a.to, rate)
        .with_context(|| format!("replaying {} to {}", a.pcap.display(), a.to))?;
    if s.datagrams == 0 {
        bail!("{} holds no UDP datagram", a.pcap.display());
    }
    if a.json {
        return out.json(&s);
    }
    writeln!(
        out,
        "sent {} datagrams ({} bytes) to {} in {:.3} s (recorded {:.3} s); latest {:.3} ms behind",
        s.datagrams, s.bytes, a.to, s.wall_s, s.recorded_s, s.max_late_ms
    )?;
    Ok(())
}
