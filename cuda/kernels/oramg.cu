// oramg.cu — per-frame kernels of oramg, one to one with the CPU reference
// (oramg-cpu-ref): the same integer tests and the same f32 operations in
// the same order (__fmul_rn then __fadd_rn: never fused; compiled with
// --fmad=false as well), and order-preserving compaction by prefix sums, so
// vertex and triangle buffers come out byte-identical.
#include "oramg_kernels.h"

#define RANGE_FIELD 0x000FFFFFu

__device__ __forceinline__ uint32_t column_of(const OramgFrameShape &s, uint32_t id) {
    return (id >> s.beam_bits) & ((1u << s.column_bits) - 1u);
}
__device__ __forceinline__ uint32_t point_id(const OramgFrameShape &s, uint32_t d, uint32_t c, uint32_t b) {
    return (d << (s.beam_bits + s.column_bits)) | ((c & ((1u << s.column_bits) - 1u)) << s.beam_bits) | b;
}

// Exclusive scan of one value per thread within the block (Hillis–Steele
// in shared memory); returns this thread's exclusive prefix and writes the
// block's total to block_sums.
__device__ __forceinline__ uint32_t block_exclusive_scan(uint32_t v, uint32_t *block_sums) {
    __shared__ uint32_t buf[2][ORAMG_BLOCK];
    uint32_t t = threadIdx.x;
    int cur = 0;
    buf[0][t] = v;
    __syncthreads();
    for (uint32_t step = 1; step < ORAMG_BLOCK; step <<= 1) {
        uint32_t x = buf[cur][t];
        if (t >= step) x += buf[cur][t - step];
        buf[1 - cur][t] = x;
        cur = 1 - cur;
        __syncthreads();
    }
    uint32_t inclusive = buf[cur][t];
    if (t == ORAMG_BLOCK - 1) block_sums[blockIdx.x] = inclusive;
    return inclusive - v;
}

// counters: [0] missing, [1] out of range, [2] ranges over 20 bits,
//           [3] triangles dropped by the discontinuity test.
// Point flags (kept and valid range) and their block-level exclusive scan.
extern "C" __global__ void oramg_points_flag(const uint32_t *ranges, const uint8_t *keep,
                                             OramgFrameShape s, uint32_t *flag, uint32_t *offset,
                                             uint32_t *block_sums, uint32_t *counters) {
    uint32_t p = blockIdx.x * blockDim.x + threadIdx.x;
    uint32_t f = 0;
    if (p < s.points) {
        uint32_t r = ranges[p];
        if (r > RANGE_FIELD) atomicAdd(&counters[2], 1u);
        if (keep[p] != 0) {
            if (r == 0) {
                atomicAdd(&counters[0], 1u);
            } else if (r < s.min_range_mm || r > s.max_range_mm) {
                atomicAdd(&counters[1], 1u);
            } else {
                f = 1;
            }
        }
        flag[p] = f;
    }
    uint32_t e = block_exclusive_scan(f, block_sums);
    if (p < s.points) offset[p] = e;
}

// Exclusive scan of `in` within blocks of ORAMG_BLOCK elements; the block's
// total goes to block_sums (the upper levels of a scan).
extern "C" __global__ void oramg_scan_block(const uint32_t *in, uint32_t *out, uint32_t *block_sums,
                                            uint32_t n) {
    uint32_t i = blockIdx.x * ORAMG_BLOCK + threadIdx.x;
    uint32_t v = i < n ? in[i] : 0u;
    uint32_t e = block_exclusive_scan(v, block_sums);
    if (i < n) out[i] = e;
}

// Adds each block's offset (the exclusive scan of the block sums).
extern "C" __global__ void oramg_scan_add(uint32_t *out, const uint32_t *block_offsets, uint32_t n) {
    uint32_t i = blockIdx.x * ORAMG_BLOCK + threadIdx.x;
    if (i < n) out[i] += block_offsets[blockIdx.x];
}

// Vertices: the block-local offset plus the block's (scanned) offset.
extern "C" __global__ void oramg_points_write(const uint32_t *ranges, const float *direction,
                                              const float *origin, const uint32_t *flag,
                                              const uint32_t *offset, const uint32_t *block_offsets,
                                              OramgFrameShape s, uint32_t *vertex_of_point,
                                              float *vertices) {
    uint32_t p = blockIdx.x * blockDim.x + threadIdx.x;
    if (p >= s.points) return;
    if (flag[p] == 0) {
        vertex_of_point[p] = ORAMG_NO_VERTEX;
        return;
    }
    uint32_t v = offset[p] + block_offsets[blockIdx.x];
    vertex_of_point[p] = v;
    float r = (float)ranges[p];  // exact: at most 20 bits
    for (int a = 0; a < 3; a++) {
        vertices[3 * v + a] = __fadd_rn(__fmul_rn(r, direction[3 * p + a]), origin[3 * p + a]);
    }
}

__device__ __forceinline__ bool discontinuous(uint32_t r0, uint32_t r1, uint32_t r2, uint32_t ratio) {
    uint32_t hi = max(r0, max(r1, r2));
    uint32_t lo = min(r0, min(r1, r2));
    return ratio != 0 && (uint64_t)hi * 1000ull > (uint64_t)lo * (uint64_t)ratio;
}

// The candidate triangle in slot c (cell c / 2, lower or upper; then the
// seams), as point ids, or false if the slot holds no candidate.
__device__ __forceinline__ bool candidate(const OramgFrameShape &s, const uint8_t *cells,
                                          const uint32_t *unshift, const uint32_t *seams, uint32_t c,
                                          uint32_t tri[3]) {
    if (c >= 2 * s.points) {
        uint32_t k = c - 2 * s.points;
        tri[0] = seams[3 * k];
        tri[1] = seams[3 * k + 1];
        tri[2] = seams[3 * k + 2];
        return true;
    }
    uint32_t cell = c >> 1, upper = c & 1;
    if ((cells[cell] & (upper ? 2u : 1u)) == 0) return false;
    uint32_t d = cell >> (s.beam_bits + s.column_bits);
    uint32_t u = column_of(s, cell);
    uint32_t b = cell & ((1u << s.beam_bits) - 1u);
    uint32_t u1 = u + 1;
    uint32_t v0 = point_id(s, d, u + unshift[b], b);
    uint32_t v1 = point_id(s, d, u1 + unshift[b], b);
    uint32_t v2 = point_id(s, d, u1 + unshift[b + 1], b + 1);
    uint32_t v3 = point_id(s, d, u + unshift[b + 1], b + 1);
    tri[0] = v0;
    if (!upper) {
        tri[1] = s.flip_winding ? v2 : v1;
        tri[2] = s.flip_winding ? v1 : v2;
    } else {
        tri[1] = s.flip_winding ? v3 : v2;
        tri[2] = s.flip_winding ? v2 : v3;
    }
    return true;
}

// Triangle flags (candidate, three vertices, no discontinuity) and their
// block-level exclusive scan.
extern "C" __global__ void oramg_triangles_flag(const uint8_t *cells, const uint32_t *unshift,
                                                const uint32_t *seams, const uint32_t *vertex_of_point,
                                                const uint32_t *ranges, OramgFrameShape s,
                                                uint32_t *flag, uint32_t *offset,
                                                uint32_t *block_sums, uint32_t *counters) {
    uint32_t c = blockIdx.x * blockDim.x + threadIdx.x;
    uint32_t tri[3];
    uint32_t f = 0;
    if (c < s.candidates && candidate(s, cells, unshift, seams, c, tri)) {
        if (vertex_of_point[tri[0]] != ORAMG_NO_VERTEX && vertex_of_point[tri[1]] != ORAMG_NO_VERTEX &&
            vertex_of_point[tri[2]] != ORAMG_NO_VERTEX) {
            if (discontinuous(ranges[tri[0]], ranges[tri[1]], ranges[tri[2]], s.max_range_ratio_permille)) {
                atomicAdd(&counters[3], 1u);
            } else {
                f = 1;
            }
        }
    }
    if (c < s.candidates) flag[c] = f;
    uint32_t e = block_exclusive_scan(f, block_sums);
    if (c < s.candidates) offset[c] = e;
}

extern "C" __global__ void oramg_triangles_write(const uint8_t *cells, const uint32_t *unshift,
                                                 const uint32_t *seams, const uint32_t *vertex_of_point,
                                                 const uint32_t *flag, const uint32_t *offset,
                                                 const uint32_t *block_offsets, OramgFrameShape s,
                                                 uint32_t *triangles) {
    uint32_t c = blockIdx.x * blockDim.x + threadIdx.x;
    if (c >= s.candidates || flag[c] == 0) return;
    uint32_t tri[3];
    candidate(s, cells, unshift, seams, c, tri);
    uint32_t o = offset[c] + block_offsets[blockIdx.x];
    for (int k = 0; k < 3; k++) triangles[3 * o + k] = vertex_of_point[tri[k]];
}
