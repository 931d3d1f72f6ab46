/*
 * oramg_kernels.h — the argument struct shared by the CUDA kernels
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
    /** Smallest valid range, mm. */
    uint32_t min_range_mm;
    /** Largest valid range, mm. */
    uint32_t max_range_mm;
    /** Depth-discontinuity ratio in thousandths; 0 = off. */
    uint32_t max_range_ratio_permille;
    /** 1 if cell triangles are emitted with their last two corners swapped. */
    uint32_t flip_winding;
    /** Seam candidates in the plan. */
    uint32_t seams;
    /** Candidate slots: 2 * points (two per cell) + seams. */
    uint32_t candidates;
} OramgFrameShape;

/** Marker in the vertex-of-point table for a point without a vertex. */
#define ORAMG_NO_VERTEX 0xFFFFFFFFu
/** Threads per block of every kernel (the scans rely on it). */
#define ORAMG_BLOCK 1024

#endif
