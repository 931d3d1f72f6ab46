/*
 * oramg_kernels.h — the argument structs shared by the CUDA kernels
 * (oramg.cu) and their Rust host code (bindgen output committed in
 * cuda/src/kernel_args.rs; CI regenerates and diffs it).
 */
#ifndef ORAMG_KERNELS_H
#define ORAMG_KERNELS_H

#include <stdint.h>

/** Everything a kernel needs to know about the plan besides its tables. */
typedef struct OramgFrameShape {
    /** log2 of the beam count. */
    uint32_t beam_bits;
    /** log2 of the column count. */
    uint32_t column_bits;
    /** Donuts. */
    uint32_t donuts;
    /** Points (donuts << (column_bits + beam_bits)). */
    uint32_t points;
    /** Kept points (the entries of the kept-point tables). */
    uint32_t kept;
    /** Smallest valid range, mm. */
    uint32_t min_range_mm;
    /** Largest valid range, mm. */
    uint32_t max_range_mm;
    /** Depth-discontinuity ratio in thousandths; 0 = off. */
    uint32_t max_range_ratio_permille;
    /** 1 if cell triangles are emitted with their last two corners swapped. */
    uint32_t flip_winding;
    /** 1 if the plan has beam origins (a per-kept-point table); 0 if every
     *  origin is +0.0, which the kernels then add as a constant. */
    uint32_t has_origins;
    /** Seam candidates in the plan. */
    uint32_t seams;
} OramgFrameShape;

/**
 * One tile of a single-pass scan: the items [begin, end) one block
 * compacts. Tiles never straddle a segment (a donut's kept points or
 * coarse slots, or the seam slots), so a segment can be launched alone.
 */
typedef struct OramgTile {
    /** First item (kept-point index or candidate slot). */
    uint32_t begin;
    /** One past the last item; end - begin <= ORAMG_BLOCK. */
    uint32_t end;
    /** Where the running total after this tile goes in the state words
     *  (ORAMG_STATE_TOTALS + segment), if `last` is 1. */
    uint32_t segment;
    /** 1 for the last tile of its segment. */
    uint32_t last;
} OramgTile;

/** Marker in the vertex-of-point table for a point without a vertex. */
#define ORAMG_NO_VERTEX 0xFFFFFFFFu
/** Threads per block of every kernel and items per tile (a multiple of 32). */
#define ORAMG_BLOCK 1024

/* The state words (uint32_t) the kernels keep between launches. The
 * counters only ever grow (wrapping): the host takes each frame's counts as
 * differences, so nothing is cleared per frame. */
/** Counter: kept points with range 0. */
#define ORAMG_STATE_MISSING 0
/** Counter: kept points outside the valid window. */
#define ORAMG_STATE_OUT_OF_RANGE 1
/** Counter: ranges wider than 20 bits (any point). */
#define ORAMG_STATE_TOO_WIDE 2
/** Counter: triangles dropped by the depth-discontinuity test. */
#define ORAMG_STATE_DISCONTINUOUS 3
/** Ticket dispenser of the point launches (back to 0 after each launch). */
#define ORAMG_STATE_POINT_TICKET 4
/** Ticket dispenser of the triangle launches. */
#define ORAMG_STATE_TRIANGLE_TICKET 5
/** Counter: look-backs that gave up waiting for a predecessor tile (never
 *  expected; the host then reports an error instead of hanging). */
#define ORAMG_STATE_STALLED 6
/** Point tiles of the fused frame kernel done (its grid barrier; back to
 *  0 after each launch, as is the next). */
#define ORAMG_STATE_FRAME_POINTS_DONE 7
/** Blocks of the fused frame kernel that have left. */
#define ORAMG_STATE_FRAME_EXITS 8
/** First running total: one per point segment, then one per slot segment. */
#define ORAMG_STATE_TOTALS 9
/** Polls of a predecessor's status word before a look-back gives up. */
#define ORAMG_LOOKBACK_LIMIT (1u << 22)

#endif
