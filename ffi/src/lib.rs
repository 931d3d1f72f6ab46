//! # oramg-ffi
//!
//! The C boundary of oramg, built as `liboramg.a` and `liboramg.so`; the
//! contract is `include/oramg.h`. The Rust declarations of its types and
//! constants are generated from the header by bindgen (`src/bindings.rs`,
//! committed; CI regenerates and diffs it), and every exported function is
//! checked against the generated declaration at compile time.
//!
//! Every export that returns a status goes through [`error::boundary`]:
//! panics are caught and reported as `ORAMG_E_PANIC`, errors become
//! numbered status codes, and the failure's text is kept for
//! `oramg_error_message`. The few that return a plain value
//! (`oramg_version`, `oramg_status_str`, `oramg_needed_size`,
//! `oramg_gpu_built`, `oramg_gpu_last_error`) do nothing that can panic;
//! `oramg_gpu_destroy` goes through [`error::quiet`]. Objects live in
//! caller memory; the library allocates nothing, except the GPU executor
//! (`oramg_gpu_create`, module `gpu`), once, when it is created.

#![allow(clippy::missing_safety_doc)]
// A failure carries its text in fixed storage (`error::Fail`, ~290 bytes)
// because the boundary must not allocate, even on an error path; boxing it
// would. Only the discriminant is written on success.
#![allow(clippy::result_large_err)]

// Generated; kept exactly as bindgen writes it so CI can diff it.
#[rustfmt::skip]
mod bindings;
mod error;
mod gpu;
mod rig;

use bindings::*;
pub use bindings::{oramg_counts, oramg_mount, oramg_rig, oramg_status};
pub use error::{oramg_error_message, oramg_init, oramg_needed_size, oramg_status_str};

use error::{boundary, fail, Fail, Outcome};
use oramg_core::cdt::CdtTriangle;
use oramg_core::error::{ExecuteError, PlanError, SeamError};
use oramg_core::fine::{build_seams, SeamSizes, SeamStorage};
use oramg_core::packet::{PacketFormat, COLUMNS_PER_PACKET};
use oramg_core::plan::{build_plan, PlanHeader, PlanRef, PlanSizes, PlanStorage};
use oramg_core::rig::{Rig, ValidRig, MAX_DONUTS, MAX_RANGE_MM};
use oramg_core::scan_frame::{ScanAssembler, ScanBuffers, ScanPushError, ScanState, ScanTotals};
use oramg_cpu_ref::{execute_into, FrameBuffers};
use rig::{rig_fail, rig_from_c, RigFields};

const ALIGN: usize = ORAMG_ALIGN as usize;

// The header's limits are the core's (also asserted by a test, which says
// which one differs).
const _: () = {
    assert!(ORAMG_MIN_BEAMS as usize == oramg_core::rig::MIN_BEAMS);
    assert!(ORAMG_MAX_BEAMS as usize == oramg_core::rig::MAX_BEAMS);
    assert!(ORAMG_MIN_COLUMNS == oramg_core::rig::MIN_COLUMNS);
    assert!(ORAMG_MAX_COLUMNS == oramg_core::rig::MAX_COLUMNS);
    assert!(ORAMG_MAX_DONUTS as usize == MAX_DONUTS);
    assert!(ORAMG_MAX_RANGE_MM == MAX_RANGE_MM);
    assert!(ORAMG_COLUMNS_PER_PACKET as usize == COLUMNS_PER_PACKET);
    assert!(ORAMG_MAX_LEVER_ARM_MM == oramg_core::rig::MAX_LEVER_ARM_MM);
};
const PLAN_MAGIC: u64 = 0x6F72_616D_6770_6C6E; // "oramgpln"
const FRAME_MAGIC: u64 = 0x6F72_616D_6766_726D; // "oramgfrm"

/// The generation of the next plan begun (any plan memory, any thread).
/// Every `oramg_plan_begin` takes a new one, so a frame (or GPU object)
/// made for a plan whose memory has since been begun again, perhaps for a
/// bigger rig, is told apart from a frame of the plan now there: its
/// arrays were sized for the old plan and must not be used with the new.
static NEXT_PLAN_GENERATION: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// A fresh plan generation (never 0, never repeated: 2^64 begins).
fn new_plan_generation() -> u64 {
    NEXT_PLAN_GENERATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// The plan memories in use by a call on some thread, and those being
/// begun: a fixed table (no allocation, whatever the number of plans and
/// threads: the header's promise), each slot the byte range of a plan's
/// memory and how many calls use it, or [`BEGINNING`] while
/// `oramg_plan_begin` rewrites that memory. A begin whose memory overlaps
/// any of them (the same plan, or one 16 bytes into it) is refused with
/// `ORAMG_E_STATE` instead of rewriting tables under a mesher; a call on
/// a plan whose memory a begin is rewriting is refused the same way. A
/// lock, not an atomic in the plan: `begin` may not read the memory it is
/// given (it may never have been written).
static PLANS_IN_USE: std::sync::Mutex<[PlanSlot; MAX_PLANS_IN_USE]> =
    std::sync::Mutex::new([PlanSlot::FREE; MAX_PLANS_IN_USE]);

/// Plans in use (or being begun) at once, across threads; one more is
/// refused with `ORAMG_E_STATE` (see `oramg.h`).
pub const MAX_PLANS_IN_USE: usize = 128;

/// One plan memory in use: bytes `start..end`, and its users.
#[derive(Clone, Copy)]
struct PlanSlot {
    start: usize,
    end: usize,
    /// Calls using it, [`BEGINNING`], or 0: the slot is free.
    users: u32,
}

impl PlanSlot {
    const FREE: PlanSlot = PlanSlot {
        start: 0,
        end: 0,
        users: 0,
    };

    fn overlaps(&self, start: usize, end: usize) -> bool {
        self.users != 0 && self.start < end && start < self.end
    }
}

/// [`PLANS_IN_USE`]'s mark of a plan memory being begun.
const BEGINNING: u32 = u32::MAX;

fn plans_in_use() -> std::sync::MutexGuard<'static, [PlanSlot; MAX_PLANS_IN_USE]> {
    // A panic caught at the boundary cannot leave the table inconsistent
    // (each change is one slot's write).
    PLANS_IN_USE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Whether some call uses, or a begin rewrites, the plan at `addr` (tests).
#[cfg(test)]
fn plan_in_use(addr: usize) -> bool {
    plans_in_use()
        .iter()
        .any(|s| s.users != 0 && s.start == addr)
}

fn too_many_plans() -> Fail {
    fail!(
        ORAMG_E_STATE,
        "plan: {MAX_PLANS_IN_USE} plans are in use at once already (by calls on other threads, \
         or being begun): no more can be used until one call returns"
    )
}

/// One call's use of the plan at `addr`, given back on drop.
struct PlanUse {
    addr: usize,
}

impl PlanUse {
    /// Takes a use of the plan whose memory begins at `addr`, its object
    /// (`header` bytes) the part to be read first.
    fn take(addr: usize, header: usize) -> Result<Self, Fail> {
        let mut table = plans_in_use();
        let end = addr.saturating_add(header);
        if table
            .iter()
            .any(|s| s.users == BEGINNING && s.overlaps(addr, end))
        {
            return Err(fail!(
                ORAMG_E_STATE,
                "plan: its memory is being begun again on another thread (oramg_plan_begin): \
                 a plan in use may not be begun again"
            ));
        }
        if let Some(s) = table
            .iter_mut()
            .find(|s| s.users != 0 && s.users != BEGINNING && s.start == addr)
        {
            if s.users == BEGINNING - 1 {
                return Err(too_many_plans());
            }
            s.users += 1;
            s.end = s.end.max(end);
            return Ok(PlanUse { addr });
        }
        let Some(s) = table.iter_mut().find(|s| s.users == 0) else {
            return Err(too_many_plans());
        };
        *s = PlanSlot {
            start: addr,
            end,
            users: 1,
        };
        Ok(PlanUse { addr })
    }

    /// Extends the use to the plan's whole memory (`bytes` from its
    /// start), known once its object is read; refused where a begin
    /// already rewrites part of it (begun after the object was taken).
    fn cover(&self, bytes: usize) -> Outcome {
        let mut table = plans_in_use();
        let end = self.addr.saturating_add(bytes);
        if table
            .iter()
            .any(|s| s.users == BEGINNING && s.overlaps(self.addr, end))
        {
            return Err(fail!(
                ORAMG_E_STATE,
                "plan: part of its memory is being begun as another plan on another thread \
                 (oramg_plan_begin): plan memories may not overlap"
            ));
        }
        if let Some(s) = table
            .iter_mut()
            .find(|s| s.users != 0 && s.users != BEGINNING && s.start == self.addr)
        {
            s.end = s.end.max(end);
        }
        Ok(())
    }
}

impl Drop for PlanUse {
    fn drop(&mut self) {
        let mut table = plans_in_use();
        if let Some(s) = table
            .iter_mut()
            .find(|s| s.users != 0 && s.users != BEGINNING && s.start == self.addr)
        {
            s.users -= 1;
            if s.users == 0 {
                *s = PlanSlot::FREE;
            }
        }
    }
}

/// `oramg_plan_begin`'s hold on the memory `addr..addr + bytes`: refused
/// while any call uses a plan whose memory overlaps it, or another begin
/// writes there; released on drop.
struct PlanBegin {
    addr: usize,
}

impl PlanBegin {
    fn take(addr: usize, bytes: usize) -> Result<Self, Fail> {
        let mut table = plans_in_use();
        let end = addr.saturating_add(bytes.max(1));
        if let Some(s) = table.iter().find(|s| s.overlaps(addr, end)) {
            return Err(if s.users == BEGINNING {
                fail!(
                    ORAMG_E_STATE,
                    "plan: this memory is being begun on another thread already"
                )
            } else if s.start == addr {
                fail!(
                    ORAMG_E_STATE,
                    "plan: {} call(s) on other threads are using the plan in this memory: a \
                     plan's memory may be begun again only when no frame or GPU call uses it",
                    s.users
                )
            } else {
                // No String here: a refusal allocates nothing either.
                fail!(
                    ORAMG_E_STATE,
                    "plan: {} call(s) on other threads are using the plan in memory that \
                     overlaps this one ({} bytes from its start): a plan's memory may be begun \
                     again only when no frame or GPU call uses it",
                    s.users,
                    addr.abs_diff(s.start)
                )
            });
        }
        let Some(s) = table.iter_mut().find(|s| s.users == 0) else {
            return Err(too_many_plans());
        };
        *s = PlanSlot {
            start: addr,
            end,
            users: BEGINNING,
        };
        Ok(PlanBegin { addr })
    }
}

impl Drop for PlanBegin {
    fn drop(&mut self) {
        let mut table = plans_in_use();
        if let Some(s) = table
            .iter_mut()
            .find(|s| s.users == BEGINNING && s.start == self.addr)
        {
            *s = PlanSlot::FREE;
        }
    }
}

/// A checked plan with this call's use of it: the plan's memory is not
/// begun again while this lives.
struct PlanHandle<'a> {
    obj: &'a PlanObject,
    _use: PlanUse,
}

impl std::ops::Deref for PlanHandle<'_> {
    type Target = PlanObject;
    fn deref(&self) -> &PlanObject {
        self.obj
    }
}

/// A plan error met while building a plan whose rig was validated.
fn plan_fail(e: PlanError) -> Fail {
    match e {
        // The scratch parts are sized by SeamSizes, not by the caller's
        // bytes: more memory would not help, so this is no
        // ORAMG_E_BUFFER_TOO_SMALL (which promises a truthful
        // oramg_needed_size()).
        PlanError::Seam(SeamError::ScratchTooSmall) => {
            fail!(
                ORAMG_E_FINE_MESH,
                "fine mesh: {} (the scratch bound of this rig is wrong: a bug, please report it)",
                SeamError::ScratchTooSmall
            )
        }
        PlanError::Seam(e) => fail!(ORAMG_E_FINE_MESH, "{e}"),
        PlanError::BufferLength { needed, .. } => Fail::too_small(needed, format_args!("{e}")),
        // The mount's lever arm and parallax range do not fit together:
        // refused at begin, naming them (it failed at finish, blaming the
        // elevations).
        PlanError::ParallaxRemovesPoints { .. } => fail!(
            ORAMG_E_INVALID_RIG,
            "mount.lever_arm_mm and mount.seam_parallax_range_mm: {e}"
        ),
        other => fail!(ORAMG_E_STATE, "{other}"),
    }
}

/// An execution error of a frame.
fn execute_fail(e: ExecuteError) -> Fail {
    match e {
        ExecuteError::RangeTooLarge { .. } => fail!(ORAMG_E_BAD_RANGE, "{e}"),
        ExecuteError::BufferLength { needed, .. } => Fail::too_small(needed, format_args!("{e}")),
        other => fail!(ORAMG_E_BAD_ARGUMENT, "{other}"),
    }
}

/// `p`, or `ORAMG_E_NULL` naming it.
fn non_null<T>(p: *const T, what: &str) -> Result<*const T, Fail> {
    if p.is_null() {
        Err(fail!(ORAMG_E_NULL, "{what} is NULL"))
    } else {
        Ok(p)
    }
}

/// `ORAMG_E_MISALIGNED` unless `p` is a multiple of `align`.
fn aligned(p: *const u8, align: usize, what: &str, rule: &str) -> Outcome {
    if (p as usize) % align == 0 {
        Ok(())
    } else {
        Err(fail!(
            ORAMG_E_MISALIGNED,
            "{what} ({p:p}) is not aligned to {rule} ({align} bytes)"
        ))
    }
}

/// `ORAMG_E_MISALIGNED` unless the handle `what` is aligned as an object
/// of type `object` (ORAMG_ALIGN).
fn handle_aligned(p: *const u8, what: &str, object: &str) -> Outcome {
    if (p as usize) % ALIGN == 0 {
        Ok(())
    } else {
        Err(fail!(
            ORAMG_E_MISALIGNED,
            "{what} ({p:p}) is not aligned to ORAMG_ALIGN ({ALIGN} bytes), so it is no {object}"
        ))
    }
}

const fn round_up(n: usize) -> usize {
    n.div_ceil(ALIGN) * ALIGN
}

/// Where a plan is in its life.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// `oramg_plan_begin` done.
    Begun,
    /// `oramg_plan_finish` done: the plan is read-only from now on.
    Finished,
    /// `oramg_plan_finish` failed after writing: the plan cannot be used.
    Failed,
}

/// The plan object at the start of plan memory, followed by its tables.
#[repr(C, align(16))]
struct PlanObject {
    magic: u64,
    /// Which `oramg_plan_begin` wrote this plan (see
    /// [`NEXT_PLAN_GENERATION`]).
    generation: u64,
    stage: Stage,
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
unsafe fn plan_object<'a>(plan: *const oramg_plan) -> Result<PlanHandle<'a>, Fail> {
    let p = non_null(plan, "plan")? as *const PlanObject;
    handle_aligned(p.cast(), "plan", "oramg_plan")?;
    // Taken before the memory is read: a begin on it waits for no reader.
    let use_ = PlanUse::take(p as usize, size_of::<PlanObject>())?;
    // SAFETY: per the contract the handle points to a PlanObject we wrote.
    let obj = unsafe { &*p };
    if obj.magic != PLAN_MAGIC {
        return Err(fail!(
            ORAMG_E_STATE,
            "plan: the memory at {p:p} holds no plan (not from oramg_plan_begin, or overwritten)"
        ));
    }
    // Its tables too, before any is read.
    use_.cover(PlanLayout::new(obj.points).total)?;
    Ok(PlanHandle { obj, _use: use_ })
}

/// The finished plan behind a handle, checked (`ORAMG_E_STATE` if it is not
/// finished).
///
/// # Safety
/// As [`plan_object`].
unsafe fn finished_plan<'a>(plan: *const oramg_plan) -> Result<PlanHandle<'a>, Fail> {
    // SAFETY: forwarded contract.
    let obj = unsafe { plan_object(plan)? };
    check_finished(&obj)?;
    Ok(obj)
}

fn check_finished(obj: &PlanObject) -> Outcome {
    match obj.stage {
        Stage::Finished => Ok(()),
        Stage::Begun => Err(fail!(
            ORAMG_E_STATE,
            "plan: not finished yet (call oramg_plan_finish first)"
        )),
        Stage::Failed => Err(fail!(
            ORAMG_E_STATE,
            "plan: oramg_plan_finish failed on it, so it can never be used; begin a new plan"
        )),
    }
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

/// Checks a caller memory block `name` of `size_name` bytes: non-null,
/// aligned to ORAMG_ALIGN, at least `needed` bytes.
fn block(memory: *mut u8, bytes: usize, needed: usize, name: &str, size_name: &str) -> Outcome {
    non_null(memory, name)?;
    aligned(memory, ALIGN, name, "ORAMG_ALIGN")?;
    if bytes < needed {
        return Err(Fail::too_small(
            needed,
            format_args!("{size_name}: {bytes} bytes given, {needed} needed"),
        ));
    }
    Ok(())
}

/// Writes `v` through the out-pointer `name` (which needs no alignment).
fn put<T>(out: *mut T, v: T, name: &str) -> Outcome {
    non_null(out, name)?;
    // SAFETY: non-null; the caller passes a valid, writable out-pointer;
    // write_unaligned assumes no alignment.
    unsafe { out.write_unaligned(v) };
    Ok(())
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_version() -> u32 {
    (ORAMG_VERSION_MAJOR << 16) | (ORAMG_VERSION_MINOR << 8) | ORAMG_VERSION_PATCH
}

/// See `oramg.h`.
#[no_mangle]
pub extern "C" fn oramg_abi_version() -> u32 {
    ORAMG_ABI_VERSION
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
    boundary("oramg_thesis_rig", || {
        non_null(elevation_storage, "elevation_storage")?;
        non_null(motor_storage, "motor_storage")?;
        non_null(rig, "rig")?;
        let r = Rig::thesis(beams, columns, donuts, step_deg)
            .and_then(Rig::into_valid)
            .map_err(|e| {
                // The motor angles the thesis rig would have, to quote them.
                let mut motor = [0.0f64; MAX_DONUTS];
                for (k, m) in motor.iter_mut().enumerate() {
                    *m = k as f64 * step_deg;
                }
                let n = (donuts as usize).min(MAX_DONUTS);
                let fields = RigFields {
                    prefix: "",
                    elevation: &[],
                    azimuth: &[],
                    motor: &motor[..n],
                    beam_origin_offset_mm: 0.0,
                    max_seam_edge_deg: oramg_core::rig::DEFAULT_MAX_SEAM_EDGE_DEG,
                    lever_arm_mm: [0.0; 3],
                };
                rig_fail(e, &fields)
            })?;
        // SAFETY: non-null and, per the contract, `beams` and `donuts` long;
        // byte copies assume no alignment.
        unsafe {
            std::ptr::copy_nonoverlapping(
                r.elevation_deg().as_ptr().cast::<u8>(),
                elevation_storage.cast::<u8>(),
                8 * beams as usize,
            );
            std::ptr::copy_nonoverlapping(
                r.motor_deg().as_ptr().cast::<u8>(),
                motor_storage.cast::<u8>(),
                8 * donuts as usize,
            );
        }
        put(
            rig,
            oramg_rig {
                beams,
                columns,
                donuts,
                packet_profile: ORAMG_PROFILE_LEGACY,
                min_range_mm: r.min_range_mm(),
                max_range_mm: r.max_range_mm(),
                max_range_ratio_permille: r.max_range_ratio_permille(),
                beam_origin_offset_mm: 0.0,
                max_seam_edge_deg: r.max_seam_edge_deg(),
                elevation_deg: elevation_storage,
                motor_deg: motor_storage,
                ..oramg_rig::default()
            },
            "rig",
        )
    })
}

/// Points of a validated rig's plan.
fn plan_points(rig: &ValidRig) -> Result<usize, Fail> {
    Ok(PlanSizes::for_rig(rig).points)
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_plan_bytes(
    rig: *const oramg_rig,
    bytes: *mut usize,
) -> oramg_status {
    boundary("oramg_plan_bytes", || {
        non_null(bytes, "bytes")?;
        // SAFETY: forwarded contract.
        let (rig, _) = unsafe { rig_from_c(rig, None)? };
        put(bytes, PlanLayout::new(plan_points(&rig)?).total, "bytes")
    })
}

/// `oramg_plan_begin` and `oramg_plan_begin_mounted`.
///
/// # Safety
/// See `oramg.h`.
unsafe fn plan_begin(
    rig: *const oramg_rig,
    mount: Option<*const oramg_mount>,
    memory: *mut std::ffi::c_void,
    bytes: usize,
    plan: *mut *mut oramg_plan,
) -> Outcome {
    {
        non_null(plan, "plan")?;
        // SAFETY: forwarded contract. The rig is copied: nothing keeps a
        // pointer to the caller's tables.
        let (rig, format) = unsafe { rig_from_c(rig, mount)? };
        let points = plan_points(&rig)?;
        let layout = PlanLayout::new(points);
        let base = memory as *mut u8;
        block(base, bytes, layout.total, "memory", "bytes")?;
        // No call may use a plan in this memory while it is rewritten.
        let _begin = PlanBegin::take(base as usize, layout.total)?;
        // Every check has passed: the block is written from here on.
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
        )
        .map_err(plan_fail)?;
        // SAFETY: aligned, in bounds; overwrites the zeroed object.
        unsafe {
            obj.write(PlanObject {
                magic: PLAN_MAGIC,
                generation: new_plan_generation(),
                stage: Stage::Begun,
                rig,
                header,
                format,
                points,
                seams: std::ptr::null(),
                seams_len: 0,
            });
        }
        put(plan, obj.cast(), "plan")
    }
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
    // SAFETY: forwarded contract.
    boundary("oramg_plan_begin", || unsafe {
        plan_begin(rig, None, memory, bytes, plan)
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_plan_begin_mounted(
    rig: *const oramg_rig,
    mount: *const oramg_mount,
    memory: *mut std::ffi::c_void,
    bytes: usize,
    plan: *mut *mut oramg_plan,
) -> oramg_status {
    // SAFETY: forwarded contract.
    boundary("oramg_plan_begin_mounted", || unsafe {
        plan_begin(rig, Some(mount), memory, bytes, plan)
    })
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_plan_bytes_mounted(
    rig: *const oramg_rig,
    mount: *const oramg_mount,
    bytes: *mut usize,
) -> oramg_status {
    boundary("oramg_plan_bytes_mounted", || {
        non_null(bytes, "bytes")?;
        // SAFETY: forwarded contract.
        let (rig, _) = unsafe { rig_from_c(rig, Some(mount))? };
        put(bytes, PlanLayout::new(plan_points(&rig)?).total, "bytes")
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
    boundary("oramg_plan_fine_bytes", || {
        non_null(scratch_bytes, "scratch_bytes")?;
        non_null(seam_bytes, "seam_bytes")?;
        // SAFETY: forwarded contract.
        let obj = unsafe { plan_object(plan)? };
        let s = SeamSizes::for_header(&obj.header);
        put(scratch_bytes, scratch_layout(&s).1, "scratch_bytes")?;
        put(seam_bytes, round_up(s.seam_bytes()), "seam_bytes")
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
    boundary("oramg_plan_finish", || {
        // SAFETY: forwarded contract; checks the handle.
        unsafe { plan_object(plan)? };
        let obj = plan as *mut PlanObject;
        // SAFETY: the handle points to our PlanObject (checked above) and is
        // not shared while it is being finished (the header's rules).
        let o = unsafe { &mut *obj };
        match o.stage {
            Stage::Begun => {}
            Stage::Finished => return Err(fail!(ORAMG_E_STATE, "plan: finished already")),
            Stage::Failed => return check_finished(o),
        }
        let sizes = SeamSizes::for_header(&o.header);
        let (mut at, scratch_total) = scratch_layout(&sizes);
        let seam_total = round_up(sizes.seam_bytes());
        block(
            scratch.cast(),
            scratch_bytes,
            scratch_total,
            "scratch",
            "scratch_bytes",
        )?;
        block(seams.cast(), seam_bytes, seam_total, "seams", "seam_bytes")?;
        // Every check has passed: from here on a failure leaves the plan
        // unusable (the fine mesh rewrites part of the plan's tables).
        o.stage = Stage::Failed;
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
        let (direction, origin, keep, cells) = unsafe { plan_tables(obj.cast(), o.points) };
        let n = build_seams(
            &o.rig,
            &mut o.header,
            direction,
            origin,
            keep,
            cells,
            storage,
        )
        .map_err(plan_fail)?;
        o.seams = seam_ptr;
        o.seams_len = n as usize;
        o.stage = Stage::Finished;
        Ok(())
    })
}

/// A finished plan's read-only view.
///
/// # Safety
/// `obj` must be a PlanObject whose blocks are alive.
unsafe fn plan_view(obj: &PlanObject) -> Result<PlanRef<'_>, Fail> {
    check_finished(obj)?;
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
    PlanRef::new(&obj.header, direction, origin, keep, cells, seams).map_err(plan_fail)
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_mesh_limits(
    plan: *const oramg_plan,
    max_vertices: *mut u32,
    max_triangles: *mut u32,
) -> oramg_status {
    boundary("oramg_mesh_limits", || {
        non_null(max_vertices, "max_vertices")?;
        non_null(max_triangles, "max_triangles")?;
        // SAFETY: forwarded contract.
        let obj = unsafe { finished_plan(plan)? };
        put(max_vertices, obj.header.points_kept(), "max_vertices")?;
        put(max_triangles, obj.header.max_triangles(), "max_triangles")
    })
}

/// The frame object at the start of frame memory, followed by its arrays.
#[repr(C, align(16))]
struct FrameObject {
    magic: u64,
    plan: *const PlanObject,
    /// The plan's generation when the frame was built: the frame's arrays
    /// are laid out for that plan only.
    plan_generation: u64,
    /// Bytes of frame memory the frame was built in (a second guard: no
    /// array is ever formed past them).
    bytes: usize,
    /// The scan's donut assemblers between calls (the core's
    /// [`ScanAssembler`] over this frame's arrays does the work).
    scan: ScanState,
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
    boundary("oramg_frame_bytes", || {
        non_null(bytes, "bytes")?;
        // SAFETY: forwarded contract.
        let obj = unsafe { finished_plan(plan)? };
        put(bytes, FrameLayout::new(&obj).total, "bytes")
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
    boundary("oramg_frame_init", || {
        non_null(frame, "frame")?;
        // SAFETY: forwarded contract.
        let obj = unsafe { finished_plan(plan)? };
        let layout = FrameLayout::new(&obj);
        let base = memory as *mut u8;
        block(base, bytes, layout.total, "memory", "bytes")?;
        // SAFETY: the block is large enough and aligned; zeroed, then the
        // object is written at its start.
        unsafe {
            std::ptr::write_bytes(base, 0, layout.total);
            (base as *mut FrameObject).write(FrameObject {
                magic: FRAME_MAGIC,
                plan: obj.obj,
                plan_generation: obj.generation,
                bytes: layout.total,
                scan: ScanState::default(),
            });
        }
        put(frame, base.cast(), "frame")
    })
}

/// The parts of a frame.
struct FrameParts<'a> {
    obj: &'a mut FrameObject,
    plan: &'a PlanObject,
    /// This call's use of the plan (see [`PLANS_IN_USE`]).
    _plan_use: PlanUse,
    ranges: &'a mut [u32],
    reflectivity: &'a mut [u16],
    received: &'a mut [u32],
    vertex_of_point: &'a mut [u32],
}

/// # Safety
/// `frame` must be null or a handle from `oramg_frame_init` whose memory and
/// plan are alive and not used by another thread.
unsafe fn frame_parts<'a>(frame: *mut oramg_frame) -> Result<FrameParts<'a>, Fail> {
    let p = non_null(frame, "frame")? as *mut FrameObject;
    handle_aligned(p.cast(), "frame", "oramg_frame")?;
    // SAFETY: per the contract the handle points to a FrameObject we wrote.
    let obj = unsafe { &mut *p };
    if obj.magic != FRAME_MAGIC {
        return Err(fail!(
            ORAMG_E_STATE,
            "frame: the memory at {p:p} holds no frame (not from oramg_frame_init, or overwritten)"
        ));
    }
    // SAFETY: the plan outlives the frame per the contract.
    let plan = unsafe { plan_object(obj.plan.cast())? };
    if plan.generation != obj.plan_generation {
        return Err(fail!(
            ORAMG_E_STATE,
            "frame: its plan's memory was begun again (plan generation {} now, the frame is of \
             generation {}): build a new frame with oramg_frame_init",
            plan.generation,
            obj.plan_generation
        ));
    }
    let PlanHandle {
        obj: plan,
        _use: plan_use,
    } = plan;
    let l = FrameLayout::new(plan);
    if l.total > obj.bytes {
        return Err(fail!(
            ORAMG_E_STATE,
            "frame: its plan now needs {} bytes of frame memory, the frame has {}",
            l.total,
            obj.bytes
        ));
    }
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
            obj,
            plan,
            _plan_use: plan_use,
        })
    }
}

/// The core's scan assembler over a frame's arrays and state.
fn scan_of<'b>(f: &'b mut FrameParts<'_>) -> Result<ScanAssembler<'b>, Fail> {
    let rig = &f.plan.rig;
    let buffers = ScanBuffers {
        ranges: &mut *f.ranges,
        reflectivity: &mut *f.reflectivity,
        received: &mut *f.received,
    };
    ScanAssembler::new(
        buffers,
        &mut f.obj.scan,
        rig.donuts(),
        rig.columns(),
        &f.plan.format,
    )
    .map_err(|e| fail!(ORAMG_E_STATE, "frame: its arrays do not fit its plan: {e}"))
}

/// `ORAMG_E_BAD_ARGUMENT` unless `donut` is a donut of `rig`.
fn check_donut(rig: &ValidRig, donut: u32) -> Outcome {
    if donut >= rig.donuts() {
        return Err(fail!(
            ORAMG_E_BAD_ARGUMENT,
            "donut: {donut} is not below the rig's {} donuts",
            rig.donuts()
        ));
    }
    Ok(())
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
    boundary("oramg_frame_push_packet", || {
        // SAFETY: forwarded contract.
        let mut f = unsafe { frame_parts(frame)? };
        non_null(packet, "packet")?;
        let rig = &f.plan.rig;
        check_donut(rig, donut)?;
        let fmt = f.plan.format;
        let expected = fmt.packet_bytes();
        // SAFETY: non-null and `bytes` long per the contract. No more than
        // one byte past the format's length is viewed: any other length is
        // rejected unread, and the view stays a valid slice whatever
        // `bytes` says.
        let view = unsafe { std::slice::from_raw_parts(packet, bytes.min(expected + 1)) };
        match scan_of(&mut f)?.push(donut, view) {
            Ok(()) => Ok(()),
            Err(ScanPushError::Rejected(_)) => Err(fail!(
                ORAMG_E_BAD_PACKET,
                "bytes: {bytes}, but the plan's {} packets of {} pixels per column have \
                 {expected} (counted in packets_rejected)",
                fmt.profile().name(),
                fmt.pixels_per_column()
            )),
            Err(ScanPushError::OtherFrame {
                assembling, packet, ..
            }) => Err(fail!(
                ORAMG_E_STATE,
                "donut {donut}: packet of frame_id {packet} while frame_id {assembling} is \
                 being assembled: not taken (counted in packets_other_frame); mesh or \
                 reset the frame, then push it again"
            )),
            Err(e) => Err(fail!(ORAMG_E_STATE, "frame: donut {donut}: {e}")),
        }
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
    boundary("oramg_frame_set_ranges", || {
        // SAFETY: forwarded contract.
        let mut f = unsafe { frame_parts(frame)? };
        non_null(ranges, "ranges")?;
        let rig = &f.plan.rig;
        check_donut(rig, donut)?;
        let read = |i: usize| {
            // SAFETY: `count` values long per the contract (the core reads
            // indices below the count it was given, which it checks against
            // the donut's size first); read_unaligned assumes no alignment.
            unsafe { ranges.add(i).read_unaligned() }
        };
        match scan_of(&mut f)?.set_ranges_with(donut, count, read) {
            Ok(()) => Ok(()),
            Err(ScanPushError::WrongCount { got, expected }) => Err(fail!(
                ORAMG_E_BAD_ARGUMENT,
                "count: {got}, but a donut has columns * beams = {expected} ranges"
            )),
            Err(ScanPushError::RangeTooLarge { index, range }) => Err(fail!(
                ORAMG_E_BAD_RANGE,
                "ranges[{index}]: {range} exceeds {MAX_RANGE_MM} (the 20-bit range field; mask \
                 raw words with 0xFFFFF)"
            )),
            Err(e) => Err(fail!(ORAMG_E_STATE, "frame: donut {donut}: {e}")),
        }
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
    boundary("oramg_frame_mesh", || {
        // SAFETY: forwarded contract.
        let mut f = unsafe { frame_parts(frame)? };
        non_null(counts, "counts")?;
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
        )
        .map_err(execute_fail)?;
        let totals = scan_of(&mut f)?.totals();
        put(counts, c_counts(&totals, &c), "counts")
    })
}

/// A caller's vertex and triangle arrays.
type MeshOutputs<'a> = (&'a mut [[f32; 3]], &'a mut [[u32; 3]]);

/// The caller's vertex and triangle arrays of `oramg_frame_mesh` and
/// `oramg_gpu_mesh`, checked (non-null, 4-aligned, large enough for any
/// frame of the plan, not overlapping), as slices of exactly the plan's
/// limits.
///
/// # Safety
/// Non-null pointers must hold the given capacities of 3-float vertices and
/// 3-index triangles, not aliased by anything else, for `'a`.
unsafe fn mesh_outputs<'a>(
    h: &PlanHeader,
    vertices: *mut f32,
    vertex_capacity: usize,
    triangles: *mut u32,
    triangle_capacity: usize,
) -> Result<MeshOutputs<'a>, Fail> {
    non_null(vertices, "vertices")?;
    non_null(triangles, "triangles")?;
    aligned(
        vertices.cast(),
        align_of::<f32>(),
        "vertices",
        "alignof(float)",
    )?;
    aligned(
        triangles.cast(),
        align_of::<u32>(),
        "triangles",
        "alignof(uint32_t)",
    )?;
    let (nv, nt) = (h.points_kept() as usize, h.max_triangles() as usize);
    if vertex_capacity < nv {
        return Err(Fail::too_small(
            nv,
            format_args!("vertex_capacity: {vertex_capacity} vertices given, {nv} needed (oramg_mesh_limits)"),
        ));
    }
    if triangle_capacity < nt {
        return Err(Fail::too_small(
            nt,
            format_args!("triangle_capacity: {triangle_capacity} triangles given, {nt} needed (oramg_mesh_limits)"),
        ));
    }
    let (v0, t0) = (vertices as usize, triangles as usize);
    let (v1, t1) = (v0 + 12 * nv, t0 + 12 * nt);
    if v0 < t1 && t0 < v1 {
        return Err(fail!(
            ORAMG_E_BAD_ARGUMENT,
            "vertices ({vertices:p}, {nv} vertices) and triangles ({triangles:p}, {nt} triangles) overlap"
        ));
    }
    // SAFETY: non-null, 4-aligned, disjoint, and per the contract holding at
    // least these many 3-float vertices and 3-index triangles.
    unsafe {
        Ok((
            std::slice::from_raw_parts_mut(vertices as *mut [f32; 3], nv),
            std::slice::from_raw_parts_mut(triangles as *mut [u32; 3], nt),
        ))
    }
}

/// The C counts of a meshed frame: the executor's, plus the packet
/// statistics of the frame's donuts. Every column of a taken packet is
/// placed or dropped, so the dropped ones are the rest of the taken
/// packets' columns (whatever the reason the assembler skipped them).
fn c_counts(t: &ScanTotals, c: &oramg_cpu_ref::FrameCounts) -> oramg_counts {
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
        packets_rejected: t.packets_rejected,
        columns_placed: t.columns_placed,
        columns_dropped: t.columns_dropped,
        packets_taken: t.packets_taken,
        packets_other_frame: t.packets_other_frame,
    }
}

/// # Safety
/// See `oramg.h`.
#[no_mangle]
pub unsafe extern "C" fn oramg_frame_reset(frame: *mut oramg_frame) -> oramg_status {
    boundary("oramg_frame_reset", || {
        // SAFETY: forwarded contract.
        let mut f = unsafe { frame_parts(frame)? };
        scan_of(&mut f)?.reset();
        Ok(())
    })
}

// Every export has exactly the signature the header declares: each line
// coerces our definition to the bindgen declaration's function type.
const _: () = {
    type Status = oramg_status;
    let _: [unsafe extern "C" fn() -> u32; 2] = [bindings::oramg_version, oramg_version];
    let _: [unsafe extern "C" fn() -> u32; 2] = [bindings::oramg_abi_version, oramg_abi_version];
    let _: [unsafe extern "C" fn(u32) -> Status; 2] = [bindings::oramg_init, oramg_init];
    let _: [unsafe extern "C" fn(Status) -> *const std::ffi::c_char; 2] =
        [bindings::oramg_status_str, oramg_status_str];
    let _: [unsafe extern "C" fn() -> usize; 2] = [bindings::oramg_needed_size, oramg_needed_size];
    let _: [unsafe extern "C" fn(Status, *mut std::ffi::c_char, usize, *mut usize) -> Status; 2] =
        [bindings::oramg_error_message, oramg_error_message];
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Declares this library's ABI, as a program does at start-up (never
    /// another here: that refuses every later call of the process, which
    /// `tests/c/abi.c` shows in a process of its own).
    fn declare_abi() {
        assert_eq!(oramg_init(ORAMG_ABI_VERSION), ORAMG_OK);
    }

    /// The last error's message of this thread.
    fn message(status: oramg_status) -> String {
        let mut buf = vec![0u8; 512];
        let mut n = 0usize;
        // SAFETY: buf is 512 writable bytes, n writable.
        unsafe { crate::error::oramg_error_message(status, buf.as_mut_ptr().cast(), 512, &mut n) };
        String::from_utf8_lossy(&buf[..n.min(511)]).into_owned()
    }

    /// A counting allocator for this crate's tests: allocations on this
    /// thread (the const thread-local never allocates itself).
    struct Counting;

    thread_local! {
        static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    }

    // SAFETY: defers every call to the system allocator unchanged.
    unsafe impl std::alloc::GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
            ALLOCATIONS.with(|c| c.set(c.get() + 1));
            // SAFETY: same contract as our caller's.
            unsafe { std::alloc::System.alloc(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
            // SAFETY: same contract as our caller's.
            unsafe { std::alloc::System.dealloc(ptr, layout) }
        }
        unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, n: usize) -> *mut u8 {
            ALLOCATIONS.with(|c| c.set(c.get() + 1));
            // SAFETY: same contract as our caller's.
            unsafe { std::alloc::System.realloc(ptr, layout, n) }
        }
    }

    #[global_allocator]
    static GLOBAL: Counting = Counting;

    /// A begin whose memory overlaps a plan in use — 16 bytes into it, or
    /// ending inside its tables — is refused (issue 35: the lock matched
    /// exact addresses, and the mesher then panicked on rewritten
    /// tables); 64 plans in use at once take no allocation (the table is
    /// fixed), and one past [`MAX_PLANS_IN_USE`] is refused.
    #[test]
    fn overlapping_begins_are_refused_and_plans_in_use_allocate_nothing() {
        declare_abi();
        let (mut elevation, mut motor) = ([0.0f64; 16], [0.0f64; 2]);
        let mut rig = std::mem::MaybeUninit::<oramg_rig>::zeroed();
        let mut bytes = 0usize;
        // SAFETY: tables of 16 and 2 values, writable outputs; the rig
        // points into them, and they outlive it.
        unsafe {
            assert_eq!(
                oramg_thesis_rig(
                    16,
                    256,
                    2,
                    33.537,
                    elevation.as_mut_ptr(),
                    motor.as_mut_ptr(),
                    rig.as_mut_ptr()
                ),
                ORAMG_OK
            );
            assert_eq!(oramg_plan_bytes(rig.as_ptr(), &mut bytes), ORAMG_OK);
        }
        let stride = bytes.div_ceil(ALIGN) * ALIGN;
        let plans = MAX_PLANS_IN_USE + 1;
        let words = (stride * (plans + 2)).div_ceil(8) + ALIGN / 8;
        let mut memory = vec![0u64; words];
        let at = memory.as_mut_ptr() as usize;
        let base = at.div_ceil(ALIGN) * ALIGN;
        let mut handles = Vec::with_capacity(plans);
        // SAFETY: every block is aligned with `bytes` bytes in `memory`.
        unsafe {
            for k in 0..plans {
                let mut plan: *mut oramg_plan = std::ptr::null_mut();
                let block = (base + k * stride) as *mut std::ffi::c_void;
                assert_eq!(
                    oramg_plan_begin(rig.as_ptr(), block, bytes, &mut plan),
                    ORAMG_OK
                );
                handles.push(plan);
            }
            let first = plan_object(handles[0]).ok().unwrap();
            for offset in [16usize, ALIGN, bytes / 2 / ALIGN * ALIGN] {
                let mut again: *mut oramg_plan = std::ptr::null_mut();
                let block = (base + offset) as *mut std::ffi::c_void;
                let s = oramg_plan_begin(rig.as_ptr(), block, bytes, &mut again);
                assert_eq!(s, ORAMG_E_STATE, "offset {offset}");
                assert!(message(s).contains("overlaps this one"), "{}", message(s));
            }
            drop(first);
            // MAX_PLANS_IN_USE in use at once: no allocation; one more refused.
            let mut uses: Vec<PlanHandle<'_>> = Vec::with_capacity(MAX_PLANS_IN_USE);
            let before = ALLOCATIONS.with(std::cell::Cell::get);
            for &p in &handles[..MAX_PLANS_IN_USE] {
                uses.push(plan_object(p).ok().unwrap());
            }
            let after = ALLOCATIONS.with(std::cell::Cell::get);
            let e = plan_object(handles[MAX_PLANS_IN_USE]).err().unwrap();
            assert_eq!(e.status, ORAMG_E_STATE);
            drop(uses);
            assert!(plan_object(handles[MAX_PLANS_IN_USE]).is_ok());
            assert_eq!(after, before, "taking the uses allocated");
        }
        assert!(!plan_in_use(base));
        drop(memory);
    }

    /// A plan's memory is not begun again while a call uses the plan in it
    /// (here one held by this test, as a mesher on another thread holds
    /// it), and a call is refused while the memory is being begun; once
    /// the use ends the begin goes through.
    #[test]
    fn a_plan_in_use_is_not_begun_again() {
        declare_abi();
        let (mut elevation, mut motor) = ([0.0f64; 16], [0.0f64; 2]);
        let mut rig = std::mem::MaybeUninit::<oramg_rig>::zeroed();
        let mut bytes = 0usize;
        // SAFETY: tables of 16 and 2 values, writable outputs.
        unsafe {
            assert_eq!(
                oramg_thesis_rig(
                    16,
                    256,
                    2,
                    33.537,
                    elevation.as_mut_ptr(),
                    motor.as_mut_ptr(),
                    rig.as_mut_ptr()
                ),
                ORAMG_OK
            );
            assert_eq!(oramg_plan_bytes(rig.as_ptr(), &mut bytes), ORAMG_OK);
        }
        let words = bytes.div_ceil(ALIGN) * ALIGN / 8 + ALIGN / 8;
        let mut memory = vec![0u64; words];
        let at = memory.as_mut_ptr() as usize;
        let base = (at.div_ceil(ALIGN) * ALIGN) as *mut std::ffi::c_void;
        let mut plan: *mut oramg_plan = std::ptr::null_mut();
        // SAFETY: `base` is aligned with `bytes` bytes after it in `memory`.
        unsafe {
            assert_eq!(
                oramg_plan_begin(rig.as_ptr(), base, bytes, &mut plan),
                ORAMG_OK
            );
            // A call in flight on the plan (another thread's frame mesh).
            let Ok(in_use) = plan_object(plan) else {
                panic!("the plan")
            };
            let mut again: *mut oramg_plan = std::ptr::null_mut();
            let s = oramg_plan_begin(rig.as_ptr(), base, bytes, &mut again);
            assert_eq!(s, ORAMG_E_STATE);
            assert!(
                message(s).contains("1 call(s) on other threads are using the plan"),
                "{}",
                message(s)
            );
            drop(in_use);
            // While it is being begun, a call is refused.
            let Ok(begin) = PlanBegin::take(base as usize, bytes) else {
                panic!("the begin hold")
            };
            let e = plan_object(plan).err().unwrap();
            assert_eq!(e.status, ORAMG_E_STATE);
            drop(begin);
            assert_eq!(
                oramg_plan_begin(rig.as_ptr(), base, bytes, &mut again),
                ORAMG_OK
            );
            assert!(plan_object(again).is_ok());
        }
        // Nothing is left in use.
        assert!(!plan_in_use(base as usize));
        drop(memory);
    }

    /// Size, alignment and each field's offset of a struct of the header.
    macro_rules! layout {
        ($t:ty; $($field:ident),+) => {
            (
                stringify!($t),
                std::mem::size_of::<$t>(),
                std::mem::align_of::<$t>(),
                vec![$((stringify!($field), std::mem::offset_of!($t, $field))),+],
            )
        };
    }

    /// The layout this ABI version names. If this test fails, the header's
    /// structs changed: raise `ORAMG_ABI_VERSION` in `oramg.h` (and say
    /// what changed beside it), regenerate the bindings and record the new
    /// layout here.
    #[test]
    fn the_abi_version_names_the_header_layout() {
        declare_abi();
        type Layout = (&'static str, usize, usize, Vec<(&'static str, usize)>);
        let layouts: Vec<Layout> = vec![
            layout!(oramg_rig; beams, columns, donuts, packet_profile, pixels_per_column,
                channel_offset, channel_stride, min_range_mm, max_range_mm,
                max_range_ratio_permille, reserved, beam_origin_offset_mm, max_seam_edge_deg,
                elevation_deg, azimuth_offset_deg, column_shift, motor_deg),
            layout!(oramg_mount; struct_size, seam_parallax_range_mm, reserved, rotation,
                lever_arm_mm),
            layout!(oramg_counts; points_total, points_removed, points_missing,
                points_out_of_range, vertices, triangles_coarse, triangles_seam,
                triangles_dropped_missing_vertex, triangles_dropped_discontinuity,
                packets_rejected, columns_placed, columns_dropped, packets_taken,
                packets_other_frame),
        ];
        let fingerprint: Vec<String> = layouts
            .iter()
            .map(|(name, size, align, fields)| {
                let fields: Vec<String> = fields.iter().map(|(f, o)| format!("{f}@{o}")).collect();
                format!("{name} {size}/{align}: {}", fields.join(" "))
            })
            .collect();
        // ABI 3 has ABI 2's layout; it made oramg_init required.
        let abi_3 = [
            "oramg_rig 96/8: beams@0 columns@4 donuts@8 packet_profile@12 pixels_per_column@16 \
             channel_offset@20 channel_stride@24 min_range_mm@28 max_range_mm@32 \
             max_range_ratio_permille@36 reserved@40 beam_origin_offset_mm@48 \
             max_seam_edge_deg@56 elevation_deg@64 azimuth_offset_deg@72 column_shift@80 \
             motor_deg@88",
            "oramg_mount 112/8: struct_size@0 seam_parallax_range_mm@4 reserved@8 \
             rotation@16 lever_arm_mm@88",
            "oramg_counts 56/4: points_total@0 points_removed@4 points_missing@8 \
             points_out_of_range@12 vertices@16 triangles_coarse@20 triangles_seam@24 \
             triangles_dropped_missing_vertex@28 triangles_dropped_discontinuity@32 \
             packets_rejected@36 columns_placed@40 columns_dropped@44 packets_taken@48 \
             packets_other_frame@52",
        ];
        assert_eq!(
            (ORAMG_ABI_VERSION, fingerprint),
            (3, abi_3.map(String::from).to_vec()),
            "the header's layout changed: raise ORAMG_ABI_VERSION"
        );
        assert_eq!(oramg_abi_version(), ORAMG_ABI_VERSION);
    }
    use oramg_core::error::{AngleTable, RigError};
    use oramg_core::packet::Profile;
    use oramg_core::rig::{MAX_BEAMS, MAX_COLUMNS, MIN_BEAMS, MIN_COLUMNS};

    #[test]
    fn header_grid_limits_are_the_cores() {
        declare_abi();
        assert_eq!(ORAMG_MIN_BEAMS as usize, MIN_BEAMS);
        assert_eq!(ORAMG_MAX_BEAMS as usize, MAX_BEAMS);
        assert_eq!(ORAMG_MIN_COLUMNS, MIN_COLUMNS);
        assert_eq!(ORAMG_MAX_COLUMNS, MAX_COLUMNS);
        assert_eq!(ORAMG_MAX_DONUTS as usize, MAX_DONUTS);
        assert_eq!(ORAMG_MAX_RANGE_MM, MAX_RANGE_MM);
        assert_eq!(ORAMG_COLUMNS_PER_PACKET as usize, COLUMNS_PER_PACKET);
        // Core has no constant for the fewest donuts: its checks are the
        // reference.
        let fewest = ORAMG_MIN_DONUTS;
        assert!(Rig::thesis(16, 1024, fewest, 30.0).is_ok());
        assert!(Rig::thesis(16, 1024, fewest - 1, 30.0).is_err());
        assert!(Rig::thesis(16, 1024, ORAMG_MAX_DONUTS + 1, 1.0).is_err());
    }

    #[test]
    fn header_packet_lengths_are_the_cores() {
        declare_abi();
        for pixels in [16usize, 32, 64, 128] {
            // The formulas the header states for each profile.
            assert_eq!(
                Profile::Legacy.layout().packet_bytes(pixels, 16),
                16 * (16 + 12 * pixels + 4)
            );
            assert_eq!(
                Profile::Rng19Rfl8Sig16Nir16
                    .layout()
                    .packet_bytes(pixels, 16),
                64 + 16 * (12 + 12 * pixels)
            );
            let stated = [
                (ORAMG_PROFILE_RNG15_RFL8_NIR8, 64 + 16 * (12 + 4 * pixels)),
                (
                    ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_DUAL,
                    64 + 16 * (12 + 16 * pixels),
                ),
                (
                    ORAMG_PROFILE_RNG15_RFL8_NIR8_DUAL,
                    64 + 16 * (12 + 8 * pixels),
                ),
                (
                    ORAMG_PROFILE_FUSA_RNG15_RFL8_NIR8_DUAL,
                    64 + 16 * (12 + 8 * pixels),
                ),
                (ORAMG_PROFILE_FIVE_WORD_PIXEL, 64 + 16 * (12 + 20 * pixels)),
                (
                    ORAMG_PROFILE_RNG15_RFL8_NIR8_ZONE16,
                    64 + 16 * (12 + 8 * pixels),
                ),
                (
                    ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_ZONE16,
                    64 + 16 * (12 + 12 * pixels),
                ),
                (ORAMG_PROFILE_RNG15_RFL8_WIN8, 64 + 16 * (12 + 4 * pixels)),
                (
                    ORAMG_PROFILE_RNG19_RFL8_SIG16_ZONE16_DUAL,
                    64 + 16 * (12 + 16 * pixels),
                ),
                (
                    ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16,
                    64 + 16 * (12 + 16 * pixels),
                ),
                (
                    ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16_DUAL,
                    64 + 16 * (12 + 20 * pixels),
                ),
            ];
            for (value, bytes) in stated {
                let profile = crate::rig::profile_of(value).unwrap();
                assert_eq!(
                    profile.layout().packet_bytes(pixels, 16),
                    bytes,
                    "{profile}"
                );
            }
        }
        // Every value maps to a distinct core profile; the next is refused.
        let all: Vec<Profile> = (0..=ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16_DUAL)
            .map(|v| crate::rig::profile_of(v).unwrap())
            .collect();
        assert_eq!(all, Profile::ALL);
        assert_eq!(
            crate::rig::profile_of(ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16_DUAL + 1),
            None
        );
    }

    #[test]
    fn every_rig_error_names_its_c_field() {
        declare_abi();
        let elevation = [10.0, -91.0];
        let fields = RigFields {
            prefix: "rig.",
            elevation: &elevation,
            azimuth: &[0.0, 200.0],
            motor: &[0.0, f64::NAN],
            beam_origin_offset_mm: -2.0,
            max_seam_edge_deg: 190.0,
            lever_arm_mm: [0.0, 1500.0, 0.0],
        };
        let cases = [
            (RigError::BeamsNotPowerOfTwo { beams: 12 }, "rig.beams: 12 "),
            (RigError::BeamsOutOfRange { beams: 4 }, "rig.beams: 4 "),
            (
                RigError::ColumnsNotPowerOfTwo { columns: 9 },
                "rig.columns: 9 ",
            ),
            (
                RigError::ColumnsOutOfRange { columns: 128 },
                "rig.columns: 128 ",
            ),
            (RigError::DonutsOutOfRange { donuts: 0 }, "rig.donuts: 0 "),
            (
                RigError::WrongCount {
                    table: AngleTable::ColumnShift,
                    expected: 16,
                    got: 3,
                },
                "rig.column_shift: 3 entries, 16 needed",
            ),
            (
                RigError::NonFiniteAngle {
                    table: AngleTable::Motor,
                    index: 1,
                },
                "rig.motor_deg[1]: NaN ",
            ),
            (
                RigError::MotorAngleOutOfRange { index: 1 },
                "rig.motor_deg[1]: NaN is outside ±720 degrees",
            ),
            (
                RigError::ElevationOutOfRange { index: 1 },
                "rig.elevation_deg[1]: -91 ",
            ),
            (
                RigError::ElevationNotMonotonic { index: 1 },
                "rig.elevation_deg[1]: -91 breaks the strict order of rig.elevation_deg[0] = 10",
            ),
            (
                RigError::AzimuthOffsetOutOfRange { index: 1 },
                "rig.azimuth_offset_deg[1]: 200 ",
            ),
            (
                RigError::ColumnShiftOutOfRange {
                    beam: 3,
                    shift: 999,
                },
                "rig.column_shift[3]: 999 ",
            ),
            (
                RigError::BeamOriginOffsetInvalid,
                "rig.beam_origin_offset_mm: -2 ",
            ),
            (
                RigError::RangeLimitsInvalid {
                    min_mm: 0,
                    max_mm: 10,
                },
                "rig.min_range_mm: 0 ",
            ),
            (
                RigError::RangeLimitsInvalid {
                    min_mm: 1,
                    max_mm: MAX_RANGE_MM + 1,
                },
                "rig.max_range_mm: 1048576 ",
            ),
            (
                RigError::RangeLimitsInvalid {
                    min_mm: 9,
                    max_mm: 8,
                },
                "rig.min_range_mm: 9 exceeds rig.max_range_mm (8)",
            ),
            (
                RigError::RangeRatioInvalid { permille: 5 },
                "rig.max_range_ratio_permille: 5 ",
            ),
            (
                RigError::SeamEdgeLimitInvalid,
                "rig.max_seam_edge_deg: 190 ",
            ),
            (
                RigError::MountingNotRotation,
                "mount.rotation: not a proper",
            ),
            (
                RigError::LeverArmInvalid { axis: 1 },
                "mount.lever_arm_mm[1]: 1500 is not a finite number within ±1000",
            ),
            (
                RigError::ParallaxRangeInvalid {
                    range_mm: MAX_RANGE_MM + 1,
                },
                "mount.seam_parallax_range_mm: 1048576 ",
            ),
        ];
        for (e, want) in cases {
            let f = rig_fail(e, &fields);
            assert_eq!(f.status, ORAMG_E_INVALID_RIG, "{e:?}");
            assert!(f.text().starts_with(want), "{e:?}: {:?}", f.text());
        }
        // An index past the table quotes no value rather than panicking.
        let f = rig_fail(RigError::ElevationOutOfRange { index: 7 }, &fields);
        assert!(
            f.text().starts_with("rig.elevation_deg[7]: ? "),
            "{}",
            f.text()
        );
    }
}
