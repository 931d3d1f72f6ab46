//! `oramg probe`: the inventory of any recording (ports, packet sizes, the
//! profiles and pixels per column they fit, sensor ids, frames and their
//! completeness), and with metadata what it makes of the recording and why
//! no frame is complete — to find the right metadata for a recording.

use std::fs::File;
use std::io::BufReader;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use oramg::io::metadata::SensorInfo;
use oramg::probe::{probe, Inventory};
use oramg::scan::describe_formats;

use super::output::Stdout;

/// Lists what a recording holds: UDP ports, datagram sizes, which lidar
/// profile and pixels per column each size fits, the sensor ids in the
/// packet headers, frames and how complete each is.
///
/// With --metadata, also how that metadata reads the recording and, when
/// no frame is complete, why. `probe` is an inventory: it exits 0 whatever
/// it finds; with --check it exits 1 when the metadata makes no complete
/// frame of the recording (they do not belong together).
#[derive(Debug, Args)]
pub struct ProbeArgs {
    /// The recording (pcap or pcapng)
    #[arg(long, value_name = "F.pcap")]
    pcap: PathBuf,
    /// Sensor metadata JSON to check the recording against
    #[arg(long, value_name = "M.json")]
    metadata: Option<PathBuf>,
    /// Exit with 1 when the metadata makes no complete frame of the
    /// recording (after the report)
    #[arg(long, requires = "metadata")]
    check: bool,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
}

/// Runs `oramg probe`.
pub fn run(a: &ProbeArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let info = match &a.metadata {
        Some(m) => {
            let text = oramg::io::read_text(m)
                .with_context(|| format!("cannot read metadata {}", m.display()))?;
            Some(
                SensorInfo::from_json(&text)
                    .with_context(|| format!("reading metadata {}", m.display()))?,
            )
        }
        None => None,
    };
    let file = File::open(&a.pcap).with_context(|| format!("cannot open {}", a.pcap.display()))?;
    let inv = probe(BufReader::new(file), info.as_ref())
        .with_context(|| format!("reading {}", a.pcap.display()))?;
    if a.json {
        out.json(&inv)?;
    } else {
        out.text(&text_report(&a.pcap.display().to_string(), &inv))?;
    }
    if let (true, Some(m)) = (a.check, &inv.metadata) {
        if m.frames_complete == 0 {
            anyhow::bail!(
                "--check: {} makes no complete frame of {} ({} frame(s) seen): they do not belong together (see the report)",
                a.metadata.as_deref().map_or_else(String::new, |p| p.display().to_string()),
                a.pcap.display(),
                m.frames
            );
        }
    }
    Ok(())
}

/// `N frame(s) (frame_id: columns) a: n, …` for the first 8 of `frames`
/// (`total` in all).
fn frame_list(frames: &[oramg::scan::FrameSeen], total: u64) -> String {
    let listed: Vec<String> = frames
        .iter()
        .take(8)
        .map(|f| format!("{}: {}", f.frame_id, f.columns_received))
        .collect();
    let more = total.saturating_sub(listed.len() as u64);
    format!(
        "{total} frame(s) (frame_id: columns) {}{}",
        listed.join(", "),
        if more > 0 {
            format!(", … {more} more")
        } else {
            String::new()
        }
    )
}

fn text_report(name: &str, inv: &Inventory) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let p = &inv.pcap;
    let _ = writeln!(
        s,
        "{name}: {} record(s), {} UDP datagram(s) ({} IPv6, {} reassembled from fragments)",
        p.records, p.datagrams, p.ipv6, p.reassembled
    );
    if let Some(d) = p.damage {
        let _ = writeln!(
            s,
            "damaged: {} at byte {}; {} byte(s) after it not read",
            d.describe(),
            p.damage_offset.unwrap_or(0),
            p.bytes_lost
        );
    }
    if p.records_length_mismatch
        + p.truncated
        + p.fragments_dropped
        + p.malformed
        + p.fragments_overlapping
        > 0
    {
        let _ = writeln!(
            s,
            "records: {} with a length field that disagreed with their packet, {} cut by the snap length, {} malformed; {} fragment set(s) incomplete, {} fragment(s) overlapping an earlier one (the later kept)",
            p.records_length_mismatch,
            p.truncated,
            p.malformed,
            p.fragments_dropped,
            p.fragments_overlapping
        );
    }
    for port in &inv.ports {
        let _ = writeln!(s, "port {}: {} datagram(s)", port.port, port.datagrams);
        for (len, size) in &port.sizes {
            let fits = describe_formats(*len);
            let _ = writeln!(s, "  {len} bytes × {}: {fits}", size.datagrams);
            let either = if size.sensors_if_fusa.is_empty() {
                ""
            } else {
                " (read with the standard header)"
            };
            for (ids, n) in &size.sensors {
                let _ = writeln!(
                    s,
                    "    sensor serial {} init_id {}: {n} packet(s){either}",
                    ids.prod_sn, ids.init_id
                );
            }
            for (ids, n) in &size.sensors_if_fusa {
                let _ = writeln!(
                    s,
                    "    or, if the sensor streams FUSA_RNG15_RFL8_NIR8_DUAL (FUSA header), serial {} init_id {}: {n} packet(s)",
                    ids.prod_sn, ids.init_id
                );
            }
            if size.frames_total > 0 {
                let _ = writeln!(s, "    {}", frame_list(&size.frames, size.frames_total));
                if size.frames_total_if_fusa > 0 {
                    let _ = writeln!(
                        s,
                        "    or, read with the FUSA header, {}",
                        frame_list(&size.frames_if_fusa, size.frames_total_if_fusa)
                    );
                }
                if let Some(c) = size.columns_per_frame_guess {
                    let _ = writeln!(
                        s,
                        "    measurement_ids up to {} fit {c} columns per frame: {} frame(s) complete at {c}",
                        size.columns_seen.saturating_sub(1),
                        size.frames_complete_guess
                    );
                }
            }
        }
    }
    if inv.datagrams_unlisted > 0 {
        let _ = writeln!(
            s,
            "{} datagram(s) to further ports or of further sizes: counted, not listed",
            inv.datagrams_unlisted
        );
    }
    if let Some(m) = &inv.metadata {
        let ids = |v: Option<String>| v.unwrap_or_else(|| "not given".into());
        let _ = writeln!(
            s,
            "metadata: port {}, {} with {} pixels per column ({}-byte packets), {} columns, serial {}, init_id {}",
            m.lidar_port,
            m.profile,
            m.pixels_per_column,
            m.packet_bytes,
            m.columns,
            ids(m.prod_sn.map(|v| v.to_string())),
            ids(m.init_id.map(|v| v.to_string()))
        );
        let _ = writeln!(
            s,
            "  {} packet(s) taken, {} of another length, {} of another sensor; {} of {} frame(s) complete",
            m.packets, m.datagrams_wrong_size, m.datagrams_other_sensor, m.frames_complete, m.frames
        );
        // A refused packet is said even where a frame is complete (the
        // diagnosis is only for when none is).
        if let Some(crc) = m.crc.as_ref().filter(|_| m.frames_complete > 0) {
            let _ = writeln!(s, "  - {crc}");
        }
        for why in &m.diagnosis {
            let _ = writeln!(s, "  - {why}");
        }
    }
    s
}
