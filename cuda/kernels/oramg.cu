// oramg.cu — per-frame kernels of oramg, one to one with the CPU reference
// (oramg-cpu-ref): the same integer tests and the same f32 operations in
// the same order (__fmul_rn then __fadd_rn: never fused; compiled with
// --fmad=false as well), and order-preserving compaction, so vertex and
// triangle buffers come out byte-identical.
//
// Two kernels, each a single-pass scan with decoupled look-back: a block
// takes the next tile in launch order from a ticket dispenser, flags its
// items, scans them in the block, publishes its count, adds up its
// predecessors' published counts (or their inclusive prefix, as soon as one
// has it), publishes its own inclusive prefix and writes its items
// compacted. Tiles are numbered across launches, so a frame can be run in
// one launch per kernel or donut by donut (streaming): a later launch's
// first tile looks back into the earlier launch's finished tiles.
#include "oramg_kernels.h"

#define RANGE_FIELD 0x000FFFFFu

// Tile status words: high 32 bits = epoch << 2 | flag, low 32 bits = value.
// The epoch is the frame number (never 0), so a word from an earlier frame
// reads as "not yet published" and nothing is cleared per frame.
#define FLAG_AGGREGATE 1u
#define FLAG_PREFIX 2u

__device__ __forceinline__ uint32_t column_of(const OramgFrameShape &s, uint32_t id) {
    return (id >> s.beam_bits) & ((1u << s.column_bits) - 1u);
}
__device__ __forceinline__ uint32_t point_id(const OramgFrameShape &s, uint32_t d, uint32_t c, uint32_t b) {
    return (d << (s.beam_bits + s.column_bits)) | ((c & ((1u << s.column_bits) - 1u)) << s.beam_bits) | b;
}

// Takes this block's tile from the dispenser `ticket`: blocks get tiles in
// the order they start, so every predecessor of a tile is running or done
// and the look-back cannot wait on a block that is not scheduled. The
// block that takes the launch's last ticket resets the dispenser (every
// other block has already taken its ticket).
__device__ __forceinline__ uint32_t take_tile(uint32_t *ticket, uint32_t first_tile) {
    __shared__ uint32_t tile;
    if (threadIdx.x == 0) {
        uint32_t t = atomicAdd(ticket, 1u);
        if (t == gridDim.x - 1) atomicExch(ticket, 0u);
        tile = first_tile + t;
    }
    __syncthreads();
    return tile;
}

// Exclusive scan of one value per thread within the block (warp shuffles,
// then the warp totals); `total` gets the block's sum.
__device__ __forceinline__ uint32_t block_exclusive_scan(uint32_t v, uint32_t *total) {
    __shared__ uint32_t warp_sums[ORAMG_BLOCK / 32];
    uint32_t lane = threadIdx.x & 31u, warp = threadIdx.x >> 5;
    uint32_t x = v;
    for (uint32_t o = 1; o < 32; o <<= 1) {
        uint32_t y = __shfl_up_sync(0xFFFFFFFFu, x, o);
        if (lane >= o) x += y;
    }
    if (lane == 31) warp_sums[warp] = x;
    __syncthreads();
    if (warp == 0) {
        uint32_t w = lane < ORAMG_BLOCK / 32 ? warp_sums[lane] : 0u;
        for (uint32_t o = 1; o < 32; o <<= 1) {
            uint32_t y = __shfl_up_sync(0xFFFFFFFFu, w, o);
            if (lane >= o) w += y;
        }
        if (lane < ORAMG_BLOCK / 32) warp_sums[lane] = w;
    }
    __syncthreads();
    *total = warp_sums[ORAMG_BLOCK / 32 - 1];
    return x - v + (warp > 0 ? warp_sums[warp - 1] : 0u);
}

__device__ __forceinline__ void publish(unsigned long long *status, uint32_t tile, uint32_t epoch,
                                        uint32_t flag, uint32_t value) {
    unsigned long long w = ((unsigned long long)((epoch << 2) | flag) << 32) | value;
    *(volatile unsigned long long *)&status[tile] = w;
}

// The decoupled look-back: returns the sum of all items before `tile` in
// the chain (tile 0 starts it) and publishes this tile's inclusive prefix.
// Run by every thread of the block; the first warp does the work, reading
// the status words of 32 predecessors at once (lane i: tile - 1 - i), so a
// tile far down the chain looks back in chain / 32 rounds rather than one
// round per predecessor (each round is a trip to L2: on a 58-tile frame the
// one-word walk was most of a kernel's time). A round sums the values of
// the lanes up to the nearest prefix; integer sums, so the result is the
// same whatever the order.
__device__ __forceinline__ uint32_t tile_offset(unsigned long long *status, uint32_t tile,
                                                uint32_t epoch, uint32_t count, uint32_t *state) {
    __shared__ uint32_t offset;
    if (threadIdx.x < 32) {
        uint32_t lane = threadIdx.x;
        uint32_t before = 0;
        if (tile == 0) {
            if (lane == 0) publish(status, 0, epoch, FLAG_PREFIX, count);
        } else {
            if (lane == 0) publish(status, tile, epoch, FLAG_AGGREGATE, count);
            // The window's nearest predecessor; lanes past tile 0 read
            // nothing (tile 0 always holds a prefix, so the round that
            // reaches it ends the walk).
            long long nearest = (long long)tile - 1;
            for (;;) {
                long long j = nearest - (long long)lane;
                unsigned long long w = 0;
                uint32_t hi = 0;
                uint32_t polls = 0;
                bool stalled = false;
                for (;;) {
                    bool ready = true;
                    if (j >= 0) {
                        w = *(volatile unsigned long long *)&status[j];
                        hi = (uint32_t)(w >> 32);
                        ready = (hi >> 2) == epoch && (hi & 3u) != 0;
                    }
                    if (__all_sync(0xFFFFFFFFu, ready)) break;
                    // Predecessors always publish; should one never do so,
                    // give up and flag it rather than hang the GPU.
                    if (++polls >= ORAMG_LOOKBACK_LIMIT) {
                        stalled = true;
                        break;
                    }
                }
                if (stalled) {
                    if (lane == 0) atomicAdd(&state[ORAMG_STATE_STALLED], 1u);
                    break;
                }
                bool prefix = j < 0 || (hi & 3u) == FLAG_PREFIX;
                uint32_t prefixes = __ballot_sync(0xFFFFFFFFu, prefix);
                // Lanes up to the nearest prefix count (lane 0 is the
                // nearest predecessor); all 32 when there is none yet.
                uint32_t upto = prefixes ? (uint32_t)(__ffs(prefixes) - 1) : 31u;
                uint32_t v = (j >= 0 && lane <= upto) ? (uint32_t)w : 0u;
                for (uint32_t o = 16; o > 0; o >>= 1) v += __shfl_xor_sync(0xFFFFFFFFu, v, o);
                before += v;
                if (prefixes) break;
                nearest -= 32;
            }
            if (lane == 0) publish(status, tile, epoch, FLAG_PREFIX, before + count);
        }
        if (lane == 0) offset = before;
    }
    __syncthreads();
    return offset;
}

// This item's place in the compacted output (meaningful where `valid` is
// 1): the block scan plus everything before the tile; the segment's last
// tile also records the running total.
__device__ __forceinline__ uint32_t compacted_index(uint32_t valid, unsigned long long *status,
                                                    uint32_t tile, const OramgTile &t,
                                                    uint32_t epoch, uint32_t *state) {
    uint32_t total;
    uint32_t local = block_exclusive_scan(valid, &total);
    uint32_t before = tile_offset(status, tile, epoch, total, state);
    if (threadIdx.x == 0 && t.last) state[ORAMG_STATE_TOTALS + t.segment] = before + total;
    return before + local;
}

// The tile's block adds its counter events (one atomic per block).
__device__ __forceinline__ void count(uint32_t *state, uint32_t which, bool event) {
    uint32_t n = __syncthreads_count(event);
    if (threadIdx.x == 0 && n != 0) atomicAdd(&state[which], n);
}

// Point tile `tile`: classify the kept points' ranges, compact the valid
// ones in kept order (= point order), compute XYZ, write the point → vertex
// map. Also counts the ranges wider than 20 bits among points
// [range_begin, range_end) that fall to this tile, the `wide_slot`-th of
// `wide_slots` tiles sharing that check (the host turns the count into an
// error as the CPU reference does).
__device__ __forceinline__ void point_tile(const uint32_t *ranges, const uint32_t *kept_point,
                                           const float *direction, const float *origin,
                                           const OramgTile *tiles, const OramgFrameShape &s,
                                           uint32_t tile, uint32_t wide_slot, uint32_t wide_slots,
                                           uint32_t epoch, uint32_t range_begin, uint32_t range_end,
                                           unsigned long long *status, uint32_t *state,
                                           uint32_t *vertex_of_point, float *vertices) {
    OramgTile t = tiles[tile];
    uint32_t k = t.begin + threadIdx.x;
    bool live = k < t.end;
    uint32_t id = live ? kept_point[k] : 0u;
    uint32_t r = live ? ranges[id] : 0u;
    // The direction and origin do not depend on the range: loaded now,
    // they arrive while the range does and the scan runs (each dependent
    // trip to memory is a good part of a small frame's time).
    float dir[3] = {0.0f, 0.0f, 0.0f}, org[3] = {0.0f, 0.0f, 0.0f};
    if (live) {
        for (int a = 0; a < 3; a++) {
            dir[a] = direction[3 * k + a];
            org[a] = s.has_origins ? origin[3 * k + a] : 0.0f;
        }
    }
    bool missing = live && r == 0;
    bool outside = live && r != 0 && (r < s.min_range_mm || r > s.max_range_mm);
    uint32_t valid = live && !missing && !outside ? 1u : 0u;

    bool wide = false;
    uint32_t stride = wide_slots * ORAMG_BLOCK;
    for (uint32_t i = range_begin + wide_slot * ORAMG_BLOCK + threadIdx.x; i < range_end; i += stride)
        wide |= ranges[i] > RANGE_FIELD;
    count(state, ORAMG_STATE_TOO_WIDE, wide);
    count(state, ORAMG_STATE_MISSING, missing);
    count(state, ORAMG_STATE_OUT_OF_RANGE, outside);

    uint32_t v = compacted_index(valid, status, tile, t, epoch, state);
    if (!live) return;
    if (!valid) {
        vertex_of_point[id] = ORAMG_NO_VERTEX;
        return;
    }
    vertex_of_point[id] = v;
    float rf = (float)r;  // exact: at most 20 bits
    for (int a = 0; a < 3; a++) vertices[3 * v + a] = __fadd_rn(__fmul_rn(rf, dir[a]), org[a]);
}

// Vertices of the kept points of tiles [first_tile, first_tile + gridDim.x)
// (see point_tile), one tile per block.
extern "C" __global__ void oramg_points(const uint32_t *ranges, const uint32_t *kept_point,
                                        const float *direction, const float *origin,
                                        const OramgTile *tiles, OramgFrameShape s,
                                        uint32_t first_tile, uint32_t epoch, uint32_t range_begin,
                                        uint32_t range_end, unsigned long long *status,
                                        uint32_t *state, uint32_t *vertex_of_point, float *vertices) {
    uint32_t tile = take_tile(&state[ORAMG_STATE_POINT_TICKET], first_tile);
    point_tile(ranges, kept_point, direction, origin, tiles, s, tile, tile - first_tile, gridDim.x,
               epoch, range_begin, range_end, status, state, vertex_of_point, vertices);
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

// A slot tile's candidate for this thread (plan data only, nothing of the
// frame): the tile, whether the slot holds a candidate, its point ids.
struct SlotCandidate {
    OramgTile t;
    bool has;
    uint32_t tri[3];
};

__device__ __forceinline__ SlotCandidate slot_candidate(const uint8_t *cells,
                                                        const uint32_t *unshift,
                                                        const uint32_t *seams,
                                                        const OramgTile *tiles,
                                                        const OramgFrameShape &s, uint32_t tile) {
    SlotCandidate sc;
    sc.t = tiles[tile];
    uint32_t c = sc.t.begin + threadIdx.x;
    sc.has = c < sc.t.end && candidate(s, cells, unshift, seams, c, sc.tri);
    return sc;
}

// Slot tile `tile` with its candidate `sc`: a candidate is emitted,
// remapped to vertex indices, when its three points have vertices and it
// spans no depth discontinuity; compacted in slot order. The corners'
// ranges are loaded with their vertex-map entries (one trip to memory,
// not two). `L2_ONLY`: the vertex map was written by other blocks of this
// launch (the fused kernel), so it is read past the SM's L1, which is not
// coherent with them.
template <bool L2_ONLY>
__device__ __forceinline__ void triangle_tile(const SlotCandidate &sc,
                                              const uint32_t *vertex_of_point,
                                              const uint32_t *ranges, const OramgFrameShape &s,
                                              uint32_t tile, uint32_t epoch,
                                              unsigned long long *status, uint32_t *state,
                                              uint32_t *triangles) {
    uint32_t vtx[3] = {0, 0, 0};
    uint32_t r[3] = {0, 0, 0};
    uint32_t valid = 0;
    bool dropped = false;
    if (sc.has) {
        for (int k = 0; k < 3; k++) {
            vtx[k] = L2_ONLY ? __ldcg(&vertex_of_point[sc.tri[k]]) : vertex_of_point[sc.tri[k]];
            r[k] = ranges[sc.tri[k]];
        }
        if (vtx[0] != ORAMG_NO_VERTEX && vtx[1] != ORAMG_NO_VERTEX && vtx[2] != ORAMG_NO_VERTEX) {
            dropped = discontinuous(r[0], r[1], r[2], s.max_range_ratio_permille);
            valid = dropped ? 0u : 1u;
        }
    }
    count(state, ORAMG_STATE_DISCONTINUOUS, dropped);
    uint32_t o = compacted_index(valid, status, tile, sc.t, epoch, state);
    if (!valid) return;
    for (int k = 0; k < 3; k++) triangles[3 * o + k] = vtx[k];
}

// Triangles of the candidate slots of tiles [first_tile, first_tile +
// gridDim.x) (see triangle_tile), one tile per block.
extern "C" __global__ void oramg_triangles(const uint8_t *cells, const uint32_t *unshift,
                                           const uint32_t *seams, const uint32_t *vertex_of_point,
                                           const uint32_t *ranges, const OramgTile *tiles,
                                           OramgFrameShape s, uint32_t first_tile, uint32_t epoch,
                                           unsigned long long *status, uint32_t *state,
                                           uint32_t *triangles) {
    uint32_t tile = take_tile(&state[ORAMG_STATE_TRIANGLE_TICKET], first_tile);
    SlotCandidate sc = slot_candidate(cells, unshift, seams, tiles, s, tile);
    triangle_tile<false>(sc, vertex_of_point, ranges, s, tile, epoch, status, state, triangles);
}

// A whole frame in one launch (small frames are bound by launch and
// memory latency, not traffic): `gridDim.x` persistent blocks, all
// resident at once (the host sizes the grid from the occupancy), block b
// taking tiles b, b + gridDim.x, … of the point chain, then meeting at a
// grid barrier until every point tile has written its vertex-map entries,
// then the same of the slot chain. A tile's look-back waits only on lower
// tiles, each held by a resident block that reaches it after its own lower
// tiles, so the static order cannot deadlock (the two-launch kernels need
// their ticket dispensers because their blocks need not all be resident).
// Each block fetches its first slot candidate (plan data) before the
// barrier, while other blocks finish their points. The same tile bodies,
// chains and look-backs as oramg_points over all point tiles followed by
// oramg_triangles over all slot tiles, so the same bytes. The block that
// leaves last resets the barrier for the next frame; a barrier that waits
// too long counts as a stalled look-back.
extern "C" __global__ void __launch_bounds__(ORAMG_BLOCK)
    oramg_frame(const uint32_t *ranges, const uint32_t *kept_point, const float *direction,
                const float *origin, const OramgTile *point_tiles, const uint8_t *cells,
                const uint32_t *unshift, const uint32_t *seams, const OramgTile *slot_tiles,
                OramgFrameShape s, uint32_t point_tile_count, uint32_t slot_tile_count,
                uint32_t epoch, unsigned long long *point_status,
                unsigned long long *slot_status, uint32_t *state, uint32_t *vertex_of_point,
                float *vertices, uint32_t *triangles) {
    for (uint32_t tile = blockIdx.x; tile < point_tile_count; tile += gridDim.x) {
        point_tile(ranges, kept_point, direction, origin, point_tiles, s, tile, tile,
                   point_tile_count, epoch, 0, s.points, point_status, state, vertex_of_point,
                   vertices);
        // Every thread's vertex-map and vertex writes are visible before
        // the tile counts as done.
        __threadfence();
        __syncthreads();
        if (threadIdx.x == 0) atomicAdd(&state[ORAMG_STATE_FRAME_POINTS_DONE], 1u);
    }
    uint32_t tile = blockIdx.x;
    SlotCandidate sc;
    if (tile < slot_tile_count) sc = slot_candidate(cells, unshift, seams, slot_tiles, s, tile);
    if (threadIdx.x == 0) {
        uint32_t polls = 0;
        while (*(volatile uint32_t *)&state[ORAMG_STATE_FRAME_POINTS_DONE] < point_tile_count) {
            if (++polls >= ORAMG_LOOKBACK_LIMIT) {
                atomicAdd(&state[ORAMG_STATE_STALLED], 1u);
                break;
            }
        }
        __threadfence();
    }
    __syncthreads();
    for (; tile < slot_tile_count; tile += gridDim.x) {
        if (tile != blockIdx.x) sc = slot_candidate(cells, unshift, seams, slot_tiles, s, tile);
        triangle_tile<true>(sc, vertex_of_point, ranges, s, tile, epoch, slot_status, state,
                            triangles);
        __syncthreads();  // the shared words of the scan are free again
    }
    if (threadIdx.x == 0 && atomicAdd(&state[ORAMG_STATE_FRAME_EXITS], 1u) == gridDim.x - 1) {
        // Every other block has left: nothing reads these any more.
        atomicExch(&state[ORAMG_STATE_FRAME_POINTS_DONE], 0u);
        atomicExch(&state[ORAMG_STATE_FRAME_EXITS], 0u);
    }
}
