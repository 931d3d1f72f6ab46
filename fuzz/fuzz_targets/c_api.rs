//! The C API through its exported functions: the fuzzer chooses a rig
//! (mounted through an `oramg_mount`, some of the time),
//! the sizes of every memory block (short, exact or long), and a sequence
//! of calls (packets of any donut, length and content, range images,
//! meshes with any capacities, resets, the plan begun again for another
//! rig, error messages). Every pointer handed over is a real allocation of
//! at least the size given, as the header requires. Invariants: each
//! status is one the header lists; after ORAMG_E_BUFFER_TOO_SMALL
//! oramg_needed_size() is more than what was given; a frame of a plan
//! begun again is refused; every packet pushed is counted once
//! (taken + rejected + other frame); meshes stay within the plan's limits.
#![no_main]

use std::alloc::{alloc_zeroed, dealloc, Layout};
use std::ffi::c_void;

use libfuzzer_sys::fuzz_target;
use oramg_ffi::*;

const ALIGN: usize = 16;
const OK: u32 = 0;
const E_NULL: u32 = 1001;
const E_TOO_SMALL: u32 = 1002;
const E_BAD_PACKET: u32 = 1005;
const E_BAD_RANGE: u32 = 1006;
const E_BAD_ARGUMENT: u32 = 1007;
const E_STATE: u32 = 1008;
const E_FINE_MESH: u32 = 1009;
const E_PANIC: u32 = 1099;

/// An ORAMG_ALIGN-aligned, zeroed block, freed on drop.
struct Block {
    ptr: *mut u8,
    layout: Layout,
}

impl Block {
    fn new(bytes: usize) -> Block {
        let layout = Layout::from_size_align(bytes.max(1), ALIGN).unwrap();
        // SAFETY: the layout has a nonzero size.
        let ptr = unsafe { alloc_zeroed(layout) };
        assert!(!ptr.is_null());
        Block { ptr, layout }
    }
    fn void(&self) -> *mut c_void {
        self.ptr.cast()
    }
}

impl Drop for Block {
    fn drop(&mut self) {
        // SAFETY: allocated with this layout in `new`.
        unsafe { dealloc(self.ptr, self.layout) };
    }
}

struct Input<'a>(&'a [u8]);

impl Input<'_> {
    fn byte(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        b
    }
    fn u16(&mut self) -> u16 {
        u16::from(self.byte()) | u16::from(self.byte()) << 8
    }
    /// `exact` most often; else a little short or long.
    fn size(&mut self, exact: usize) -> usize {
        match self.byte() {
            0..=199 => exact,
            200..=227 => exact.saturating_sub(1 + usize::from(self.byte())),
            228..=239 => exact + usize::from(self.byte()),
            240..=247 => 0,
            _ => exact / 2,
        }
    }
}

/// After a failing call: the status is a listed one, and a too-small
/// buffer says what it needs.
fn check_status(s: u32, given: usize) {
    assert_ne!(s, E_PANIC, "a panic reached the boundary");
    assert!(s == OK || (1001..=1012).contains(&s), "unknown status {s}");
    if s == E_TOO_SMALL {
        let needed = oramg_needed_size();
        assert!(
            needed > given,
            "needed {needed} after {given} was too small"
        );
    }
    let mut buf = [0 as std::ffi::c_char; 256];
    let mut written = 0usize;
    // SAFETY: buf is 256 bytes, written a valid out-pointer.
    let m = unsafe { oramg_error_message(s, buf.as_mut_ptr(), buf.len(), &mut written) };
    assert!(m == OK && written < 256);
}

struct Plan {
    memory: Block,
    _seams: Option<Block>,
    plan: *mut c_void,
    finished: bool,
}

/// Builds a plan of a thesis rig chosen by `input` into a block of the
/// chosen size; None when the rig or the sizes are refused (checked).
fn plan(input: &mut Input<'_>, memory: Option<Block>) -> Option<Plan> {
    let beams = [8u32, 16, 32, 9][usize::from(input.byte()) % 4];
    let columns = [256u32, 512, 1024, 100][usize::from(input.byte()) % 4];
    let donuts = 1 + u32::from(input.byte()) % 4;
    let step = f64::from(input.u16()) / 100.0;
    let mut elevation = [0f64; 128];
    let mut motor = [0f64; 64];
    let mut rig = std::mem::MaybeUninit::<oramg_rig>::zeroed();
    // SAFETY: storages of ORAMG_MAX_BEAMS / ORAMG_MAX_DONUTS entries, rig
    // writable.
    let s = unsafe {
        oramg_thesis_rig(
            beams,
            columns,
            donuts,
            step,
            elevation.as_mut_ptr(),
            motor.as_mut_ptr(),
            rig.as_mut_ptr(),
        )
    };
    check_status(s, 0);
    if s != OK {
        return None;
    }
    // SAFETY: written on success.
    let mut rig = unsafe { rig.assume_init() };
    rig.packet_profile = u32::from(input.byte() & 1);
    if input.byte() & 1 == 1 {
        rig.min_range_mm = u32::from(input.u16());
        rig.max_range_mm = u32::from(input.u16()) << 4;
    }
    // A mount, some of the time: a lever arm in and out of range, the
    // thesis rotation as zeros or as rows or a matrix that is none, any
    // parallax range, now and then the wrong struct size.
    let mount = (input.byte() & 1 == 1).then(|| {
        let mut m = oramg_mount {
            struct_size: if input.byte() % 8 == 0 {
                8
            } else {
                std::mem::size_of::<oramg_mount>() as u32
            },
            seam_parallax_range_mm: u32::from(input.u16()) << 5,
            ..oramg_mount::default()
        };
        for a in 0..3 {
            m.lever_arm_mm[a] = (f64::from(input.u16()) - 32768.0) / 16.0;
        }
        match input.byte() % 3 {
            0 => {}
            1 => m.rotation = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]],
            _ => m.rotation[0][0] = f64::from(input.byte()),
        }
        m
    });
    let mut bytes = 0usize;
    // SAFETY: valid rig, mount and out-pointer.
    let s = unsafe {
        match &mount {
            Some(m) => oramg_plan_bytes_mounted(&rig, m, &mut bytes),
            None => oramg_plan_bytes(&rig, &mut bytes),
        }
    };
    check_status(s, 0);
    if s != OK {
        return None;
    }
    let memory = memory
        .filter(|m| m.layout.size() >= bytes)
        .unwrap_or_else(|| Block::new(bytes + 64));
    let given = input.size(bytes).min(memory.layout.size());
    let mut plan: *mut c_void = std::ptr::null_mut();
    // SAFETY: memory holds at least `given` bytes.
    let s = unsafe {
        let out = (&mut plan as *mut *mut c_void).cast();
        match &mount {
            Some(m) => oramg_plan_begin_mounted(&rig, m, memory.void(), given, out),
            None => oramg_plan_begin(&rig, memory.void(), given, out),
        }
    };
    check_status(s, given);
    if s != OK {
        return None;
    }
    let (mut scratch_bytes, mut seam_bytes) = (0usize, 0usize);
    // SAFETY: a plan handle, valid out-pointers.
    let s = unsafe { oramg_plan_fine_bytes(plan.cast(), &mut scratch_bytes, &mut seam_bytes) };
    assert_eq!(s, OK);
    let mut seams = None;
    let mut finished = false;
    for _ in 0..2 {
        let (sg, mg) = (input.size(scratch_bytes), input.size(seam_bytes));
        let (scratch, seam_block) = (
            Block::new(sg.max(scratch_bytes)),
            Block::new(mg.max(seam_bytes)),
        );
        // SAFETY: both blocks hold at least the sizes given.
        let s =
            unsafe { oramg_plan_finish(plan.cast(), scratch.void(), sg, seam_block.void(), mg) };
        check_status(s, if sg < scratch_bytes { sg } else { mg });
        if s == E_TOO_SMALL {
            let needed = oramg_needed_size();
            assert!(needed == scratch_bytes || needed == seam_bytes);
            continue;
        }
        assert!(s == OK || s == E_FINE_MESH, "finish: {s}");
        finished = s == OK;
        seams = Some(seam_block);
        break;
    }
    Some(Plan {
        memory,
        _seams: seams,
        plan,
        finished,
    })
}

fuzz_target!(|data: &[u8]| {
    // The ABI declared as every program does first (idempotent); this
    // target is built with the library, so its ABI is the library's.
    assert_eq!(oramg_init(oramg_abi_version()), 0);
    let mut input = Input(data);
    let Some(mut p) = plan(&mut input, None) else {
        return;
    };
    if !p.finished {
        let mut bytes = 0usize;
        // SAFETY: a plan handle.
        let s = unsafe { oramg_frame_bytes(p.plan.cast(), &mut bytes) };
        assert_eq!(s, E_STATE, "an unfinished plan has no frames");
        return;
    }
    let mut frame_bytes = 0usize;
    // SAFETY: a finished plan handle.
    assert_eq!(
        unsafe { oramg_frame_bytes(p.plan.cast(), &mut frame_bytes) },
        OK
    );
    let frame_memory = Block::new(frame_bytes);
    let given = input.size(frame_bytes).min(frame_bytes);
    let mut frame: *mut c_void = std::ptr::null_mut();
    // SAFETY: the block holds `given` bytes.
    let s = unsafe {
        oramg_frame_init(
            p.plan.cast(),
            frame_memory.void(),
            given,
            (&mut frame as *mut *mut c_void).cast(),
        )
    };
    check_status(s, given);
    if s != OK {
        return;
    }
    let (mut max_v, mut max_t) = (0u32, 0u32);
    // SAFETY: a finished plan handle.
    assert_eq!(
        unsafe { oramg_mesh_limits(p.plan.cast(), &mut max_v, &mut max_t) },
        OK
    );
    let mut vertices = vec![0f32; 3 * max_v as usize + 3];
    let mut triangles = vec![0u32; 3 * max_t as usize + 3];
    let mut ranges = vec![0u32; 1024 * 32 * 4];
    let mut packet = vec![0u8; 64 + 16 * (16 + 12 * 32 + 4) + 8];
    let mut pushed = 0u32;
    let mut stale = false;
    for _ in 0..64 {
        if input.0.is_empty() {
            break;
        }
        let op = input.byte() % 8;
        let donut = u32::from(input.byte() % 5);
        match op {
            0..=2 => {
                let len = usize::from(input.u16()) % packet.len();
                let fill = input.0.len().min(len);
                packet[..fill].copy_from_slice(&input.0[..fill]);
                input.0 = &input.0[fill..];
                // SAFETY: the packet buffer holds at least `len` bytes.
                let s =
                    unsafe { oramg_frame_push_packet(frame.cast(), donut, packet.as_ptr(), len) };
                check_status(s, 0);
                if stale {
                    assert_eq!(s, E_STATE);
                } else if s != E_BAD_ARGUMENT {
                    assert!(s == OK || s == E_BAD_PACKET || s == E_STATE, "push: {s}");
                    pushed += 1;
                }
            }
            3 => {
                let count = (usize::from(input.u16()) * 2).min(ranges.len());
                for r in ranges.iter_mut().take(count) {
                    *r = u32::from(input.u16()) << (input.byte() % 6);
                }
                // SAFETY: `count` ranges.
                let s =
                    unsafe { oramg_frame_set_ranges(frame.cast(), donut, ranges.as_ptr(), count) };
                check_status(s, 0);
                assert!(
                    s == OK || s == E_BAD_ARGUMENT || s == E_BAD_RANGE || (stale && s == E_STATE),
                    "set_ranges: {s}"
                );
            }
            4 | 5 => {
                let vc = input.size(max_v as usize).min(vertices.len() / 3);
                let tc = input.size(max_t as usize).min(triangles.len() / 3);
                let mut counts = std::mem::MaybeUninit::<oramg_counts>::zeroed();
                // SAFETY: capacities within the vectors; counts writable.
                let s = unsafe {
                    oramg_frame_mesh(
                        frame.cast(),
                        vertices.as_mut_ptr(),
                        vc,
                        triangles.as_mut_ptr(),
                        tc,
                        counts.as_mut_ptr(),
                    )
                };
                check_status(s, if vc < max_v as usize { vc } else { tc });
                if stale {
                    assert_eq!(s, E_STATE);
                    continue;
                }
                if s == OK {
                    // SAFETY: written on success.
                    let c = unsafe { counts.assume_init() };
                    assert_eq!(
                        c.packets_taken + c.packets_rejected + c.packets_other_frame,
                        pushed,
                        "{c:?}"
                    );
                    assert_eq!(c.columns_placed + c.columns_dropped, 16 * c.packets_taken);
                    assert!(c.vertices <= max_v);
                    assert!(c.triangles_coarse + c.triangles_seam <= max_t);
                    let nt = (c.triangles_coarse + c.triangles_seam) as usize;
                    assert!(triangles[..3 * nt].iter().all(|&i| i < c.vertices));
                    assert!(vertices[..3 * c.vertices as usize]
                        .iter()
                        .all(|x| x.is_finite()));
                } else {
                    assert!(s == E_TOO_SMALL, "mesh: {s}");
                }
            }
            6 => {
                // SAFETY: a frame handle.
                let s = unsafe { oramg_frame_reset(frame.cast()) };
                assert_eq!(s, if stale { E_STATE } else { OK });
                pushed = 0;
            }
            _ => {
                // The plan's memory begun again, perhaps for a bigger rig:
                // the frame must be refused from now on.
                let memory = std::mem::replace(&mut p.memory, Block::new(1));
                match plan(&mut input, Some(memory)) {
                    // Begun in the same memory: the frame is of an earlier
                    // generation of it now.
                    Some(again) if again.plan == p.plan => {
                        stale = true;
                        p = again;
                    }
                    // Refused, or built elsewhere (the old plan memory was
                    // given back): the frame's plan is gone, stop here.
                    _ => return,
                }
            }
        }
    }
    let null: *mut c_void = std::ptr::null_mut();
    // SAFETY: NULL is refused, never dereferenced.
    assert_eq!(unsafe { oramg_frame_reset(null.cast()) }, E_NULL);
});
