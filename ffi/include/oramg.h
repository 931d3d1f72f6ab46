/*
 * oramg.h — C API of oramg (Overlap Removing and Mesh Generation).
 *
 * Turns the scans of a 360° LiDAR turned by a motor (one "donut" per motor
 * position) into one overlap-free triangle mesh.
 *
 * Memory: the library allocates nothing. The caller asks for sizes first,
 * then hands over memory (aligned to ORAMG_ALIGN bytes) that must stay valid
 * and unmoved for as long as the object built in it is used:
 *
 *   1. oramg_plan_bytes()       → plan memory;  oramg_plan_begin()
 *   2. oramg_plan_fine_bytes()  → seam memory (kept) and scratch (temporary);
 *      oramg_plan_finish()      — the plan is complete, scratch may be reused
 *   3. oramg_frame_bytes()      → frame memory; oramg_frame_init()
 *   4. per frame: oramg_frame_push_packet() (or oramg_frame_set_ranges()) for
 *      each donut, then oramg_frame_mesh() into the caller's vertex and
 *      triangle arrays (sizes from oramg_mesh_limits()); oramg_frame_reset()
 *      starts the next frame. No call allocates, so frames run in a loop
 *      without touching the heap — on any number of threads: the plans in
 *      use are kept in a fixed table of 128 (a call that would be the
 *      129th plan in use at once gets ORAMG_E_STATE). Plan memories must not
 *      overlap: a begin on memory that overlaps a plan in use (anywhere in
 *      it) is refused with ORAMG_E_STATE.
 *
 * Start-up: call oramg_init(ORAMG_ABI_VERSION) once before anything else.
 * The library checks there that the program was compiled against a header
 * of its own ABI; until it has (and for ever after another ABI was
 * declared) every call but the version, status and message queries is
 * refused with ORAMG_E_ABI and writes nothing.
 *
 * Errors: every function that can fail returns an oramg_status (a
 * uint32_t); ORAMG_OK is 0, errors are numbered from 1001 so they never
 * collide with errno values. Each function's comment lists the statuses it
 * can return and what its out-parameters hold after a failure.
 * oramg_error_message() turns a status into text that says exactly what
 * was wrong (which call, which field of the rig and which index, which
 * buffer and the size it needs); after ORAMG_E_BUFFER_TOO_SMALL,
 * oramg_needed_size() also tells the size required. Both are per thread and
 * allocate nothing. No panic crosses this boundary (ORAMG_E_PANIC reports
 * one; please file it).
 *
 * Pointers: inputs and out-parameters need only the alignment C gives their
 * type; memory blocks need ORAMG_ALIGN, output arrays alignof(float) /
 * alignof(uint32_t) (checked: ORAMG_E_MISALIGNED). Out-parameters are
 * written only on success unless a function says otherwise.
 *
 * GPU: with the CUDA backend built in (cargo feature `cuda`), a finished
 * plan can also be executed on the GPU: oramg_gpu_create() uploads it once;
 * per frame, oramg_gpu_submit_donut() uploads each donut as soon as its
 * packets are in (streaming), and oramg_gpu_mesh() returns the mesh,
 * byte-identical to oramg_frame_mesh(). The GPU object is the one thing the
 * library allocates itself (host and device memory, at creation only);
 * oramg_gpu_destroy() frees it. Without the backend these calls return
 * ORAMG_E_GPU_UNAVAILABLE.
 *
 * Threads: a plan is read-only once finished and may be shared by any
 * number of threads, each with its own frame. A frame must be used by one
 * thread at a time. oramg_needed_size() and oramg_error_message() are per
 * thread.
 */
#ifndef ORAMG_H
#define ORAMG_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A program that defines ORAMG_ABI_VERSION itself before this header (the
 * ABI it was written for) does not compile against a header of another
 * ABI: its structs' layouts differ (a version-1 program's oramg_rig is 8
 * bytes shorter than oramg_thesis_rig writes). */
#if defined(ORAMG_ABI_VERSION) && ORAMG_ABI_VERSION != 3u
#error "oramg.h: this program was written for another ORAMG_ABI_VERSION than this header's (3): the structs' layouts differ"
#endif
#undef ORAMG_ABI_VERSION

/** The ABI of this header: the layout of every struct it declares and the
 *  signature of every function. Raised on every change to either, so that
 *  a library built for another layout refuses the program:
 *  oramg_init(ORAMG_ABI_VERSION) at start-up declares it, and a program
 *  that does not call it (as every program of an earlier ABI) is refused
 *  at its first call. 2: oramg_rig with packet_profile and reserved,
 *  oramg_counts with packets_taken and packets_other_frame. 3: oramg_init
 *  required. */
#define ORAMG_ABI_VERSION 3u

/** Version of this header (and of the library it belongs to). */
#define ORAMG_VERSION_MAJOR 0
#define ORAMG_VERSION_MINOR 1
#define ORAMG_VERSION_PATCH 0

/** Alignment, in bytes, of every memory block passed to the library (plan,
 *  seam, scratch and frame memory). Output arrays need less: see
 *  oramg_frame_mesh(). */
#define ORAMG_ALIGN 16

/* --- Grid limits (the same numbers the library checks; a rig outside them
 *     is ORAMG_E_INVALID_RIG). --- */
/** Fewest beams per column (beams must also be a power of two). */
#define ORAMG_MIN_BEAMS 8u
/** Most beams per column. */
#define ORAMG_MAX_BEAMS 128u
/** Fewest columns per donut (columns must also be a power of two). */
#define ORAMG_MIN_COLUMNS 256u
/** Most columns per donut. */
#define ORAMG_MAX_COLUMNS 8192u
/** Fewest donuts (motor positions) per frame. */
#define ORAMG_MIN_DONUTS 1u
/** Most donuts (motor positions) per frame. */
#define ORAMG_MAX_DONUTS 64u
/** Largest range, mm: the sensor's range field has 20 bits. */
#define ORAMG_MAX_RANGE_MM 1048575u
/** Column blocks in every lidar packet, in every profile. */
#define ORAMG_COLUMNS_PER_PACKET 16u

/* --- Lidar packet profiles (oramg_rig.packet_profile). --- */
/** Ouster's legacy packets: 16 columns of a 16-byte header, 12-byte pixels
 *  and a 4-byte status; 16 * (16 + 12 * pixels + 4) bytes. The default
 *  (0). */
#define ORAMG_PROFILE_LEGACY 0u
/** Ouster's RNG19_RFL8_SIG16_NIR16 (firmware 2.x and later): a 32-byte
 *  packet header (frame_id at byte 2) and a 32-byte footer around 16
 *  columns of a 12-byte header (status bit 0 = valid) and 12-byte pixels
 *  (19-bit range); 64 + 16 * (12 + 12 * pixels) bytes. */
#define ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16 1u
/** Ouster's RNG15_RFL8_NIR8 (low bandwidth, firmware 2.x and later): the
 *  RNG19 packet header, footer and column header, 4-byte pixels (range: 15
 *  bits in units of 8 mm); 64 + 16 * (12 + 4 * pixels) bytes. The packet
 *  CRC is not checked. */
#define ORAMG_PROFILE_RNG15_RFL8_NIR8 2u
/** Ouster's RNG19_RFL8_SIG16_NIR16_DUAL (two returns): 16-byte pixels;
 *  64 + 16 * (12 + 16 * pixels) bytes. The first return is meshed. */
#define ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_DUAL 3u
/** Ouster's RNG15_RFL8_NIR8_DUAL (two returns, low bandwidth): 8-byte
 *  pixels; 64 + 16 * (12 + 8 * pixels) bytes. The first return is
 *  meshed. */
#define ORAMG_PROFILE_RNG15_RFL8_NIR8_DUAL 4u
/** Ouster's FUSA_RNG15_RFL8_NIR8_DUAL (firmware 3.x FUSA header: frame_id
 *  at byte 4): 8-byte pixels; 64 + 16 * (12 + 8 * pixels) bytes. The first
 *  return is meshed. */
#define ORAMG_PROFILE_FUSA_RNG15_RFL8_NIR8_DUAL 5u
/** Ouster's FIVE_WORD_PIXEL (two returns in 20-byte pixels);
 *  64 + 16 * (12 + 20 * pixels) bytes. The first return is meshed. */
#define ORAMG_PROFILE_FIVE_WORD_PIXEL 6u
/** Ouster's RNG15_RFL8_NIR8_ZONE16 (RNG15 with a zone mask, 8-byte
 *  pixels); 64 + 16 * (12 + 8 * pixels) bytes. */
#define ORAMG_PROFILE_RNG15_RFL8_NIR8_ZONE16 7u
/** Ouster's RNG19_RFL8_SIG16_NIR16_ZONE16 (RNG19 with a zone mask,
 *  12-byte pixels); 64 + 16 * (12 + 12 * pixels) bytes. */
#define ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_ZONE16 8u
/** Ouster's RNG15_RFL8_WIN8 (4-byte pixels, no near-infrared);
 *  64 + 16 * (12 + 4 * pixels) bytes. */
#define ORAMG_PROFILE_RNG15_RFL8_WIN8 9u
/** Ouster's RNG19_RFL8_SIG16_ZONE16_DUAL (two returns, 16-byte pixels);
 *  64 + 16 * (12 + 16 * pixels) bytes. The first return is meshed. */
#define ORAMG_PROFILE_RNG19_RFL8_SIG16_ZONE16_DUAL 10u
/** Ouster's RNG19_RFL8_SIG16_NIR16_RGB16 (16-byte pixels with colour, not
 *  read); 64 + 16 * (12 + 16 * pixels) bytes. */
#define ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16 11u
/** Ouster's RNG19_RFL8_SIG16_NIR16_RGB16_DUAL (two returns, 20-byte pixels
 *  with colour); 64 + 16 * (12 + 20 * pixels) bytes. The first return is
 *  meshed. The last profile value. */
#define ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16_DUAL 12u

/**
 * Status of every call that can fail: ORAMG_OK (0) or one of the error
 * codes below, numbered from 1001 so they never collide with errno values.
 * A fixed 32-bit type, not an enum (whose size the compiler picks), so the
 * ABI does not depend on compiler flags.
 */
typedef uint32_t oramg_status;

/** Success. */
#define ORAMG_OK 0u
/** A required pointer argument is NULL. */
#define ORAMG_E_NULL 1001u
/** A buffer is too small; oramg_needed_size() tells the size needed (bytes
 *  for memory blocks, vertices or triangles for mesh arrays), and
 *  oramg_error_message() names the buffer. */
#define ORAMG_E_BUFFER_TOO_SMALL 1002u
/** The rig description is invalid (counts, angles, limits, packet format);
 *  oramg_error_message() names the field and the index, see oramg_rig. */
#define ORAMG_E_INVALID_RIG 1003u
/** A memory block, handle or output array is not aligned as required. */
#define ORAMG_E_MISALIGNED 1004u
/** A lidar packet has the wrong length for the plan's packet format. */
#define ORAMG_E_BAD_PACKET 1005u
/** A range exceeds ORAMG_MAX_RANGE_MM (the sensor's 20-bit field). */
#define ORAMG_E_BAD_RANGE 1006u
/** An argument is out of range (e.g. a donut index or a count). */
#define ORAMG_E_BAD_ARGUMENT 1007u
/** The object is not in the state this call needs (e.g. an unfinished
 *  plan, memory that does not hold an oramg object, or a packet of another
 *  frame while one is being assembled). */
#define ORAMG_E_STATE 1008u
/** The fine mesh (seam stitching) could not be built for this rig. */
#define ORAMG_E_FINE_MESH 1009u
/** This liboramg was built without the CUDA backend. */
#define ORAMG_E_GPU_UNAVAILABLE 1010u
/** A CUDA call failed (no driver, no GPU, out of device memory...);
 *  oramg_error_message() (or oramg_gpu_last_error()) tells which and why. */
#define ORAMG_E_GPU 1011u
/** A field marked "reserved, set to 0" is not 0 (e.g. a caller built for
 *  a newer header); oramg_error_message() names it. */
#define ORAMG_E_RESERVED 1012u
/** oramg_init(ORAMG_ABI_VERSION) has not been called, or a program
 *  declared another ABI than the library's: the structs' layouts may
 *  differ, so nothing is read or written (see oramg_init). */
#define ORAMG_E_ABI 1013u
/** The library panicked (a bug: please report it, with the message from
 *  oramg_error_message()). The objects the call was given are then in an
 *  unspecified state; nothing else was changed. */
#define ORAMG_E_PANIC 1099u

/** Bytes of a buffer that always holds the whole text of
 *  oramg_error_message(), terminating NUL included. */
#define ORAMG_MESSAGE_BYTES 256u

/**
 * Description of a rig: one LiDAR on a motor. All angles in degrees.
 *
 * The library copies what it needs: the tables may be changed or freed as
 * soon as oramg_plan_bytes() or oramg_plan_begin() returns (no plan keeps a
 * pointer to them). The struct and its tables need no particular
 * alignment beyond what C gives them.
 *
 * A rig that fails a check gives ORAMG_E_INVALID_RIG (ORAMG_E_RESERVED for
 * a reserved field, ORAMG_E_NULL for a required table that is NULL), and
 * oramg_error_message() names the first bad field, with the index of the
 * entry in its table, the value and the rule, for example
 * "rig.elevation_deg[5]: -91 is not strictly inside (-90, 90)". The checks,
 * in order: reserved[i] == 0; packet_profile is a known profile; beams in
 * 1..ORAMG_MAX_BEAMS and donuts within the grid limits (the tables' lengths);
 * elevation_deg and motor_deg not NULL; beams and columns powers of two
 * within the grid limits; every elevation_deg[i], azimuth_offset_deg[i],
 * motor_deg[i] finite; elevation_deg[i] strictly inside (-90, 90) and strictly
 * monotonic (the message names the first entry that breaks the order);
 * azimuth_offset_deg[i] in [-180, 180]; |column_shift[i]| < columns;
 * beam_origin_offset_mm in [0, 1000); 1 <= min_range_mm <= max_range_mm <=
 * ORAMG_MAX_RANGE_MM; max_range_ratio_permille 0 or >= 1000;
 * max_seam_edge_deg in (0, 180]; pixels_per_column 16, 32, 64 or 128;
 * channel_offset + channel_stride * (beams - 1) < pixels_per_column.
 */
typedef struct oramg_rig {
    /** Beams per column: a power of two in ORAMG_MIN_BEAMS..ORAMG_MAX_BEAMS. */
    uint32_t beams;
    /** Columns per donut: a power of two in
     *  ORAMG_MIN_COLUMNS..ORAMG_MAX_COLUMNS. */
    uint32_t columns;
    /** Donuts (motor positions): ORAMG_MIN_DONUTS..ORAMG_MAX_DONUTS. */
    uint32_t donuts;
    /** Format of the packets oramg_frame_push_packet() takes:
     *  one of the ORAMG_PROFILE_* values (0..=12; 0 = legacy). */
    uint32_t packet_profile;
    /** Pixels per column in the lidar packets (16, 32, 64 or 128); 0 means
     *  `beams`. */
    uint32_t pixels_per_column;
    /** Beam b is packet pixel channel_offset + channel_stride * b; a stride
     *  of 0 means 1 (16-beam units with old 64-channel firmware: 3 and 4). */
    uint32_t channel_offset;
    /** See channel_offset. */
    uint32_t channel_stride;
    /** Smallest valid range, mm (at least 1). */
    uint32_t min_range_mm;
    /** Largest valid range, mm (at most ORAMG_MAX_RANGE_MM). */
    uint32_t max_range_mm;
    /** Depth-discontinuity test: drop a triangle whose largest range exceeds
     *  its smallest by more than this factor, in thousandths (1500 = 1.5);
     *  0 turns the test off. */
    uint32_t max_range_ratio_permille;
    /** Reserved, set to 0 (checked: ORAMG_E_RESERVED). */
    uint32_t reserved[2];
    /** Lidar origin to beam origin, mm (12.163 on gen1 OS1 units). */
    double beam_origin_offset_mm;
    /** Seam triangles with a longer edge (degrees) are left out. */
    double max_seam_edge_deg;
    /** Elevation of every beam (`beams` values), strictly monotonic. */
    const double *elevation_deg;
    /** Azimuth offset of every beam (`beams` values), or NULL for zeros. */
    const double *azimuth_offset_deg;
    /** Destaggering shift of every beam in columns (`beams` values), or NULL
     *  for zeros (Ouster's pixel_shift_by_row). */
    const int32_t *column_shift;
    /** Motor angle of every donut (`donuts` values). */
    const double *motor_deg;
} oramg_rig;

/** Largest lever-arm component, mm (oramg_mount::lever_arm_mm). */
#define ORAMG_MAX_LEVER_ARM_MM 1000.0

/**
 * Where the sensor sits on the motor, for oramg_plan_bytes_mounted() and
 * oramg_plan_begin_mounted() (oramg_plan_bytes() and oramg_plan_begin()
 * take the thesis mounting without a lever arm). A struct of its own, so
 * that oramg_rig keeps its layout; `struct_size` lets later versions
 * append fields.
 *
 * Points are placed at `Rz(motor_deg[k]) * (lever_arm_mm + rotation * p)`
 * for a point `p` of the sensor frame: the plan's origin table holds the
 * lever arm, so it costs nothing per frame. Overlap removal stays
 * direction-based about the motor axis; with a lever arm each earlier
 * donut's band is widened by the parallax at `seam_parallax_range_mm`, and
 * the seams are triangulated where the points lie at that range.
 *
 * Checked, in order (ORAMG_E_BAD_ARGUMENT for struct_size, ORAMG_E_RESERVED
 * for reserved words, else ORAMG_E_INVALID_RIG; the message names the
 * field, e.g. "mount.lever_arm_mm[2]: 1500 is not a finite number within
 * ±1000"): struct_size == sizeof(oramg_mount); reserved[i] == 0; every
 * lever_arm_mm[i] finite and within ±ORAMG_MAX_LEVER_ARM_MM;
 * seam_parallax_range_mm 0 (5000 mm) or in 1..ORAMG_MAX_RANGE_MM; rotation
 * all zeros (the thesis mounting) or a proper rotation (orthonormal,
 * determinant +1, to 1e-9).
 */
typedef struct oramg_mount {
    /** sizeof(oramg_mount). */
    uint32_t struct_size;
    /** Nearest range the seams are planned for with a lever arm, mm (from
     *  it on no seam triangle folds over for the parallax); 0 for 5000. */
    uint32_t seam_parallax_range_mm;
    /** Reserved, set to 0 (checked: ORAMG_E_RESERVED). */
    uint32_t reserved[2];
    /** Rotation from the sensor frame into the motor frame, row-major
     *  (motor = rotation * sensor); all zeros for the thesis mounting
     *  (X -> -Z, Y -> Y, Z -> X: the sensor spins about the horizontal X
     *  axis of the motor frame). */
    double rotation[3][3];
    /** The sensor frame's origin in the motor frame before the motor turns,
     *  mm (x, y, z). */
    double lever_arm_mm[3];
} oramg_mount;

/**
 * What one frame gave. The packet counters cover every
 * oramg_frame_push_packet() call with valid arguments since the frame was
 * initialised or reset, so nothing is lost silently: every such packet is
 * taken, rejected or refused as another frame's
 * (packets_taken + packets_rejected + packets_other_frame), and every
 * column of a taken packet is placed or dropped
 * (columns_placed + columns_dropped == ORAMG_COLUMNS_PER_PACKET *
 * packets_taken).
 */
typedef struct oramg_counts {
    /** Points in the frame (donuts × columns × beams). */
    uint32_t points_total;
    /** Points removed by the plan as overlap. */
    uint32_t points_removed;
    /** Kept points with no return (range 0, or never received). */
    uint32_t points_missing;
    /** Kept points outside the valid range window. */
    uint32_t points_out_of_range;
    /** Vertices written. */
    uint32_t vertices;
    /** Coarse (within-donut) triangles written. */
    uint32_t triangles_coarse;
    /** Seam (between-donut) triangles written, after the coarse ones. */
    uint32_t triangles_seam;
    /** Candidate triangles dropped because a corner gave no vertex. */
    uint32_t triangles_dropped_missing_vertex;
    /** Candidate triangles dropped by the depth-discontinuity test. */
    uint32_t triangles_dropped_discontinuity;
    /** Packets rejected for their length (ORAMG_E_BAD_PACKET). */
    uint32_t packets_rejected;
    /** Columns placed into the frame. */
    uint32_t columns_placed;
    /** Columns of taken packets that were not placed: status not valid,
     *  measurement_id not below `columns`, a column already received, or a
     *  frame_id other than the one being assembled (legacy columns each
     *  carry their own). */
    uint32_t columns_dropped;
    /** Packets taken (their columns placed or dropped). */
    uint32_t packets_taken;
    /** Packets refused with ORAMG_E_STATE because they belong to another
     *  frame than the one their donut is assembling: not taken, their
     *  columns are in no other counter. Mesh or reset, then push them
     *  again. */
    uint32_t packets_other_frame;
} oramg_counts;

/** A compiled plan (lives in caller memory). */
typedef struct oramg_plan oramg_plan;
/** A frame being assembled and meshed (lives in caller memory). */
typedef struct oramg_frame oramg_frame;

/*
 * In the lists below, "NULL" is ORAMG_E_NULL for a required pointer that is
 * NULL, "handle" is ORAMG_E_MISALIGNED for a plan, frame or GPU handle that
 * is not aligned as its object and ORAMG_E_STATE for one that does not
 * point to such an object, or for a frame or GPU object of an earlier
 * generation of its plan (each oramg_plan_begin() gives the plan a new
 * generation: a frame built before its plan's memory was begun again, for
 * whatever rig, is refused, never written past its memory), and
 * ORAMG_E_PANIC may come from any call.
 */

/** The library version: (major << 16) | (minor << 8) | patch. */
uint32_t oramg_version(void);

/** The ABI the library was built with: the ORAMG_ABI_VERSION of its
 *  header. Never fails. */
uint32_t oramg_abi_version(void);

/**
 * Declares the ABI the program was compiled for: pass ORAMG_ABI_VERSION.
 * Call it once at start-up, before any other call (again from any thread
 * is harmless). Until it has returned ORAMG_OK, every call except
 * oramg_version(), oramg_abi_version(), oramg_init(), oramg_status_str(),
 * oramg_error_message() and oramg_needed_size() returns ORAMG_E_ABI and
 * writes nothing — so a program built for another layout (one of an
 * earlier ABI never calls it) cannot have the library write past its
 * structs.
 *
 * Returns ORAMG_OK when `abi_version` is the library's; ORAMG_E_ABI
 * otherwise (the message names both versions), and from then on every
 * call of the process is refused with ORAMG_E_ABI, even after a later
 * oramg_init() with the right version: a part of the program was compiled
 * against another header. Allocates nothing; thread-safe.
 */
oramg_status oramg_init(uint32_t abi_version);

/** A static, human-readable description of a status code (generic: for
 *  the details of the last failure, oramg_error_message()). Never NULL. */
const char *oramg_status_str(oramg_status status);

/**
 * Writes the text of `status` into `buf` (`len` bytes), NUL-terminated.
 *
 * If `status` is what the last call on this thread that returns an
 * oramg_status returned (this function aside), the text tells what went
 * wrong in that call: it starts with the function's name, then names the
 * argument or rig field (and the table index), the value and the rule it
 * broke, or the buffer and the size it needs, e.g.
 * "oramg_plan_begin: rig.elevation_deg[5]: -91 is not strictly inside
 * (-90, 90)". Otherwise (a success since, another status, an unknown code)
 * it is the generic text of oramg_status_str(). The text is at most
 * ORAMG_MESSAGE_BYTES - 1 bytes, UTF-8. Allocates nothing; changes neither
 * the thread's last failure nor oramg_needed_size().
 *
 * `written` (may be NULL) receives the length of the whole text, NUL not
 * included (as snprintf returns), on ORAMG_OK and ORAMG_E_BUFFER_TOO_SMALL.
 *
 * Returns ORAMG_OK when the whole text fit; ORAMG_E_BUFFER_TOO_SMALL when
 * `len` <= the text's length (then `buf`, if `len` > 0, holds as much of
 * the text as fits, cut at a UTF-8 character boundary and NUL-terminated;
 * `buf` may be NULL with `len` 0 to ask for the length only); ORAMG_E_NULL
 * when `buf` is NULL and `len` > 0 (nothing written, `*written` untouched).
 */
oramg_status oramg_error_message(oramg_status status, char *buf, size_t len, size_t *written);

/** What the last ORAMG_E_BUFFER_TOO_SMALL on this thread asked for: bytes
 *  for memory blocks, vertices or triangles for mesh capacities (not
 *  changed by oramg_error_message(), which reports its own size through
 *  `written`). 0 if none yet. Set by every ORAMG_E_BUFFER_TOO_SMALL, so
 *  never a stale size. */
size_t oramg_needed_size(void);

/**
 * Fills `rig` with the thesis rig: `beams` beams (the thesis's 16
 * elevations, or 15.38°..−16.06° evenly for other counts), `columns`
 * columns, `donuts` donuts `step_deg` apart, no offsets, ranges 1 mm..max,
 * the legacy packet profile, reserved fields 0.
 * `elevation_storage` (beams values) and `motor_storage` (donuts values)
 * receive the tables `rig` then points to.
 *
 * Returns ORAMG_OK; NULL (any pointer); ORAMG_E_INVALID_RIG (beams,
 * columns or donuts outside the grid limits or not powers of two, or a
 * step_deg that gives a non-finite motor angle; the message names it).
 * On failure `*rig` and both storages are untouched.
 */
oramg_status oramg_thesis_rig(uint32_t beams, uint32_t columns, uint32_t donuts,
                              double step_deg, double *elevation_storage,
                              double *motor_storage, oramg_rig *rig);

/**
 * Validates `rig` and gives the bytes of plan memory it needs.
 *
 * Returns ORAMG_OK; NULL (`rig`, `bytes`, `rig->elevation_deg`,
 * `rig->motor_deg`); ORAMG_E_RESERVED; ORAMG_E_INVALID_RIG (see oramg_rig).
 * On failure `*bytes` is untouched.
 */
oramg_status oramg_plan_bytes(const oramg_rig *rig, size_t *bytes);

/**
 * Validates `rig` and builds the first stage of its plan (directions,
 * overlap removal, coarse mesh) into `memory` (ORAMG_ALIGN-aligned, at
 * least oramg_plan_bytes() bytes; it holds the plan and must stay valid and
 * unmoved while the plan is used). The rig's tables are copied: they may be
 * freed as soon as this returns.
 *
 * Returns ORAMG_OK; NULL (`rig`, its required tables, `memory`, `plan`);
 * ORAMG_E_RESERVED; ORAMG_E_INVALID_RIG; ORAMG_E_MISALIGNED (`memory`);
 * ORAMG_E_BUFFER_TOO_SMALL (`bytes`; oramg_needed_size() gives the bytes);
 * ORAMG_E_STATE if `memory` holds a plan that a call on another thread is
 * using right now (a frame being meshed, a packet pushed, a GPU object
 * made): beginning it again would rewrite the tables under that call, so
 * it is refused — and while a begin rewrites the memory, calls on the plan
 * there are refused with ORAMG_E_STATE. (Once it is begun again, frames
 * and GPU objects of the old plan are refused: see oramg_frame_init.)
 * On failure `*plan` is untouched, and so is `memory`: it is written only
 * after every check has passed (after ORAMG_E_PANIC its contents are
 * unspecified).
 */
oramg_status oramg_plan_begin(const oramg_rig *rig, void *memory, size_t bytes,
                              oramg_plan **plan);

/**
 * oramg_plan_bytes() for a rig mounted as `mount` says (see oramg_mount).
 *
 * Returns as oramg_plan_bytes(), and NULL (`mount`), ORAMG_E_BAD_ARGUMENT,
 * ORAMG_E_RESERVED, ORAMG_E_INVALID_RIG for `mount`'s fields.
 */
oramg_status oramg_plan_bytes_mounted(const oramg_rig *rig, const oramg_mount *mount,
                                      size_t *bytes);

/**
 * oramg_plan_begin() for a rig mounted as `mount` says (see oramg_mount):
 * the plan's positions include the rotation and the lever arm. `mount` is
 * copied.
 *
 * Returns as oramg_plan_begin(), and NULL (`mount`), ORAMG_E_BAD_ARGUMENT,
 * ORAMG_E_RESERVED, ORAMG_E_INVALID_RIG for `mount`'s fields.
 */
oramg_status oramg_plan_begin_mounted(const oramg_rig *rig, const oramg_mount *mount,
                                      void *memory, size_t bytes, oramg_plan **plan);

/**
 * Bytes the fine mesh needs: `scratch_bytes` only during
 * oramg_plan_finish(), `seam_bytes` for as long as the plan is used.
 *
 * Returns ORAMG_OK; NULL (any pointer); handle. On failure both outputs
 * are untouched.
 */
oramg_status oramg_plan_fine_bytes(const oramg_plan *plan, size_t *scratch_bytes,
                                   size_t *seam_bytes);

/**
 * Builds the fine mesh (seam stitching) and completes the plan. `scratch`
 * may be reused once this returns; `seams` holds part of the plan and must
 * stay valid and unmoved while the plan is used. Both ORAMG_ALIGN-aligned.
 *
 * Returns ORAMG_OK; NULL (any pointer); handle; ORAMG_E_STATE (the plan is
 * finished already, or an earlier finish failed); ORAMG_E_MISALIGNED
 * (`scratch` or `seams`); ORAMG_E_BUFFER_TOO_SMALL (`scratch_bytes` or
 * `seam_bytes`, the message says which; oramg_needed_size() gives the
 * bytes); ORAMG_E_FINE_MESH (the seams of this rig cannot be stitched; the
 * message says why).
 * After ORAMG_E_NULL, handle errors, ORAMG_E_STATE, ORAMG_E_MISALIGNED and
 * ORAMG_E_BUFFER_TOO_SMALL nothing was written and the call may be
 * repeated; after ORAMG_E_FINE_MESH the contents of `scratch` and `seams`
 * are unspecified and the plan can never be finished (every later call
 * that needs a finished plan returns ORAMG_E_STATE): begin a new one.
 */
oramg_status oramg_plan_finish(oramg_plan *plan, void *scratch, size_t scratch_bytes,
                               void *seams, size_t seam_bytes);

/**
 * The most vertices and triangles a frame of this plan can give: the
 * capacities oramg_frame_mesh() needs.
 *
 * Returns ORAMG_OK; NULL (any pointer); handle; ORAMG_E_STATE (the plan is
 * not finished). On failure both outputs are untouched.
 */
oramg_status oramg_mesh_limits(const oramg_plan *plan, uint32_t *max_vertices,
                               uint32_t *max_triangles);

/**
 * Bytes of frame memory for a finished plan.
 *
 * Returns ORAMG_OK; NULL (any pointer); handle; ORAMG_E_STATE (the plan is
 * not finished). On failure `*bytes` is untouched.
 */
oramg_status oramg_frame_bytes(const oramg_plan *plan, size_t *bytes);

/**
 * Builds an empty frame of a finished plan into `memory`
 * (ORAMG_ALIGN-aligned, at least oramg_frame_bytes() bytes). The plan must
 * outlive the frame.
 *
 * Returns ORAMG_OK; NULL (any pointer); handle; ORAMG_E_STATE (the plan is
 * not finished); ORAMG_E_MISALIGNED (`memory`); ORAMG_E_BUFFER_TOO_SMALL
 * (`bytes`; oramg_needed_size() gives the bytes). On failure `*frame` and
 * `memory` are untouched.
 */
oramg_status oramg_frame_init(const oramg_plan *plan, void *memory, size_t bytes,
                              oramg_frame **frame);

/**
 * Feeds one lidar packet of donut `donut`, in the rig's packet_profile
 * (`bytes` must be that profile's packet length for pixels_per_column).
 * Columns are placed by measurement_id; the frame of a donut is the
 * frame_id of its first taken packet; invalid columns are dropped and
 * counted (see oramg_counts). `packet` needs no alignment.
 *
 * Returns ORAMG_OK (taken: counted in packets_taken); NULL (`frame`,
 * `packet`); handle; ORAMG_E_BAD_ARGUMENT (`donut` >= donuts; not counted);
 * ORAMG_E_BAD_PACKET (wrong length: counted in packets_rejected);
 * ORAMG_E_STATE (the packet belongs to another frame than the one this
 * donut is assembling: not taken, counted in packets_other_frame; mesh or
 * reset the frame, then push it again). On failure the frame's data is
 * unchanged; only the counters named change.
 */
oramg_status oramg_frame_push_packet(oramg_frame *frame, uint32_t donut,
                                     const uint8_t *packet, size_t bytes);

/**
 * Sets donut `donut` from a ready range image, `columns * beams` values in
 * millimetres laid out [column][beam] (raw, staggered columns). `ranges`
 * needs no alignment beyond C's for uint32_t.
 *
 * Returns ORAMG_OK; NULL (`frame`, `ranges`); handle; ORAMG_E_BAD_ARGUMENT
 * (`donut` >= donuts, or `count` != columns * beams); ORAMG_E_BAD_RANGE (a
 * value above ORAMG_MAX_RANGE_MM; the message gives its index). On failure
 * the frame is unchanged.
 */
oramg_status oramg_frame_set_ranges(oramg_frame *frame, uint32_t donut,
                                    const uint32_t *ranges, size_t count);

/**
 * Meshes the frame: vertices as x, y, z floats (metres), triangles as
 * three vertex indices each, counter-clockwise seen from outside; the
 * capacities count vertices and triangles (not floats or indices) and must
 * be at least oramg_mesh_limits()'s. `vertices` must be aligned to
 * alignof(float) and `triangles` to alignof(uint32_t) (4 bytes; checked),
 * and the two arrays must not overlap (checked). The frame is not changed:
 * mesh it again or reset it.
 *
 * Returns ORAMG_OK; NULL (any pointer); handle; ORAMG_E_MISALIGNED
 * (`vertices`, `triangles`); ORAMG_E_BUFFER_TOO_SMALL (`vertex_capacity`
 * or `triangle_capacity`, the message says which; oramg_needed_size() gives
 * the count); ORAMG_E_BAD_ARGUMENT (the arrays overlap); ORAMG_E_BAD_RANGE
 * (a range above the 20-bit field, which the frame's own checks keep out).
 * On failure `*counts` is untouched; the arrays are written only once every
 * check has passed (so only after ORAMG_E_BAD_RANGE or ORAMG_E_PANIC are
 * their contents unspecified).
 */
oramg_status oramg_frame_mesh(oramg_frame *frame, float *vertices, size_t vertex_capacity,
                              uint32_t *triangles, size_t triangle_capacity,
                              oramg_counts *counts);

/**
 * Empties the frame for the next one: ranges, received columns, frame_ids
 * and every counter.
 *
 * Returns ORAMG_OK; NULL (`frame`); handle. On failure nothing changed.
 */
oramg_status oramg_frame_reset(oramg_frame *frame);

/** A GPU executor of a finished plan (allocated by the library). */
typedef struct oramg_gpu oramg_gpu;

/** 1 if this liboramg has the CUDA backend built in, else 0. */
int oramg_gpu_built(void);

/**
 * Uploads `plan` to GPU 0 and prepares its device buffers (the only
 * allocations; none per frame). The plan must outlive the GPU object.
 *
 * Returns ORAMG_OK; NULL (`gpu`; `plan`); handle (`plan`); ORAMG_E_STATE
 * (the plan is not finished); ORAMG_E_GPU (a CUDA call failed; the message
 * says which); ORAMG_E_GPU_UNAVAILABLE (built without the backend; after
 * the NULL checks). On failure `*gpu` is NULL (when `gpu` is not NULL).
 */
oramg_status oramg_gpu_create(const oramg_plan *plan, oramg_gpu **gpu);

/** Where a GPU object keeps its frames. Both give the same bytes. */
typedef uint32_t oramg_gpu_memory;
/** Mapped on an integrated GPU (one that shares DRAM with the CPU, as a
 *  Jetson's does), device memory otherwise; what oramg_gpu_create() uses. */
#define ORAMG_GPU_MEMORY_AUTO 0u
/** Device buffers: a donut's ranges are copied to the GPU and the mesh
 *  back (the fast path on a discrete GPU). */
#define ORAMG_GPU_MEMORY_DEVICE 1u
/** Zero-copy: page-locked host memory mapped into the GPU; the kernels
 *  read the ranges and write the mesh in host memory, no copies (the fast
 *  path on an integrated GPU). */
#define ORAMG_GPU_MEMORY_MAPPED 2u

/**
 * oramg_gpu_create() with the frame memory `memory` (one of
 * ORAMG_GPU_MEMORY_*).
 *
 * Returns what oramg_gpu_create() returns, and ORAMG_E_BAD_ARGUMENT
 * (`memory` is none of ORAMG_GPU_MEMORY_*; checked after the NULL checks,
 * before the backend is needed); ORAMG_E_GPU also when MAPPED is asked of a
 * GPU that cannot map host memory. On failure `*gpu` is NULL (when `gpu`
 * is not NULL).
 */
oramg_status oramg_gpu_create_with_memory(const oramg_plan *plan, oramg_gpu_memory memory,
                                          oramg_gpu **gpu);

/**
 * Writes the frame memory `gpu` uses to `*memory`: ORAMG_GPU_MEMORY_DEVICE
 * or ORAMG_GPU_MEMORY_MAPPED (what AUTO became).
 *
 * Returns ORAMG_OK; NULL (`gpu`, `memory`); handle; ORAMG_E_GPU_UNAVAILABLE
 * (built without the backend; after the NULL checks). On failure
 * `*memory` is untouched.
 */
oramg_status oramg_gpu_memory_mode(const oramg_gpu *gpu, oramg_gpu_memory *memory);

/**
 * Uploads donut `donut` of `frame` (a frame of the same plan whose packets
 * for that donut are complete) and queues its work without waiting.
 * Donuts go in order 0, 1, …; the frame's ranges of that donut must not
 * change until oramg_gpu_mesh().
 *
 * Returns ORAMG_OK; NULL (`gpu`, `frame`); handle; ORAMG_E_BAD_ARGUMENT
 * (`donut` >= donuts, or a frame of another plan); ORAMG_E_STATE (`donut`
 * is not the next one in order); ORAMG_E_BAD_RANGE; ORAMG_E_GPU;
 * ORAMG_E_GPU_UNAVAILABLE (built without the backend; after the NULL
 * checks).
 */
oramg_status oramg_gpu_submit_donut(oramg_gpu *gpu, oramg_frame *frame, uint32_t donut);

/**
 * Submits any donuts not yet submitted, waits for the GPU and writes the
 * mesh exactly as oramg_frame_mesh() would (same capacities and alignment,
 * same bytes, same counts). The GPU object is then ready for the next
 * frame.
 *
 * Returns what oramg_frame_mesh() returns, and ORAMG_E_BAD_ARGUMENT (a
 * frame of another plan), ORAMG_E_GPU, ORAMG_E_GPU_UNAVAILABLE (built
 * without the backend; after the NULL checks of `gpu` and `frame`). On
 * failure `*counts` is untouched; the arrays are written only after the
 * GPU finished the frame.
 */
oramg_status oramg_gpu_mesh(oramg_gpu *gpu, oramg_frame *frame, float *vertices,
                            size_t vertex_capacity, uint32_t *triangles,
                            size_t triangle_capacity, oramg_counts *counts);

/** What the last ORAMG_E_GPU on this thread was (a static-lifetime empty
 *  string if none); valid until the next GPU call on this thread. The
 *  same text, after the function name, as oramg_error_message() gives for
 *  ORAMG_E_GPU right after the failing call. */
const char *oramg_gpu_last_error(void);

/** Frees a GPU object and its device memory. NULL is ignored; so is a
 *  pointer that is not a GPU object (nothing is freed). Does not change
 *  the thread's last failure. */
void oramg_gpu_destroy(oramg_gpu *gpu);

#ifdef __cplusplus
}
#endif

#endif /* ORAMG_H */
