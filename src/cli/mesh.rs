//! `oramg mesh`: an Ouster recording (metadata + pcap) meshed, consecutive
//! complete frames as the donuts.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;
use oramg::io::export::{ExportMesh, MeshFormat};
use oramg::io::metadata::SensorInfo;
use oramg::io::ply::{write_ply_with_second_return, PlyFormat, SecondReturnPly, VertexExtras};
use oramg::pipeline::run_rig_on;
use oramg::scan::RangeFrame;
use serde::Serialize;

use super::args::{self, BackendChoice, GpuMemoryChoice};
use super::export::{output_format, vertex_colors, write_other, ColorSources, ExportColor};
use super::motor_args::MotorArgs;
use super::output::Stdout;
use super::progress::Progress;
use super::recording::{damage_text, donuts_of_recording, RecordingDonuts, RecordingInput};
use super::report::{counts_lines, ms_since, CountsReport, StatsReport};
use super::rigargs::RigArgs;

/// Meshes an Ouster recording.
///
/// Consecutive complete frames become donuts at the motor angles (default:
/// every complete frame, 33.537° apart). Writes reflectivity per vertex,
/// and donut/column/beam with --vertex-ids.
#[derive(Debug, Args)]
pub struct MeshArgs {
    /// The sensor's metadata JSON (legacy or nested form) [default: the rig
    /// file's]
    #[arg(long, value_name = "M.json", required_unless_present = "rig")]
    metadata: Option<PathBuf>,
    /// The recording: a pcap or pcapng of the sensor's UDP packets (IPv4 or
    /// IPv6)
    #[arg(long, value_name = "F.pcap")]
    pcap: PathBuf,
    /// The mesh file to write; its extension picks the format: .ply, .stl
    /// (binary), .obj, .dxf (3DFACE) or .glb (glTF binary)
    #[arg(
        short = 'o',
        long = "output",
        value_name = "FILE",
        default_value = "mesh.ply"
    )]
    output: PathBuf,
    /// Write ASCII PLY instead of binary little-endian
    #[arg(long)]
    ascii: bool,
    /// Vertex colours to add (.ply, .obj and .glb)
    #[arg(long, value_enum, value_name = "SCHEME")]
    color: Option<ExportColor>,
    /// Print one JSON object instead of text
    #[arg(long)]
    json: bool,
    /// Add donut, column and beam to every vertex of the PLY
    #[arg(long)]
    vertex_ids: bool,
    /// Where the frames are meshed
    #[arg(long, value_enum, default_value_t = BackendChoice::Cpu)]
    backend: BackendChoice,
    /// Where CUDA frames live: `mapped` (zero-copy host memory, the
    /// default on an integrated GPU such as a Jetson's) or `device`
    #[arg(long, value_enum, default_value_t = GpuMemoryChoice::Auto)]
    gpu_memory: GpuMemoryChoice,
    /// Which return of a dual-return profile to mesh: `both` meshes the
    /// first and writes the second as a point set and a per-vertex
    /// `second_range_mm`
    #[arg(long = "return", value_enum, default_value_t = ReturnChoice::First)]
    return_choice: ReturnChoice,
    /// Refuse a damaged recording (cut off, a record whose length lies,
    /// garbage after the last record, records cut by the snap length)
    /// instead of meshing the complete frames before the damage
    #[arg(long)]
    strict: bool,
    /// Close the mesh's holes and write the watertight model (faces gain a
    /// `synthetic` flag; see `oramg close`)
    #[arg(long)]
    watertight: bool,
    #[command(flatten)]
    close: super::closing::CloseOpts,
    /// Motor synchronisation (which frame is donut k)
    #[command(flatten)]
    motor_sync: MotorArgs,
    /// The rig
    #[command(flatten)]
    rig_args: RigArgs,
}

/// Which return `oramg mesh` meshes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ReturnChoice {
    /// The first return (the only one of single-return profiles).
    First,
    /// The second return (dual-return profiles).
    Second,
    /// Per pixel, the return of the higher reflectivity (the first on a
    /// tie; a return with no range never wins).
    Strongest,
    /// The first return meshed, the second kept beside it in the PLY.
    Both,
}

/// A frame's ranges and reflectivities for `choice` (the first return's for
/// `First` and `Both`); `None` where the frame has no second return.
fn chosen_return(f: &RangeFrame, choice: ReturnChoice) -> Option<(Vec<u32>, Vec<u16>)> {
    match choice {
        ReturnChoice::First | ReturnChoice::Both => {
            Some((f.ranges.clone(), f.reflectivity.clone()))
        }
        ReturnChoice::Second => {
            let s = f.second.as_ref()?;
            Some((s.ranges.clone(), s.reflectivity.clone()))
        }
        ReturnChoice::Strongest => {
            let s = f.second.as_ref()?;
            let mut ranges = f.ranges.clone();
            let mut reflectivity = f.reflectivity.clone();
            for k in 0..ranges.len() {
                let second_wins =
                    s.ranges[k] != 0 && (ranges[k] == 0 || s.reflectivity[k] > reflectivity[k]);
                if second_wins {
                    ranges[k] = s.ranges[k];
                    reflectivity[k] = s.reflectivity[k];
                }
            }
            Some((ranges, reflectivity))
        }
    }
}

#[derive(Serialize)]
struct MeshTimings {
    read: f64,
    assemble: f64,
    plan: f64,
    points: f64,
    triangles: f64,
    stats: f64,
    write: f64,
}

#[derive(Serialize)]
struct MeshReport<'a> {
    sensor: &'a str,
    beams: u32,
    columns: u32,
    donuts: u32,
    pcap_records: u64,
    pcap_datagrams: u64,
    pcap_reassembled: u64,
    pcap_fragments_dropped: u64,
    pcap_fragments_overlapping: u64,
    pcap_ipv6: u64,
    pcap_damage: Option<oramg::io::pcap::Damage>,
    pcap_damage_offset: Option<u64>,
    pcap_bytes_lost: u64,
    pcap_records_length_mismatch: u64,
    pcap_records_snapped: u64,
    datagrams_other_port: u64,
    datagrams_wrong_size: u64,
    datagrams_other_sensor: u64,
    packets_init_id_mismatch: u64,
    packets_without_ids: u64,
    packets_thermal_shutdown: u64,
    packets_shot_limiting: u64,
    /// Packets of the right size offered to the assembler.
    packets: u32,
    /// Of those, the ones taken (`packets − packets_rejected`).
    packets_taken: u32,
    packets_rejected: u32,
    columns_placed: u32,
    columns_bad_status: u32,
    columns_bad_measurement_id: u32,
    columns_duplicate: u32,
    columns_out_of_order: u32,
    columns_encoder_mismatch: u32,
    columns_status_tolerated: u32,
    columns_encoder_zero: u32,
    frame_id_jumps: u32,
    packets_bad_crc: u32,
    columns_outside_window: u32,
    frames: u32,
    frames_complete: u32,
    #[serde(flatten)]
    counts: CountsReport,
    #[serde(flatten)]
    stats: StatsReport,
    output: &'a str,
    timings_ms: MeshTimings,
    #[serde(skip_serializing_if = "Option::is_none")]
    watertight: Option<super::closing::WatertightReport>,
    #[serde(skip_serializing_if = "Option::is_none")]
    motor: Option<oramg::motor::MotorStats>,
}

/// Runs `oramg mesh`.
pub fn run(o: &MeshArgs, out: &mut Stdout) -> anyhow::Result<()> {
    let started = Instant::now();
    let format = output_format(
        &o.output,
        o.color,
        &[
            ("--ascii", o.ascii),
            ("--vertex-ids", o.vertex_ids),
            ("--return both", o.return_choice == ReturnChoice::Both),
        ],
    )?;
    let spec = o.rig_args.spec()?;
    let metadata = o
        .metadata
        .as_deref()
        .or_else(|| spec.file().and_then(|f| f.metadata.as_deref()))
        .context("no metadata: give --metadata or a rig file that names one")?;
    let text = oramg::io::read_text(metadata)
        .with_context(|| format!("cannot read metadata {}", metadata.display()))?;
    let info = SensorInfo::from_json(&text)
        .with_context(|| format!("reading metadata {}", metadata.display()))?;
    if o.return_choice != ReturnChoice::First && !info.profile.is_dual() {
        bail!(
            "--return {:?} needs a dual-return profile; {} is {}",
            o.return_choice,
            metadata.display(),
            info.profile
        );
    }
    let RecordingDonuts {
        frames: complete,
        angles: motor,
        scan,
        motor: motor_stats,
        pcap: pcap_stats,
        read_ms,
        assemble_ms,
    } = donuts_of_recording(
        RecordingInput {
            pcap: &o.pcap,
            info: &info,
            metadata_text: &text,
            motor: &o.motor_sync,
            spec: &spec,
            strict: o.strict,
        },
        started,
    )?;
    let rig = spec.rig(&info, &motor)?;
    let ppd = info.columns as usize * info.beams() as usize;
    let mut ranges = Vec::with_capacity(ppd * motor.len());
    let mut reflectivity = Vec::with_capacity(ppd * motor.len());
    let mut second_ranges = Vec::new();
    for f in complete.iter().take(motor.len()) {
        let (r, fl) = chosen_return(f, o.return_choice)
            .context("a frame of the dual-return profile has no second return")?;
        ranges.extend_from_slice(&r);
        reflectivity.extend_from_slice(&fl);
        if o.return_choice == ReturnChoice::Both {
            let s = f
                .second
                .as_ref()
                .context("a frame of the dual-return profile has no second return")?;
            second_ranges.extend_from_slice(&s.ranges);
        }
    }
    let meshing = Progress::spinner(&format!("meshing {} donut(s)", motor.len()));
    let run = run_rig_on(&rig, &ranges, args::engine(o.backend, o.gpu_memory))
        .context("meshing the frames")?;
    // `both`: the second return's points, placed by the same rig.
    let second_run = if o.return_choice == ReturnChoice::Both {
        Some(
            run_rig_on(&rig, &second_ranges, args::engine(o.backend, o.gpu_memory))
                .context("placing the second return")?,
        )
    } else {
        None
    };
    drop(meshing);
    let shape = run.plan.header().shape();
    let vertices = run.executor.vertices();
    let mut vertex_reflectivity = vec![0u16; vertices.len()];
    let mut ids = vec![(0u8, 0u16, 0u8); vertices.len()];
    let mut vertex_second_range = vec![0u32; vertices.len()];
    for (p, &v) in run.executor.vertex_of_point().iter().enumerate() {
        if v != oramg_core::plan::NO_VERTEX {
            vertex_reflectivity[v as usize] = reflectivity[p];
            if let Some(&r) = second_ranges.get(p) {
                vertex_second_range[v as usize] = r;
            }
            let p = p as u32;
            ids[v as usize] = (
                shape.donut_of(p) as u8,
                shape.column_of(p) as u16,
                shape.beam_of(p) as u8,
            );
        }
    }
    let ply_format = if o.ascii {
        PlyFormat::Ascii
    } else {
        PlyFormat::BinaryLittleEndian
    };
    let triangles = run.executor.triangles_out();
    let first_seam = run.counts.triangles_coarse as usize;
    let colors = match o.color {
        Some(c) => {
            let donut: Vec<u8> = ids.iter().map(|&(d, _, _)| d).collect();
            let sources = ColorSources {
                donut: Some(&donut),
                reflectivity: Some(&vertex_reflectivity),
            };
            Some(vertex_colors(
                c,
                vertices.len(),
                triangles,
                first_seam,
                sources,
                "the recording",
            )?)
        }
        None => None,
    };
    let mut watertight = None;
    if o.watertight {
        if o.return_choice == ReturnChoice::Both {
            bail!("--watertight writes one surface; it does not take --return both");
        }
        let (closed, close_ms) =
            super::closing::close_timed(vertices, run.executor.triangles_out(), &o.close)?;
        let first_seam = run.counts.triangles_coarse as usize;
        super::closing::write_closed(
            &o.output,
            ply_format,
            &closed,
            &|k| k >= first_seam,
            &|_| 0,
            super::closing::ClosedExtras {
                reflectivity: Some(&vertex_reflectivity),
                ids: o.vertex_ids.then_some(&ids[..]),
                colors: colors.as_deref(),
            },
        )?;
        watertight = Some(super::closing::WatertightReport::of(&closed, close_ms));
    }
    let t = Instant::now();
    if watertight.is_some() {
        // Written above, with its synthetic flags.
    } else if format == MeshFormat::Ply {
        let file = File::create(&o.output)
            .with_context(|| format!("cannot create {}", o.output.display()))?;
        let second = second_run.as_ref().map(|s| SecondReturnPly {
            range_mm: &vertex_second_range,
            points: s.executor.vertices(),
        });
        write_ply_with_second_return(
            BufWriter::new(file),
            ply_format,
            vertices,
            triangles,
            first_seam,
            &VertexExtras {
                reflectivity: Some(&vertex_reflectivity),
                ids: o.vertex_ids.then_some(&ids[..]),
                colors: colors.as_deref(),
            },
            second.as_ref(),
        )
        .with_context(|| format!("writing {}", o.output.display()))?;
    } else {
        let mesh = ExportMesh::scanned(vertices, triangles, first_seam, colors.as_deref());
        write_other(&o.output, format, &mesh)?;
    }
    let write_ms = ms_since(t);

    let a = scan.assembler;
    let damage_line = pcap_stats.is_damaged().then(|| damage_text(&pcap_stats));
    if o.json {
        // The JSON report carries the damage as fields; a person (or a log)
        // reading stderr is told too.
        if let Some(lost) = &damage_line {
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "oramg: recording damaged: {lost}");
        }
        let output = o.output.display().to_string();
        return out.json(&MeshReport {
            sensor: info.prod_line.as_deref().unwrap_or("unknown"),
            beams: rig.beams(),
            columns: rig.columns(),
            donuts: rig.donuts(),
            pcap_records: pcap_stats.records,
            pcap_datagrams: pcap_stats.datagrams,
            pcap_reassembled: pcap_stats.reassembled,
            pcap_fragments_dropped: pcap_stats.fragments_dropped,
            pcap_fragments_overlapping: pcap_stats.fragments_overlapping,
            pcap_ipv6: pcap_stats.ipv6,
            pcap_damage: pcap_stats.damage,
            pcap_damage_offset: pcap_stats.damage_offset,
            pcap_bytes_lost: pcap_stats.bytes_lost,
            pcap_records_length_mismatch: pcap_stats.records_length_mismatch,
            pcap_records_snapped: pcap_stats.truncated,
            datagrams_other_port: scan.datagrams_other_port,
            datagrams_wrong_size: scan.datagrams_wrong_size,
            datagrams_other_sensor: scan.datagrams_other_sensor,
            packets_init_id_mismatch: scan.packets_init_id_mismatch,
            packets_without_ids: scan.packets_without_ids,
            packets_thermal_shutdown: scan.packets_thermal_shutdown,
            packets_shot_limiting: scan.packets_shot_limiting,
            packets: a.packets,
            packets_taken: a.packets - a.packets_rejected,
            packets_rejected: a.packets_rejected,
            columns_placed: a.columns_placed,
            columns_bad_status: a.columns_bad_status,
            columns_bad_measurement_id: a.columns_bad_measurement_id,
            columns_duplicate: a.columns_duplicate,
            columns_out_of_order: a.columns_out_of_order,
            columns_encoder_mismatch: a.columns_encoder_mismatch,
            columns_status_tolerated: a.columns_status_tolerated,
            columns_encoder_zero: a.columns_encoder_zero,
            frame_id_jumps: a.frame_id_jumps,
            packets_bad_crc: a.packets_bad_crc,
            columns_outside_window: a.columns_outside_window,
            frames: scan.frames,
            frames_complete: scan.frames_complete,
            counts: CountsReport::of(&run),
            stats: StatsReport::from(&run.stats),
            output: &output,
            timings_ms: MeshTimings {
                read: read_ms,
                assemble: assemble_ms,
                plan: run.times.plan_ms,
                points: run.times.points_ms,
                triangles: run.times.triangles_ms,
                stats: run.times.stats_ms,
                write: write_ms,
            },
            watertight,
            motor: motor_stats,
        });
    }
    writeln!(
        out,
        "{}: {} beams × {} columns, {} of {} frame(s) complete, {} donut(s)",
        info.prod_line.as_deref().unwrap_or("sensor"),
        rig.beams(),
        rig.columns(),
        scan.frames_complete,
        scan.frames,
        rig.donuts()
    )?;
    // Taken and rejected apart (a packet refused for its CRC is offered,
    // not taken), each rejection with its reason.
    let rejected = if a.packets_rejected == 0 {
        "0 rejected".to_string()
    } else {
        format!(
            "{} rejected ({} for their CRC-64, {} for their length)",
            a.packets_rejected,
            a.packets_bad_crc,
            a.packets_rejected - a.packets_bad_crc
        )
    };
    writeln!(
        out,
        "packets: {} taken, {rejected}; columns: {} placed, {} bad status, {} bad id, {} duplicate",
        a.packets - a.packets_rejected,
        a.columns_placed,
        a.columns_bad_status,
        a.columns_bad_measurement_id,
        a.columns_duplicate
    )?;
    if a.columns_status_tolerated + a.columns_encoder_zero > 0 {
        writeln!(
            out,
            "tolerated: {} column(s) with status 0 in packets whose first column alone is valid (as the Ouster SDK writes them), {} with encoder count 0",
            a.columns_status_tolerated, a.columns_encoder_zero
        )?;
    }
    if let Some(lost) = &damage_line {
        writeln!(out, "recording damaged: {lost}")?;
    }
    // Frames refused beside the complete ones are said with their cause,
    // not only counted.
    if scan.frames_off_mode > 0 {
        writeln!(
            out,
            "frames refused: {}",
            oramg::scan::off_mode_text(&scan, &info)
        )?;
    }
    if a.packets_bad_crc > 0 {
        writeln!(
            out,
            "packets refused: {}",
            oramg::scan::crc_text(a.packets_bad_crc, &info)
        )?;
    }
    if scan.datagrams_wrong_size + scan.datagrams_other_sensor > 0 {
        writeln!(
            out,
            "not taken on port {}: {} of another length, {} of another sensor",
            info.udp_port_lidar, scan.datagrams_wrong_size, scan.datagrams_other_sensor
        )?;
    }
    if let Some(m) = &motor_stats {
        writeln!(
            out,
            "motor: {} donut(s) of {} frame(s); {} not still, {} incomplete skipped, {} missed; {} IMU packets ({} lost), angle mismatches {} (largest {:.3}°)",
            m.donuts,
            m.frames,
            m.frames_not_still,
            m.frames_incomplete_skipped,
            m.donuts_missed,
            m.imu_packets,
            m.imu_packets_lost,
            m.angle_mismatches,
            m.max_angle_error_deg
        )?;
    }
    out.text(&counts_lines(&run.counts))?;
    out.text(&run.stats.summary())?;
    if let Some(w) = &watertight {
        out.text(&w.line())?;
    }
    writeln!(out, "wrote {}", o.output.display())?;
    Ok(())
}
