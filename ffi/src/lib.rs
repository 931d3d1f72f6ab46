//! # oramg-ffi
//!
//! The C boundary of oramg, built as `liboramg.a` and `liboramg.so`; the
//! contract is `include/oramg.h`. The Rust declarations of its types and
//! constants are generated from the header by bindgen (`src/bindings.rs`,
//! committed; CI regenerates and diffs it), and every exported function is
//! checked against the generated declaration at compile time.
//!
//! Every export that returns a status goes through [`boundary`]: panics are
//! caught and reported as `ORAMG_E_PANIC`, errors become numbered status
//! codes. The few that return a plain value (`oramg_version`,
//! `oramg_status_str`, `oramg_needed_size`, `oramg_gpu_built`,
//! `oramg_gpu_last_error`) do nothing that can panic. Objects live in
//! caller memory; the library allocates nothing, except the GPU executor
//! (`oramg_gpu_create`, module `gpu`), once, when it is created.

#![allow(clippy::missing_safety_doc)]

// Generated; kept exactly as bindgen writes it so CI can diff it.
#[rustfmt::skip]
mod bindings;
mod gpu;

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};

use bindings::*;
pub use bindings::{oramg_counts, oramg_rig, oramg_status};

use oramg_core::cdt::CdtTriangle;
use oramg_core::error::{ExecuteError, PlanError, RigError, SeamError};
use oramg_core::fine::{build_seams, SeamSizes, SeamStorage};
use oramg_core::packet::{
    AssemblerBuffers, AssemblerState, ChannelMap, DonutAssembler, PacketFormat, Profile, Push,
    COLUMNS_PER_PACKET,
};
use oramg_core::plan::{build_plan, PlanHeader, PlanRef, PlanSizes, PlanStorage};
use oramg_core::rig::{Rig, ValidRig, MAX_BEAMS, MAX_DONUTS};
use oramg_cpu_ref::{execute_into, FrameBuffers};

const ALIGN: usize = ORAMG_ALIGN as usize;
const PLAN_MAGIC: u64 = 0x6F72_616D_6770_6C6E; // "oramgpln"
const FRAME_MAGIC: u64 = 0x6F72_616D_6766_726D; // "oramgfrm"

thread_local! {
    static NEEDED: Cell<usize> = const { Cell::new(0) };
}

/// Why a call failed.
enum Fail {
    Status(oramg_status),
    TooSmall(usize),
}

type Outcome = Result<(), Fail>;

fn status(s: oramg_status) -> Fail {
    Fail::Status(s)
}

impl From<RigError> for Fail {
    fn from(_: RigError) -> Self {
        status(ORAMG_E_INVALID_RIG)
    }
}

impl From<PlanError> for Fail {
    fn from(e: PlanError) -> Self {
        match e {
            PlanError::Seam(SeamError::ScratchTooSmall) => status(ORAMG_E_BUFFER_TOO_SMALL),
            PlanError::Seam(_) => status(ORAMG_E_FINE_MESH),
            PlanError::BufferLength { needed, .. } => Fail::TooSmall(needed),
            _ => status(ORAMG_E_STATE),
        }
    }
}

impl From<ExecuteError> for Fail {
    fn from(e: ExecuteError) -> Self {
        match e {
            ExecuteError::RangeTooLarge { .. } => status(ORAMG_E_BAD_RANGE),
            ExecuteError::BufferLength { needed, .. } => Fail::TooSmall(needed),
            _ => status(ORAMG_E_BAD_ARGUMENT),
        }
    }
}

/// The one boundary every export goes through: runs `f`, turns its outcome
/// into a status code, and stops any panic here.
fn boundary(f: impl FnOnce() -> Outcome) -> oramg_status {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => ORAMG_OK,
        Ok(Err(Fail::Status(s))) => s,
        Ok(Err(Fail::TooSmall(n))) => {
            NEEDED.with(|c| c.set(n));
            ORAMG_E_BUFFER_TOO_SMALL
        }
        Err(_) => ORAMG_E_PANIC,
    }
}

fn non_null<T>(p: *const T) -> Result<*const T, Fail> {
    if p.is_null() {
        Err(status(ORAMG_E_NULL))
    } else {
        Ok(p)
    }
}

fn aligned(p: *const u8) -> Outcome {
    if (p as usize) % ALIGN == 0 {
        Ok(())
    } else {
        Err(status(ORAMG_E_MISALIGNED))
    }
}

const fn round_up(n: usize) -> usize {
    n.div_ceil(ALIGN) * ALIGN
}

/// Reads a C rig description.
///
/// # Safety
/// `r` must point to a valid `oramg_rig` whose non-null tables hold at least
/// `beams` (or `donuts`) values.
unsafe fn rig_from_c(r: *const oramg_rig) -> Result<(ValidRig, PacketFormat), Fail> {
    // SAFETY: the caller guarantees `r` points to a valid oramg_rig.
    let r = unsafe { &*non_null(r)? };
    if r.beams as usize > MAX_BEAMS
        || r.beams == 0
        || r.donuts as usize > MAX_DONUTS
        || r.donuts == 0
    {
        return Err(status(ORAMG_E_INVALID_RIG));
    }
    let (b, d) = (r.beams as usize, r.donuts as usize);
    non_null(r.elevation_deg)?;
    non_null(r.motor_deg)?;
    // SAFETY: non-null and, per the caller's contract, `beams` long.
    let elevation = unsafe { std::slice::from_raw_parts(r.elevation_deg, b) };
    // SAFETY: as above, `donuts` long.
    let motor = unsafe { std::slice::from_raw_parts(r.motor_deg, d) };
    let zeros = [0.0f64; MAX_BEAMS];
    let azimuth = if r.azimuth_offset_deg.is_null() {
        &zeros[..b]
    } else {
        // SAFETY: non-null and `beams` long per the contract.
        unsafe { std::slice::from_raw_parts(r.azimuth_offset_deg, b) }
    };
    let mut rig = Rig::new(r.beams, r.columns, elevation, azimuth, motor)?;
    if !r.column_shift.is_null() {
        // SAFETY: non-null and `beams` long per the contract.
        let shift = unsafe { std::slice::from_raw_parts(r.column_shift, b) };
        rig.column_shift.clear();
        for &s in shift {
            let _ = rig.column_shift.push(s);
        }
    }
    rig.beam_origin_offset_mm = r.beam_origin_offset_mm;
    rig.min_range_mm = r.min_range_mm;
    rig.max_range_mm = r.max_range_mm;
    rig.max_range_ratio_permille = r.max_range_ratio_permille;
    rig.max_seam_edge_deg = r.max_seam_edge_deg;
    let rig = rig.into_valid()?;
    let pixels = if r.pixels_per_column == 0 {
        b
    } else {
        r.pixels_per_column as usize
    };
    let channels = ChannelMap {
        beams: r.beams,
        offset: r.channel_offset as usize,
        stride: if r.channel_stride == 0 {
            1
        } else {
            r.channel_stride as usize
        },
    };
    let format = PacketFormat::new(Profile::Legacy, pixels, COLUMNS_PER_PACKET, channels)
        .map_err(|_| status(ORAMG_E_INVALID_RIG))?;
    Ok((rig, format))
}

/// The plan object at the start of plan memory, followed by its tables.
#[repr(C, align(16))]
struct PlanObject {
    magic: u64,
    finished: bool,
    rig: ValidRig,
    header: PlanHeader,
    format: PacketFormat,
    points: usize,
    seams: *const [u32; 3],
    seams_len: usize,
}

/// Byte offsets of the plan tables after the object.
struct PlanLayout {
    direction: usize,
    origin: usize,
    keep: usize,
    cells: usize,
    total: usize,
}

impl PlanLayout {
    fn new(points: usize) -> Self {
        let direction = round_up(size_of::<PlanObject>());
        let origin = round_up(direction + 12 * points);
        let keep = round_up(origin + 12 * points);
        let cells = round_up(keep + points);
        PlanLayout {
            direction,
            origin,
            keep,
            cells,
            total: round_up(cells + points),
        }
    }
}

/// The plan object behind a handle, checked.
///
/// # Safety
/// `plan` must be null or a handle from `oramg_plan_begin` whose memory is
/// alive and not used by another thread mutably.
unsafe fn plan_object<'a>(plan: *const oramg_plan) -> Result<&'a PlanObject, Fail> {
    let p = non_null(plan)? as *const PlanObject;
    aligned(p as *const u8)?;
    // SAFETY: per the contract the handle points to a PlanObject we wrote.
    let obj = unsafe { &*p };
    if obj.magic != PLAN_MAGIC {
        return Err(status(ORAMG_E_STATE));
    }
    Ok(obj)
}

/// The finished plan behind a handle, checked (`ORAMG_E_STATE` if it is not
/// finished yet).
///
/// # Safety
/// As [`plan_object`].
unsafe fn finished_plan<'a>(plan: *const oramg_plan) -> Result<&'a PlanObject, Fail> {
    // SAFETY: forwarded contract.
    let obj = unsafe { plan_object(plan)? };
    if !obj.finished {
        return Err(status(ORAMG_E_STATE));
    }
    Ok(obj)
}

/// Directions, origins, keep mask and cell candidates of a plan being
/// built.
type PlanTables<'a> = (
    &'a mut [[f32; 3]],
    &'a mut [[f32; 3]],
    &'a mut [u8],
    &'a mut [u8],
);

/// The tables of the plan block at `base` with `points` points, to build
/// them (a finished plan is read through [`plan_view`] only).
///
/// # Safety
/// `base` must be a plan block laid out by [`PlanLayout`] for `points`,
/// initialised, and not read or written through anything else while the
/// slices live.
unsafe fn plan_tables<'a>(base: *mut u8, points: usize) -> PlanTables<'a> {
    let l = PlanLayout::new(points);
    // SAFETY: the block is `l.total` bytes long and initialised, the four
    // ranges are disjoint and aligned, and nothing else uses them.
    unsafe {
        (
            std::slice::from_raw_parts_mut(base.add(l.direction) as *mut [f32; 3], points),
            std::slice::from_raw_parts_mut(base.add(l.origin) as *mut [f32; 3], points),
            std::slice::from_raw_parts_mut(base.add(l.keep), points),
            std::slice::from_raw_parts_mut(base.add(l.cells), points),
        )
    }
}

/// Checks a caller memory block: non-null, aligned, at least `needed` bytes.
fn block(memory: *mut u8, bytes: usize, needed: usize) -> Outcome {
    non_null(memory)?;
    aligned(memory)?;
    if bytes < needed {
        return Err(Fail::TooSmall(needed));
    }
    Ok(())
}

/// Writes `v` through an out-pointer.
fn put<T>(out: *mut T, v: T) -> Outcome {
    non_null(out)?;
    // SAFETY: non-null; the caller passes a valid, writable out-pointer.
    unsafe { out.write(v) };
    Ok(())
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_version() -> u32 {
    (ORAMG_VERSION_MAJOR << 16) | (ORAMG_VERSION_MINOR << 8) | ORAMG_VERSION_PATCH
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_status_str(s: oramg_status) -> *const std::ffi::c_char {
    let text: &'static [u8] = match s {
        ORAMG_OK => b"ok\0",
        ORAMG_E_NULL => b"a required pointer is NULL\0",
        ORAMG_E_BUFFER_TOO_SMALL => b"buffer too small (see oramg_needed_size)\0",
        ORAMG_E_INVALID_RIG => b"invalid rig description\0",
        ORAMG_E_MISALIGNED => b"memory not aligned to ORAMG_ALIGN\0",
        ORAMG_E_BAD_PACKET => b"lidar packet has the wrong length\0",
        ORAMG_E_BAD_RANGE => b"range exceeds the 20-bit field\0",
        ORAMG_E_BAD_ARGUMENT => b"argument out of range\0",
        ORAMG_E_STATE => b"object not in the state this call needs\0",
        ORAMG_E_FINE_MESH => b"fine mesh could not be built for this rig\0",
        ORAMG_E_GPU_UNAVAILABLE => b"built without the CUDA backend\0",
        ORAMG_E_GPU => b"a CUDA call failed (see oramg_gpu_last_error)\0",
        ORAMG_E_PANIC => b"internal panic (a bug; please report)\0",
        _ => b"unknown status\0",
    };
    text.as_ptr().cast()
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_needed_size() -> usize {
    // 0 while the thread is being torn down (its slot is gone).
    NEEDED.try_with(Cell::get).unwrap_or(0)
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_thesis_rig(
    beams: u32,
    columns: u32,
    donuts: u32,
    step_deg: f64,
    elevation_storage: *mut f64,
    motor_storage: *mut f64,
    rig: *mut oramg_rig,
) -> oramg_status {
    boundary(|| {
        non_null(elevation_storage)?;
        non_null(motor_storage)?;
        non_null(rig)?;
        let r = Rig::thesis(beams, columns, donuts, step_deg)?.into_valid()?;
        // SAFETY: non-null and, per the contract, `beams` and `donuts` long.
        unsafe {
            std::ptr::copy_nonoverlapping(
                r.elevation_deg().as_ptr(),
                elevation_storage,
                beams as usize,
            );
            std::ptr::copy_nonoverlapping(r.motor_deg().as_ptr(), motor_storage, donuts as usize);
        }
        put(
            rig,
            oramg_rig {
                beams,
                columns,
                donuts,
                min_range_mm: r.min_range_mm(),
                max_range_mm: r.max_range_mm(),
                max_range_ratio_permille: r.max_range_ratio_permille(),
                beam_origin_offset_mm: 0.0,
                max_seam_edge_deg: r.max_seam_edge_deg(),
                elevation_deg: elevation_storage,
                motor_deg: motor_storage,
                ..oramg_rig::default()
            },
        )
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_plan_bytes(
    rig: *const oramg_rig,
    bytes: *mut usize,
) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract.
        let (rig, _) = unsafe { rig_from_c(rig)? };
        put(
            bytes,
            PlanLayout::new(PlanSizes::for_rig(&rig).points).total,
        )
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_plan_begin(
    rig: *const oramg_rig,
    memory: *mut std::ffi::c_void,
    bytes: usize,
    plan: *mut *mut oramg_plan,
) -> oramg_status {
    boundary(|| {
        non_null(plan)?;
        // SAFETY: forwarded contract.
        let (rig, format) = unsafe { rig_from_c(rig)? };
        let points = PlanSizes::for_rig(&rig).points;
        let layout = PlanLayout::new(points);
        let base = memory as *mut u8;
        block(base, bytes, layout.total)?;
        // SAFETY: the block is at least layout.total bytes, aligned; zeroing
        // makes every table byte initialised before slices are formed.
        unsafe { std::ptr::write_bytes(base, 0, layout.total) };
        let obj = base as *mut PlanObject;
        // SAFETY: the block is laid out for `points` and zeroed; the
        // handle is not out yet, so nothing else uses it.
        let (direction, origin, keep, cells) = unsafe { plan_tables(base, points) };
        let header = build_plan(
            &rig,
            PlanStorage {
                direction,
                origin,
                keep,
                cell_triangles: cells,
            },
        )?;
        // SAFETY: aligned, in bounds; overwrites the zeroed object.
        unsafe {
            obj.write(PlanObject {
                magic: PLAN_MAGIC,
                finished: false,
                rig,
                header,
                format,
                points,
                seams: std::ptr::null(),
                seams_len: 0,
            });
        }
        put(plan, obj.cast())
    })
}

/// Where each fine-mesh scratch buffer starts (in `SeamStorage` order, each
/// at a multiple of ORAMG_ALIGN) and the bytes of the whole block.
fn scratch_layout(s: &SeamSizes) -> ([usize; 9], usize) {
    let mut parts = s.scratch_parts();
    // Room to align the triangles beyond ORAMG_ALIGN.
    parts[6] += align_of::<CdtTriangle>();
    let mut at = [0usize; 9];
    let mut total = 0;
    for (k, &b) in parts.iter().enumerate() {
        at[k] = total;
        total += round_up(b);
    }
    (at, total)
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_plan_fine_bytes(
    plan: *const oramg_plan,
    scratch_bytes: *mut usize,
    seam_bytes: *mut usize,
) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract.
        let obj = unsafe { plan_object(plan)? };
        let s = SeamSizes::for_header(&obj.header);
        put(scratch_bytes, scratch_layout(&s).1)?;
        put(seam_bytes, round_up(s.seam_bytes()))
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_plan_finish(
    plan: *mut oramg_plan,
    scratch: *mut std::ffi::c_void,
    scratch_bytes: usize,
    seams: *mut std::ffi::c_void,
    seam_bytes: usize,
) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract; checks the handle.
        unsafe { plan_object(plan)? };
        let obj = plan as *mut PlanObject;
        // SAFETY: the handle points to our PlanObject (checked above) and is
        // not shared while it is being finished (the header's rules).
        let o = unsafe { &mut *obj };
        if o.finished {
            return Err(status(ORAMG_E_STATE));
        }
        let sizes = SeamSizes::for_header(&o.header);
        let (mut at, scratch_total) = scratch_layout(&sizes);
        block(scratch as *mut u8, scratch_bytes, scratch_total)?;
        block(seams as *mut u8, seam_bytes, round_up(sizes.seam_bytes()))?;
        let base = scratch as *mut u8;
        // SAFETY: zero the scratch so every slice below is initialised.
        unsafe { std::ptr::write_bytes(base, 0, scratch_total) };
        // The triangles need more alignment than ORAMG_ALIGN: their part has
        // room to start at the next multiple of it.
        at[6] += (base as usize + at[6]).wrapping_neg() % align_of::<CdtTriangle>();
        // SAFETY: each part is a disjoint, aligned, initialised range of the
        // scratch block, sized by SeamSizes.
        let storage = unsafe {
            SeamStorage {
                gap_ids: std::slice::from_raw_parts_mut(base.add(at[0]).cast(), sizes.gap_points),
                cap_ids: std::slice::from_raw_parts_mut(base.add(at[1]).cast(), sizes.gap_points),
                gap_local: std::slice::from_raw_parts_mut(base.add(at[2]).cast(), sizes.gap_points),
                order: std::slice::from_raw_parts_mut(base.add(at[3]).cast(), sizes.gap_points),
                edges: std::slice::from_raw_parts_mut(base.add(at[4]).cast(), sizes.boundary_edges),
                chart: std::slice::from_raw_parts_mut(base.add(at[5]).cast(), sizes.chart_points),
                triangles: std::slice::from_raw_parts_mut(
                    base.add(at[6]).cast(),
                    sizes.cdt_triangles,
                ),
                vertex_triangle: std::slice::from_raw_parts_mut(
                    base.add(at[7]).cast(),
                    sizes.chart_points,
                ),
                stack: std::slice::from_raw_parts_mut(base.add(at[8]).cast(), sizes.stack),
                seams: {
                    std::ptr::write_bytes(seams as *mut u8, 0, sizes.seam_bytes());
                    std::slice::from_raw_parts_mut(seams.cast(), sizes.seam_triangles)
                },
            }
        };
        let seam_ptr = storage.seams.as_ptr();
        // SAFETY: the plan tables live in the plan block, which is not
        // shared while it is being finished (the header's rules); `o` covers
        // only the object before them.
        let (direction, _, keep, cells) = unsafe { plan_tables(obj.cast(), o.points) };
        let n = build_seams(&o.rig, &mut o.header, direction, keep, cells, storage)?;
        o.seams = seam_ptr;
        o.seams_len = n as usize;
        o.finished = true;
        Ok(())
    })
}

/// A finished plan's read-only view.
///
/// # Safety
/// `obj` must be a finished PlanObject whose blocks are alive.
unsafe fn plan_view(obj: &PlanObject) -> Result<PlanRef<'_>, Fail> {
    if !obj.finished {
        return Err(status(ORAMG_E_STATE));
    }
    let (points, l) = (obj.points, PlanLayout::new(obj.points));
    let base = (obj as *const PlanObject).cast::<u8>();
    // SAFETY: the plan block (`l.total` bytes, initialised by
    // oramg_plan_begin) is alive per the contract; a finished plan is only
    // read, so shared slices may overlap between threads.
    let (direction, origin, keep, cells) = unsafe {
        (
            std::slice::from_raw_parts(base.add(l.direction).cast::<[f32; 3]>(), points),
            std::slice::from_raw_parts(base.add(l.origin).cast::<[f32; 3]>(), points),
            std::slice::from_raw_parts(base.add(l.keep), points),
            std::slice::from_raw_parts(base.add(l.cells), points),
        )
    };
    // SAFETY: seams was set by oramg_plan_finish to `seams_len` entries.
    let seams = unsafe { std::slice::from_raw_parts(obj.seams, obj.seams_len) };
    Ok(PlanRef::new(
        &obj.header,
        direction,
        origin,
        keep,
        cells,
        seams,
    )?)
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_mesh_limits(
    plan: *const oramg_plan,
    max_vertices: *mut u32,
    max_triangles: *mut u32,
) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract.
        let obj = unsafe { finished_plan(plan)? };
        put(max_vertices, obj.header.points_kept())?;
        put(max_triangles, obj.header.max_triangles())
    })
}

/// The frame object at the start of frame memory, followed by its arrays.
#[repr(C, align(16))]
struct FrameObject {
    magic: u64,
    plan: *const PlanObject,
    states: [AssemblerState; MAX_DONUTS],
}

struct FrameLayout {
    ranges: usize,
    reflectivity: usize,
    received: usize,
    vertex_of_point: usize,
    total: usize,
    words: usize,
}

impl FrameLayout {
    fn new(obj: &PlanObject) -> Self {
        let points = obj.points;
        let words = (obj.rig.columns() as usize).div_ceil(32);
        let ranges = round_up(size_of::<FrameObject>());
        let reflectivity = round_up(ranges + 4 * points);
        let received = round_up(reflectivity + 2 * points);
        let vertex_of_point = round_up(received + 4 * words * obj.rig.donuts() as usize);
        FrameLayout {
            ranges,
            reflectivity,
            received,
            vertex_of_point,
            total: round_up(vertex_of_point + 4 * points),
            words,
        }
    }
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_frame_bytes(
    plan: *const oramg_plan,
    bytes: *mut usize,
) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract.
        let obj = unsafe { finished_plan(plan)? };
        put(bytes, FrameLayout::new(obj).total)
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_frame_init(
    plan: *const oramg_plan,
    memory: *mut std::ffi::c_void,
    bytes: usize,
    frame: *mut *mut oramg_frame,
) -> oramg_status {
    boundary(|| {
        non_null(frame)?;
        // SAFETY: forwarded contract.
        let obj = unsafe { finished_plan(plan)? };
        let layout = FrameLayout::new(obj);
        let base = memory as *mut u8;
        block(base, bytes, layout.total)?;
        // SAFETY: the block is large enough and aligned; zeroed, then the
        // object is written at its start.
        unsafe {
            std::ptr::write_bytes(base, 0, layout.total);
            (base as *mut FrameObject).write(FrameObject {
                magic: FRAME_MAGIC,
                plan: obj,
                states: [AssemblerState::default(); MAX_DONUTS],
            });
        }
        put(frame, base.cast())
    })
}

/// The parts of a frame.
struct FrameParts<'a> {
    obj: &'a mut FrameObject,
    plan: &'a PlanObject,
    ranges: &'a mut [u32],
    reflectivity: &'a mut [u16],
    received: &'a mut [u32],
    vertex_of_point: &'a mut [u32],
    words: usize,
}

/// # Safety
/// `frame` must be null or a handle from `oramg_frame_init` whose memory and
/// plan are alive and not used by another thread.
unsafe fn frame_parts<'a>(frame: *mut oramg_frame) -> Result<FrameParts<'a>, Fail> {
    let p = non_null(frame)? as *mut FrameObject;
    aligned(p as *const u8)?;
    // SAFETY: per the contract the handle points to a FrameObject we wrote.
    let obj = unsafe { &mut *p };
    if obj.magic != FRAME_MAGIC {
        return Err(status(ORAMG_E_STATE));
    }
    // SAFETY: the plan outlives the frame per the contract.
    let plan = unsafe { plan_object(obj.plan.cast())? };
    let l = FrameLayout::new(plan);
    let base = p as *mut u8;
    let points = plan.points;
    let donuts = plan.rig.donuts() as usize;
    // SAFETY: disjoint, aligned ranges of the zero-initialised frame block.
    unsafe {
        Ok(FrameParts {
            ranges: std::slice::from_raw_parts_mut(base.add(l.ranges).cast(), points),
            reflectivity: std::slice::from_raw_parts_mut(base.add(l.reflectivity).cast(), points),
            received: std::slice::from_raw_parts_mut(base.add(l.received).cast(), l.words * donuts),
            vertex_of_point: std::slice::from_raw_parts_mut(
                base.add(l.vertex_of_point).cast(),
                points,
            ),
            words: l.words,
            obj,
            plan,
        })
    }
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_frame_push_packet(
    frame: *mut oramg_frame,
    donut: u32,
    packet: *const u8,
    bytes: usize,
) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract.
        let f = unsafe { frame_parts(frame)? };
        non_null(packet)?;
        let rig = &f.plan.rig;
        if donut >= rig.donuts() {
            return Err(status(ORAMG_E_BAD_ARGUMENT));
        }
        // SAFETY: non-null and `bytes` long per the contract.
        let packet = unsafe { std::slice::from_raw_parts(packet, bytes) };
        let d = donut as usize;
        let ppd = (rig.columns() * rig.beams()) as usize;
        let buffers = AssemblerBuffers {
            ranges: &mut f.ranges[d * ppd..(d + 1) * ppd],
            reflectivity: &mut f.reflectivity[d * ppd..(d + 1) * ppd],
            received: &mut f.received[d * f.words..(d + 1) * f.words],
        };
        let mut a = DonutAssembler::resume(buffers, rig.columns(), &f.plan.format, f.obj.states[d])
            .map_err(|_| status(ORAMG_E_STATE))?;
        let result = match a.push(packet) {
            Push::Taken => Ok(()),
            Push::Rejected(_) => Err(status(ORAMG_E_BAD_PACKET)),
            // A packet of another frame: the caller must mesh or reset first.
            Push::NewFrame { .. } => Err(status(ORAMG_E_STATE)),
        };
        f.obj.states[d] = a.state();
        result
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_frame_set_ranges(
    frame: *mut oramg_frame,
    donut: u32,
    ranges: *const u32,
    count: usize,
) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract.
        let f = unsafe { frame_parts(frame)? };
        non_null(ranges)?;
        let rig = &f.plan.rig;
        let ppd = (rig.columns() * rig.beams()) as usize;
        if donut >= rig.donuts() || count != ppd {
            return Err(status(ORAMG_E_BAD_ARGUMENT));
        }
        // SAFETY: non-null and `count` long per the contract.
        let src = unsafe { std::slice::from_raw_parts(ranges, count) };
        if src.iter().any(|&r| r > oramg_core::rig::MAX_RANGE_MM) {
            return Err(status(ORAMG_E_BAD_RANGE));
        }
        let d = donut as usize;
        f.ranges[d * ppd..(d + 1) * ppd].copy_from_slice(src);
        f.received[d * f.words..(d + 1) * f.words].fill(u32::MAX);
        Ok(())
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_frame_mesh(
    frame: *mut oramg_frame,
    vertices: *mut f32,
    vertex_capacity: usize,
    triangles: *mut u32,
    triangle_capacity: usize,
    counts: *mut oramg_counts,
) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract.
        let f = unsafe { frame_parts(frame)? };
        non_null(counts)?;
        // SAFETY: the plan is alive per the contract.
        let view = unsafe { plan_view(f.plan)? };
        // SAFETY: forwarded contract.
        let (vertices, triangles) = unsafe {
            mesh_outputs(
                view.header,
                vertices,
                vertex_capacity,
                triangles,
                triangle_capacity,
            )?
        };
        let c = execute_into(
            &view,
            f.ranges,
            &mut FrameBuffers {
                vertex_of_point: f.vertex_of_point,
                vertices,
                triangles,
            },
        )?;
        put(counts, c_counts(&f, &c))
    })
}

/// A caller's vertex and triangle arrays.
type MeshOutputs<'a> = (&'a mut [[f32; 3]], &'a mut [[u32; 3]]);

/// The caller's vertex and triangle arrays of `oramg_frame_mesh` and
/// `oramg_gpu_mesh`, checked (non-null, aligned, large enough for any
/// frame of the plan).
///
/// # Safety
/// Non-null pointers must hold the given capacities of 3-float vertices and
/// 3-index triangles, unaliased, for `'a`.
unsafe fn mesh_outputs<'a>(
    h: &PlanHeader,
    vertices: *mut f32,
    vertex_capacity: usize,
    triangles: *mut u32,
    triangle_capacity: usize,
) -> Result<MeshOutputs<'a>, Fail> {
    non_null(vertices)?;
    non_null(triangles)?;
    if (vertices as usize) % 4 != 0 || (triangles as usize) % 4 != 0 {
        return Err(status(ORAMG_E_MISALIGNED));
    }
    if vertex_capacity < h.points_kept() as usize {
        return Err(Fail::TooSmall(h.points_kept() as usize));
    }
    if triangle_capacity < h.max_triangles() as usize {
        return Err(Fail::TooSmall(h.max_triangles() as usize));
    }
    // SAFETY: non-null, 4-aligned, and per the contract holding the given
    // capacities of 3-float vertices and 3-index triangles.
    unsafe {
        Ok((
            std::slice::from_raw_parts_mut(vertices as *mut [f32; 3], vertex_capacity),
            std::slice::from_raw_parts_mut(triangles as *mut [u32; 3], triangle_capacity),
        ))
    }
}

/// The C counts of a meshed frame: the executor's, plus the packet
/// statistics of the frame's donuts.
fn c_counts(f: &FrameParts<'_>, c: &oramg_cpu_ref::FrameCounts) -> oramg_counts {
    let (mut rejected, mut placed, mut dropped) = (0, 0, 0);
    for s in f.obj.states.iter().take(f.plan.rig.donuts() as usize) {
        let a = s.stats();
        rejected += a.packets_rejected;
        placed += a.columns_placed;
        dropped += a.columns_bad_status + a.columns_bad_measurement_id + a.columns_duplicate;
    }
    oramg_counts {
        points_total: c.points_total,
        points_removed: c.points_removed,
        points_missing: c.points_missing,
        points_out_of_range: c.points_out_of_range,
        vertices: c.vertices,
        triangles_coarse: c.triangles_coarse,
        triangles_seam: c.triangles_seam,
        triangles_dropped_missing_vertex: c.triangles_dropped_missing_vertex,
        triangles_dropped_discontinuity: c.triangles_dropped_discontinuity,
        packets_rejected: rejected,
        columns_placed: placed,
        columns_dropped: dropped,
    }
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_frame_reset(frame: *mut oramg_frame) -> oramg_status {
    boundary(|| {
        // SAFETY: forwarded contract.
        let f = unsafe { frame_parts(frame)? };
        f.ranges.fill(0);
        f.reflectivity.fill(0);
        f.received.fill(0);
        f.obj.states = [AssemblerState::default(); MAX_DONUTS];
        Ok(())
    })
}

// Every export has exactly the signature the header declares: each line
// coerces our definition to the bindgen declaration's function type.
const _: () = {
    type Status = oramg_status;
    let _: [unsafe extern "C" fn() -> u32; 2] = [bindings::oramg_version, oramg_version];
    let _: [unsafe extern "C" fn(Status) -> *const std::ffi::c_char; 2] =
        [bindings::oramg_status_str, oramg_status_str];
    let _: [unsafe extern "C" fn() -> usize; 2] = [bindings::oramg_needed_size, oramg_needed_size];
    let _: [unsafe extern "C" fn(u32, u32, u32, f64, *mut f64, *mut f64, *mut oramg_rig) -> Status;
        2] = [bindings::oramg_thesis_rig, oramg_thesis_rig];
    let _: [unsafe extern "C" fn(*const oramg_rig, *mut usize) -> Status; 2] =
        [bindings::oramg_plan_bytes, oramg_plan_bytes];
    let _: [unsafe extern "C" fn(
        *const oramg_rig,
        *mut std::ffi::c_void,
        usize,
        *mut *mut oramg_plan,
    ) -> Status; 2] = [bindings::oramg_plan_begin, oramg_plan_begin];
    let _: [unsafe extern "C" fn(*const oramg_plan, *mut usize, *mut usize) -> Status; 2] =
        [bindings::oramg_plan_fine_bytes, oramg_plan_fine_bytes];
    let _: [unsafe extern "C" fn(
        *mut oramg_plan,
        *mut std::ffi::c_void,
        usize,
        *mut std::ffi::c_void,
        usize,
    ) -> Status; 2] = [bindings::oramg_plan_finish, oramg_plan_finish];
    let _: [unsafe extern "C" fn(*const oramg_plan, *mut u32, *mut u32) -> Status; 2] =
        [bindings::oramg_mesh_limits, oramg_mesh_limits];
    let _: [unsafe extern "C" fn(*const oramg_plan, *mut usize) -> Status; 2] =
        [bindings::oramg_frame_bytes, oramg_frame_bytes];
    let _: [unsafe extern "C" fn(
        *const oramg_plan,
        *mut std::ffi::c_void,
        usize,
        *mut *mut oramg_frame,
    ) -> Status; 2] = [bindings::oramg_frame_init, oramg_frame_init];
    let _: [unsafe extern "C" fn(*mut oramg_frame, u32, *const u8, usize) -> Status; 2] =
        [bindings::oramg_frame_push_packet, oramg_frame_push_packet];
    let _: [unsafe extern "C" fn(*mut oramg_frame, u32, *const u32, usize) -> Status; 2] =
        [bindings::oramg_frame_set_ranges, oramg_frame_set_ranges];
    let _: [unsafe extern "C" fn(
        *mut oramg_frame,
        *mut f32,
        usize,
        *mut u32,
        usize,
        *mut oramg_counts,
    ) -> Status; 2] = [bindings::oramg_frame_mesh, oramg_frame_mesh];
    let _: [unsafe extern "C" fn(*mut oramg_frame) -> Status; 2] =
        [bindings::oramg_frame_reset, oramg_frame_reset];
    let _: [unsafe extern "C" fn() -> std::ffi::c_int; 2] =
        [bindings::oramg_gpu_built, gpu::oramg_gpu_built];
    let _: [unsafe extern "C" fn(*const oramg_plan, *mut *mut oramg_gpu) -> Status; 2] =
        [bindings::oramg_gpu_create, gpu::oramg_gpu_create];
    let _: [unsafe extern "C" fn(*mut oramg_gpu, *mut oramg_frame, u32) -> Status; 2] = [
        bindings::oramg_gpu_submit_donut,
        gpu::oramg_gpu_submit_donut,
    ];
    let _: [unsafe extern "C" fn(
        *mut oramg_gpu,
        *mut oramg_frame,
        *mut f32,
        usize,
        *mut u32,
        usize,
        *mut oramg_counts,
    ) -> Status; 2] = [bindings::oramg_gpu_mesh, gpu::oramg_gpu_mesh];
    let _: [unsafe extern "C" fn() -> *const std::ffi::c_char; 2] =
        [bindings::oramg_gpu_last_error, gpu::oramg_gpu_last_error];
    let _: [unsafe extern "C" fn(*mut oramg_gpu); 2] =
        [bindings::oramg_gpu_destroy, gpu::oramg_gpu_destroy];
};
