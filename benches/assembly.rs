//! Assembly per datagram (issue 21): every datagram of a simulated field
//! scan (lidar and IMU, in arrival order: the frames while the motor
//! turns and settles as well as the six donuts) through
//!
//! - `frames`: [`FrameAssembler`], every sensor frame assembled;
//! - `donuts_imu`: [`DonutStream`] with `--motor imu`, the donuts chosen by
//!   the gyro (what `oramg mesh --motor imu` and `oramg live` run);
//!
//! on an OS1-16 1024×10 and an OS1-64 2048×10 rig. Criterion's throughput
//! is datagrams per second; `cargo bench --bench assembly` also prints
//! each median as µs per datagram.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use oramg::io::metadata::SensorInfo;
use oramg::motor::{
    imu_port_of_metadata, motor_axis_in_sensor_frame, DonutStream, ImuSync, MotorMethod,
    MotorSchedule, DEFAULT_DWELL_S, DEFAULT_SETTLE_S, DEFAULT_SPEED_DEG_S,
};
use oramg::scan::FrameAssembler;
use oramg::sim::field::{simulate, FieldConfig, FieldScan};
use oramg::sim::gallery::GalleryConfig;
use oramg_core::rig::{Rig, THESIS_MOTOR_STEP_DEG};

fn scan(beams: u32, columns: u32) -> FieldScan {
    let mut rig = Rig::thesis(beams, columns, 6, 0.0).expect("a thesis rig");
    rig.motor_deg.clear();
    for k in 0..6 {
        let _ = rig.motor_deg.push(f64::from(k) * THESIS_MOTOR_STEP_DEG);
    }
    let cfg = FieldConfig::new(
        GalleryConfig {
            seed: 3,
            ..GalleryConfig::default()
        },
        rig,
    );
    simulate(&cfg).expect("the simulated scan")
}

fn assembly(c: &mut Criterion) {
    let mut g = c.benchmark_group("assembly");
    g.sample_size(20);
    for (beams, columns) in [(16u32, 1024u32), (64, 2048)] {
        let field = scan(beams, columns);
        let info = SensorInfo::from_json(&field.metadata_json).expect("the metadata");
        let imu_port = imu_port_of_metadata(&field.metadata_json);
        let n = field.datagrams.len() as u64;
        let rig = info.rig(&[0.0]).expect("the metadata's rig");
        let imu = ImuSync::with_axis(motor_axis_in_sensor_frame(&rig.mounting));
        let angles: Vec<f64> = (0..6)
            .map(|k| f64::from(k) * THESIS_MOTOR_STEP_DEG)
            .collect();
        g.throughput(Throughput::Elements(n));
        let name = format!("os1_{beams}_{columns}");
        g.bench_function(format!("{name}/frames"), |b| {
            b.iter(|| {
                let mut a = FrameAssembler::new(&info).expect("an assembler");
                let mut complete = 0;
                for d in &field.datagrams {
                    if let Some(f) = a.push(d) {
                        complete += u32::from(f.is_complete());
                    }
                }
                assert!(complete >= 6, "{complete}");
                complete
            })
        });
        g.bench_function(format!("{name}/donuts_imu"), |b| {
            b.iter(|| {
                let schedule = MotorSchedule::new(
                    angles.clone(),
                    DEFAULT_SPEED_DEG_S,
                    DEFAULT_SETTLE_S,
                    DEFAULT_DWELL_S,
                    1.0 / f64::from(info.frequency_hz),
                )
                .expect("the default schedule");
                let mut s = DonutStream::new(&info, imu_port, MotorMethod::Imu(imu), schedule)
                    .expect("a donut stream");
                let mut donuts = 0;
                for d in &field.datagrams {
                    donuts += s.push(d).len();
                }
                let (rest, _, _) = s.finish();
                donuts += rest.len();
                assert_eq!(donuts, 6);
                donuts
            })
        });
    }
    g.finish();
}

// The macros expand to undocumented public items.
mod group {
    #![allow(missing_docs)]
    use super::*;
    criterion_group!(benches, assembly);
}
criterion_main!(group::benches);
