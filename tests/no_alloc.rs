//! Steady-state frame execution allocates nothing: a counting global
//! allocator watches this thread while frames run.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use oramg_core::rig::Rig;
use oramg_core::sphere::synthetic_sphere_ranges;
use oramg_cpu_ref::{Executor, OwnedPlan};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: defers every call to the system allocator unchanged; the counter
// is a const-initialised thread-local, so counting itself never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as our caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as our caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as our caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn executing_frames_allocates_nothing() {
    let rig = Rig::thesis_default(16, 1024)
        .and_then(Rig::into_valid)
        .unwrap();
    let plan = OwnedPlan::build(&rig).unwrap();
    let mut ranges = vec![0; plan.header().shape().points() as usize];
    synthetic_sphere_ranges(&rig, 1000.0, &mut ranges).unwrap();
    let mut ex = Executor::new(plan.header());
    let view = plan.view();
    // Prove the counter works before trusting a zero.
    let before = allocations();
    let v: Vec<u8> = Vec::with_capacity(16);
    drop(v);
    assert_eq!(
        allocations(),
        before + 1,
        "the counting allocator must see allocations"
    );

    let before = allocations();
    let mut total = 0;
    for frame in 0..5 {
        ranges[frame * 100] = 0; // frames differ
        total += ex.execute(&view, &ranges).unwrap().triangles();
    }
    assert_eq!(allocations(), before, "frame execution allocated");
    assert!(total > 0);
}

/// Ten scans of a simulated field recording (OS1-16 512×10, six donuts
/// each, the motor returning to 0° between scans) through the IMU donut
/// stream as `live` and `mesh --motor imu` run it, every donut given back
/// once used: after the first scan no datagram allocates (frame images
/// are swapped and recycled, the IMU median is sorted on the stack, the
/// donut list is reused).
#[test]
fn the_donut_stream_allocates_nothing_per_datagram_after_the_first_scan() {
    use oramg::io::metadata::SensorInfo;
    use oramg::motor::{
        imu_port_of_metadata, motor_axis_in_sensor_frame, DonutStream, ImuSync, MotorMethod,
        MotorSchedule,
    };
    use oramg::sim::field::{simulate, FieldConfig};
    use oramg::sim::gallery::GalleryConfig;
    use oramg_core::rig::{Mounting, THESIS_MOTOR_STEP_DEG};

    const SCANS: usize = 10;
    let angles: Vec<f64> = (0..6)
        .map(|k| f64::from(k) * THESIS_MOTOR_STEP_DEG)
        .collect();
    let mut rig = Rig::thesis(16, 512, 6, THESIS_MOTOR_STEP_DEG).unwrap();
    rig.min_range_mm = 300;
    rig.motor_deg.clear();
    for _ in 0..SCANS {
        for &a in &angles {
            rig.motor_deg.push(a).unwrap();
        }
    }
    let gallery = GalleryConfig {
        seed: 5,
        ..GalleryConfig::default()
    };
    let mut cfg = FieldConfig::new(gallery, rig);
    (cfg.speed_deg_s, cfg.settle_s, cfg.dwell_s) = (120.0, 0.3, 0.25);
    let field = simulate(&cfg).unwrap();
    let info = SensorInfo::from_json(&field.metadata_json).unwrap();
    let schedule = MotorSchedule::new(angles, 120.0, 0.3, 0.25, 0.1).unwrap();
    let imu = ImuSync::with_axis(motor_axis_in_sensor_frame(&Mounting::THESIS));
    let imu_port = imu_port_of_metadata(&field.metadata_json);
    let mut stream = DonutStream::new(&info, imu_port, MotorMethod::Imu(imu), schedule).unwrap();
    let mut out = Vec::with_capacity(8);
    let (mut allocated, mut datagrams) = ([0usize; SCANS], [0usize; SCANS]);
    let mut donuts = [0usize; SCANS];
    let mut taken = 0usize;
    for d in &field.datagrams {
        // Counted against the scan in progress.
        let scan = (taken / 6).min(SCANS - 1);
        let before = allocations();
        stream.push_into(d, &mut out);
        for donut in out.drain(..) {
            assert!(donut.frame.frame.is_complete());
            donuts[donut.scan as usize] += 1;
            taken += 1;
            stream.recycle(donut);
        }
        allocated[scan] += allocations() - before;
        datagrams[scan] += 1;
    }
    let (rest, _, stats) = stream.finish();
    assert!(rest.is_empty(), "{} donut(s) left", rest.len());
    assert_eq!(donuts, [6; SCANS], "{:?}", stats.warnings);
    assert!(datagrams.iter().all(|&n| n > 1000), "{datagrams:?}");
    assert!(allocated[0] > 0, "the first scan makes the buffers");
    assert_eq!(
        allocated[1..],
        [0; SCANS - 1],
        "allocations per scan (datagrams per scan {datagrams:?})"
    );
}

/// A scan assembled in place (the zero-copy path: each packet written into
/// its donut's slice, the slices meshed as they are) allocates nothing per
/// packet or per scan once made, and holds exactly the donuts the IMU
/// donut stream picks from the same recording.
#[test]
fn a_scan_assembled_in_place_and_meshed_allocates_nothing() {
    use oramg::io::metadata::SensorInfo;
    use oramg::motor::{
        imu_port_of_metadata, motor_axis_in_sensor_frame, DonutStream, ImuSync, MotorMethod,
        MotorSchedule,
    };
    use oramg::pipeline::{Backend, Mesher};
    use oramg::scan::ScanFrame;
    use oramg::sim::field::{simulate, FieldConfig};
    use oramg::sim::gallery::GalleryConfig;
    use oramg_core::packet::LidarPacket;
    use oramg_core::rig::{Mounting, THESIS_MOTOR_STEP_DEG};

    let angles: Vec<f64> = (0..6)
        .map(|k| f64::from(k) * THESIS_MOTOR_STEP_DEG)
        .collect();
    let mut rig = Rig::thesis(16, 512, 6, THESIS_MOTOR_STEP_DEG).unwrap();
    rig.min_range_mm = 300;
    let mut cfg = FieldConfig::new(GalleryConfig::default(), rig);
    (cfg.speed_deg_s, cfg.settle_s, cfg.dwell_s) = (120.0, 0.3, 0.25);
    let field = simulate(&cfg).unwrap();
    let info = SensorInfo::from_json(&field.metadata_json).unwrap();
    let format = info.packet_format().unwrap();
    // The reference: the donuts the gyro picks, joined.
    let schedule = MotorSchedule::new(angles.clone(), 120.0, 0.3, 0.25, 0.1).unwrap();
    let imu = ImuSync::with_axis(motor_axis_in_sensor_frame(&Mounting::THESIS));
    let imu_port = imu_port_of_metadata(&field.metadata_json);
    let mut stream = DonutStream::new(&info, imu_port, MotorMethod::Imu(imu), schedule).unwrap();
    let mut donuts = Vec::new();
    for d in &field.datagrams {
        donuts.extend(stream.push(d));
    }
    donuts.extend(stream.finish().0);
    assert_eq!(donuts.len(), 6);
    let joined: Vec<u32> = donuts
        .iter()
        .flat_map(|d| d.frame.frame.ranges.iter().copied())
        .collect();
    let donut_of_frame = |id: u16| donuts.iter().position(|d| d.frame.frame.frame_id == id);
    // The controller's view: which frame is which donut, known up front.
    let lidar: Vec<(u32, &[u8])> = field
        .datagrams
        .iter()
        .filter(|d| d.dst_port == info.udp_port_lidar)
        .filter_map(|d| {
            let p = LidarPacket::new_checked(&d.payload, &format).ok()?;
            Some((
                donut_of_frame(p.column(0).frame_id())? as u32,
                &d.payload[..],
            ))
        })
        .collect();
    assert_eq!(lidar.len(), 6 * 512 / 16);
    let mut scan = ScanFrame::new(&info, 6).unwrap();
    let plan =
        oramg_cpu_ref::OwnedPlan::build(&info.rig(&angles).unwrap().into_valid().unwrap()).unwrap();
    let mut mesher = Mesher::new(plan, Backend::Cpu).unwrap();
    let mut triangles = Vec::new();
    for round in 0..2 {
        let before = allocations();
        for &(donut, packet) in &lidar {
            scan.push(donut, packet).unwrap();
        }
        let complete = scan.is_complete();
        let n = mesher.mesh(scan.ranges()).unwrap().triangles.len();
        assert_eq!(allocations(), before, "round {round}: the scan allocated");
        assert!(complete, "round {round}");
        assert_eq!(scan.ranges(), &joined[..], "round {round}");
        assert_eq!(scan.totals().columns_placed, 6 * 512);
        triangles.push(n);
        scan.reset();
    }
    assert!(
        triangles[0] > 10_000 && triangles[0] == triangles[1],
        "{triangles:?}"
    );
}
