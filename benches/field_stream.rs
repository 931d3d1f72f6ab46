//! Live-input benchmark (not a timed test): simulated field scans of an
//! OS1-16 1024×10 and an OS1-64 2048×10 rig replayed over loopback by
//! `oramg replay` into `oramg live` (CPU backend, `--motor imu`) at 1×, 4×
//! and faster, one `oramg live` per run. Reports per rate the lost packets
//! (frame_id / measurement_id gaps), queue overflows, and the latency from
//! the last packet of the last donut to the mesh in memory and on disk
//! (median and p99 over the runs), and the fastest rate without loss.
//!
//! `cargo bench --bench field_stream`; `ORAMG_BENCH_RUNS` (default 5) runs
//! per rate, `ORAMG_BENCH_RATES` (default `1,4,8,16,32,max`).

use std::io::{BufRead, BufReader, Read};
use std::net::UdpSocket;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const OR: &str = env!("CARGO_BIN_EXE_oramg");
const MOTOR: [&str; 6] = [
    "--speed-deg-s",
    "120",
    "--settle-s",
    "0.3",
    "--dwell-s",
    "0.25",
];

fn run(args: &[&str]) -> String {
    let out = Command::new(OR).args(args).output().expect("oramg runs");
    assert!(
        out.status.success(),
        "oramg {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// One replay into a fresh `oramg live`: lost packets + overflows (from
/// its closing summary), and (mesh ms, disk ms) when the scan completed.
fn one(pcap: &str, meta: &str, out_dir: &str, rate: &str) -> (u64, Option<(f64, f64)>) {
    let mut child = Command::new(OR)
        .args([
            "live",
            "--metadata",
            meta,
            "--listen",
            "127.0.0.1",
            "-o",
            out_dir,
            "--motor",
            "imu",
            "--min-range-mm",
            "300",
            "--scans",
            "1",
            "--idle-s",
            "3",
        ])
        .args(MOTOR)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("oramg live starts");
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert!(line.contains("listening"), "{line}");
    let replay: Vec<&str> = match rate {
        "max" => vec!["replay", "--pcap", pcap, "--to", "127.0.0.1", "--max-speed"],
        r => vec!["replay", "--pcap", pcap, "--to", "127.0.0.1", "--rate", r],
    };
    run(&replay);
    let deadline = Instant::now() + Duration::from_secs(120);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            return (0, None);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut stdout = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut stdout)
        .unwrap();
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    // "… N + M dropped at the full queue, L lidar packets lost …"
    let summary = rest.lines().last().unwrap_or("");
    let number_before = |tag: &str| -> u64 {
        summary
            .split(tag)
            .next()
            .and_then(|head| head.split_whitespace().last())
            .and_then(|n| n.parse().ok())
            .unwrap_or(0)
    };
    let overflow_lidar = summary
        .split(" + ")
        .next()
        .and_then(|h| h.split_whitespace().last())
        .and_then(|n| n.parse::<u64>().ok())
        .unwrap_or(0);
    let lost = number_before(" dropped at the full queue")
        + overflow_lidar
        + number_before(" lidar packets lost");
    let latency = stdout
        .lines()
        .next()
        .and_then(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .and_then(|v| {
            Some((
                v["latency_ms"]["mesh"].as_f64()?,
                v["latency_ms"]["disk"].as_f64()?,
            ))
        });
    (lost, latency)
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` runs nothing.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let runs: usize = std::env::var("ORAMG_BENCH_RUNS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(5);
    let rates = std::env::var("ORAMG_BENCH_RATES").unwrap_or_else(|_| "1,4,8,16,32,max".into());
    let dir = std::env::temp_dir().join(format!("oramg-bench-field-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    println!("| rig | rate | runs | scans complete | lost + overflow | mesh latency median / p99 ms | disk latency median / p99 ms |");
    println!("|---|---|---|---|---|---|---|");
    for (name, beams, columns) in [
        ("OS1-16 1024×10", "16", "1024"),
        ("OS1-64 2048×10", "64", "2048"),
    ] {
        let ports = [
            UdpSocket::bind("127.0.0.1:0").unwrap(),
            UdpSocket::bind("127.0.0.1:0").unwrap(),
        ]
        .map(|s| s.local_addr().unwrap().port().to_string());
        let pcap = dir
            .join(format!("{beams}x{columns}.pcap"))
            .display()
            .to_string();
        let meta = dir
            .join(format!("{beams}x{columns}.json"))
            .display()
            .to_string();
        let mut args = vec![
            "simulate",
            "--beams",
            beams,
            "--columns",
            columns,
            "--pcap",
            &pcap,
            "--metadata",
            &meta,
            "--lidar-port",
            &ports[0],
            "--imu-port",
            &ports[1],
        ];
        args.extend(MOTOR);
        let t = Instant::now();
        let said = run(&args);
        eprintln!(
            "{name}: {} ({:.1} s)",
            said.lines().next().unwrap_or(""),
            t.elapsed().as_secs_f64()
        );
        let mut fastest = None;
        for rate in rates.split(',') {
            let (mut mesh, mut disk, mut lost, mut complete) = (Vec::new(), Vec::new(), 0, 0);
            for k in 0..runs {
                let out_dir = dir
                    .join(format!("live-{beams}-{rate}-{k}"))
                    .display()
                    .to_string();
                let (l, latency) = one(&pcap, &meta, &out_dir, rate);
                lost += l;
                if let Some((m, d)) = latency {
                    complete += 1;
                    mesh.push(m);
                    disk.push(d);
                }
                let _ = std::fs::remove_dir_all(&out_dir);
            }
            let fmt = |v: &mut Vec<f64>| {
                if v.is_empty() {
                    "–".to_string()
                } else {
                    format!("{:.1} / {:.1}", quantile(v, 0.5), quantile(v, 0.99))
                }
            };
            println!(
                "| {name} | {rate}× | {runs} | {complete} | {lost} | {} | {} |",
                fmt(&mut mesh),
                fmt(&mut disk)
            );
            if lost == 0 && complete == runs {
                fastest = Some(rate.to_string());
            }
        }
        println!(
            "{name}: fastest loss-free rate {}",
            fastest.map_or("none".into(), |r| format!("{r}×"))
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
