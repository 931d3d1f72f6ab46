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
 *      without touching the heap.
 *
 * Errors: every function returns an oramg_status; ORAMG_OK is 0, errors are
 * numbered from 1001 so they never collide with errno values. After
 * ORAMG_E_BUFFER_TOO_SMALL, oramg_needed_size() tells the size required.
 * No panic crosses this boundary (ORAMG_E_PANIC reports one; please file it).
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
 * thread at a time. oramg_needed_size() is per thread.
 */
#ifndef ORAMG_H
#define ORAMG_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Version of this header (and of the library it belongs to). */
#define ORAMG_VERSION_MAJOR 0
#define ORAMG_VERSION_MINOR 1
#define ORAMG_VERSION_PATCH 0

/** Alignment, in bytes, of every memory block passed to the library. */
#define ORAMG_ALIGN 16

/** Status codes. */
typedef enum oramg_status {
    /** Success. */
    ORAMG_OK = 0,
    /** A required pointer argument is NULL. */
    ORAMG_E_NULL = 1001,
    /** A buffer is too small; oramg_needed_size() tells the size needed. */
    ORAMG_E_BUFFER_TOO_SMALL = 1002,
    /** The rig description is invalid (counts, angles, limits). */
    ORAMG_E_INVALID_RIG = 1003,
    /** A memory block is not aligned to ORAMG_ALIGN. */
    ORAMG_E_MISALIGNED = 1004,
    /** A lidar packet has the wrong length for the plan's format. */
    ORAMG_E_BAD_PACKET = 1005,
    /** A range exceeds the sensor's 20-bit millimetre field. */
    ORAMG_E_BAD_RANGE = 1006,
    /** An argument is out of range (e.g. a donut index). */
    ORAMG_E_BAD_ARGUMENT = 1007,
    /** The object is not in the state this call needs (e.g. an unfinished
     *  plan, or memory that does not hold an oramg object). */
    ORAMG_E_STATE = 1008,
    /** The fine mesh (seam stitching) could not be built for this rig. */
    ORAMG_E_FINE_MESH = 1009,
    /** This liboramg was built without the CUDA backend. */
    ORAMG_E_GPU_UNAVAILABLE = 1010,
    /** A CUDA call failed (no driver, no GPU, out of device memory…);
     *  oramg_gpu_last_error() tells which and why. */
    ORAMG_E_GPU = 1011,
    /** The library panicked; nothing was changed. A bug: please report it. */
    ORAMG_E_PANIC = 1099
} oramg_status;

/** Description of a rig: one LiDAR on a motor. All angles in degrees. */
typedef struct oramg_rig {
    /** Beams per column: a power of two in 8..128. */
    uint32_t beams;
    /** Columns per donut: a power of two in 256..8192. */
    uint32_t columns;
    /** Donuts (motor positions): 1..64. */
    uint32_t donuts;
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
    /** Largest valid range, mm (at most 1048575). */
    uint32_t max_range_mm;
    /** Depth-discontinuity test: drop a triangle whose largest range exceeds
     *  its smallest by more than this factor, in thousandths (1500 = 1.5);
     *  0 turns the test off. */
    uint32_t max_range_ratio_permille;
    /** Reserved, set to 0. */
    uint32_t reserved;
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

/** What one frame gave. */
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
    /** Packets rejected since the last reset (wrong length). */
    uint32_t packets_rejected;
    /** Columns placed since the last reset. */
    uint32_t columns_placed;
    /** Columns dropped since the last reset (bad status or measurement id,
     *  duplicates, other frame). */
    uint32_t columns_dropped;
} oramg_counts;

/** A compiled plan (lives in caller memory). */
typedef struct oramg_plan oramg_plan;
/** A frame being assembled and meshed (lives in caller memory). */
typedef struct oramg_frame oramg_frame;

/** The library version: (major << 16) | (minor << 8) | patch. */
uint32_t oramg_version(void);

/** A static, human-readable description of a status code. */
const char *oramg_status_str(oramg_status status);

/** What the last ORAMG_E_BUFFER_TOO_SMALL on this thread asked for: bytes
 *  for memory blocks, vertices or triangles for oramg_frame_mesh capacities. */
size_t oramg_needed_size(void);

/**
 * Fills `rig` with the thesis rig: `beams` beams (the thesis's 16
 * elevations, or 15.38°..−16.06° evenly for other counts), `columns`
 * columns, `donuts` donuts `step_deg` apart, no offsets, ranges 1 mm..max.
 * `elevation_storage` (beams values) and `motor_storage` (donuts values)
 * receive the tables `rig` then points to.
 */
oramg_status oramg_thesis_rig(uint32_t beams, uint32_t columns, uint32_t donuts,
                              double step_deg, double *elevation_storage,
                              double *motor_storage, oramg_rig *rig);

/** Bytes of plan memory `rig` needs. */
oramg_status oramg_plan_bytes(const oramg_rig *rig, size_t *bytes);

/** Validates `rig` and builds the first stage of its plan (directions,
 *  overlap removal, coarse mesh) into `memory`. */
oramg_status oramg_plan_begin(const oramg_rig *rig, void *memory, size_t bytes,
                              oramg_plan **plan);

/** Bytes the fine mesh needs: `scratch_bytes` only during oramg_plan_finish,
 *  `seam_bytes` for as long as the plan is used. */
oramg_status oramg_plan_fine_bytes(const oramg_plan *plan, size_t *scratch_bytes,
                                   size_t *seam_bytes);

/** Builds the fine mesh (seam stitching) and completes the plan. */
oramg_status oramg_plan_finish(oramg_plan *plan, void *scratch, size_t scratch_bytes,
                               void *seams, size_t seam_bytes);

/** The most vertices and triangles a frame of this plan can give. */
oramg_status oramg_mesh_limits(const oramg_plan *plan, uint32_t *max_vertices,
                               uint32_t *max_triangles);

/** Bytes of frame memory for a finished plan. */
oramg_status oramg_frame_bytes(const oramg_plan *plan, size_t *bytes);

/** Builds an empty frame of a finished plan into `memory`. The plan must
 *  outlive the frame. */
oramg_status oramg_frame_init(const oramg_plan *plan, void *memory, size_t bytes,
                              oramg_frame **frame);

/** Feeds one legacy lidar packet of donut `donut`. Columns are placed by
 *  measurement_id; invalid columns are dropped and counted. */
oramg_status oramg_frame_push_packet(oramg_frame *frame, uint32_t donut,
                                     const uint8_t *packet, size_t bytes);

/** Sets donut `donut` from a ready range image, `columns * beams` values in
 *  millimetres laid out [column][beam] (raw, staggered columns). */
oramg_status oramg_frame_set_ranges(oramg_frame *frame, uint32_t donut,
                                    const uint32_t *ranges, size_t count);

/** Meshes the frame: vertices as x, y, z floats (metres), triangles as
 *  three vertex indices each, counter-clockwise seen from outside; the
 *  capacities count vertices and triangles (not floats or indices). */
oramg_status oramg_frame_mesh(oramg_frame *frame, float *vertices, size_t vertex_capacity,
                              uint32_t *triangles, size_t triangle_capacity,
                              oramg_counts *counts);

/** Empties the frame for the next one. */
oramg_status oramg_frame_reset(oramg_frame *frame);

/** A GPU executor of a finished plan (allocated by the library). */
typedef struct oramg_gpu oramg_gpu;

/** 1 if this liboramg has the CUDA backend built in, else 0. */
int oramg_gpu_built(void);

/** Uploads `plan` to GPU 0 and prepares its device buffers (the only
 *  allocations; none per frame). The plan must outlive the GPU object.
 *  On failure `*gpu` is NULL. */
oramg_status oramg_gpu_create(const oramg_plan *plan, oramg_gpu **gpu);

/** Uploads donut `donut` of `frame` (a frame of the same plan whose packets
 *  for that donut are complete) and queues its work without waiting.
 *  Donuts go in order 0, 1, …; the frame's ranges of that donut must not
 *  change until oramg_gpu_mesh(). */
oramg_status oramg_gpu_submit_donut(oramg_gpu *gpu, oramg_frame *frame, uint32_t donut);

/** Submits any donuts not yet submitted, waits for the GPU and writes the
 *  mesh exactly as oramg_frame_mesh() would (same capacities, same bytes,
 *  same counts). The GPU object is then ready for the next frame. */
oramg_status oramg_gpu_mesh(oramg_gpu *gpu, oramg_frame *frame, float *vertices,
                            size_t vertex_capacity, uint32_t *triangles,
                            size_t triangle_capacity, oramg_counts *counts);

/** What the last ORAMG_E_GPU on this thread was (a static-lifetime empty
 *  string if none); valid until the next GPU call on this thread. */
const char *oramg_gpu_last_error(void);

/** Frees a GPU object and its device memory. NULL is ignored. */
void oramg_gpu_destroy(oramg_gpu *gpu);

#ifdef __cplusplus
}
#endif

#endif /* ORAMG_H */
