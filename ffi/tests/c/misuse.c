/*
 * misuse.c — the C boundary under hostile call sequences, built with
 * -fsanitize=address,undefined in CI (and plainly by `cargo test`): a frame
 * whose plan memory was begun again for a bigger rig (must be refused, not
 * written past), a frame of a plan begun again for the same rig, the size
 * queries after every failing call, packets of the next frame (counted),
 * wrong lengths, handles that are no objects.
 *
 * Prints "ok ..." per check, "FAILED: ..." per failure and
 * "misuse: all checks passed" at the end; exits 1 on any failure.
 */
#include "oramg.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

static void check(int ok, const char *what) {
    printf("%s %s\n", ok ? "ok" : "FAILED:", what);
    if (!ok) failures++;
}

static void expect(oramg_status got, oramg_status want, const char *what) {
    char text[ORAMG_MESSAGE_BYTES];
    oramg_error_message(got, text, sizeof text, NULL);
    if (got != want) {
        printf("FAILED: %s: got %u, want %u (%s)\n", what, (unsigned)got, (unsigned)want, text);
        failures++;
    } else {
        printf("ok %u %s: %s\n", (unsigned)want, what, text);
    }
}

/* Exactly `bytes` (rounded up to ORAMG_ALIGN) so AddressSanitizer sees a
 * write past the end of what the library was given. */
static void *aligned(size_t bytes) {
    size_t rounded = (bytes + ORAMG_ALIGN - 1) / ORAMG_ALIGN * ORAMG_ALIGN;
    return aligned_alloc(ORAMG_ALIGN, rounded ? rounded : ORAMG_ALIGN);
}

typedef struct {
    double elevation[ORAMG_MAX_BEAMS];
    double motor[ORAMG_MAX_DONUTS];
    oramg_rig rig;
} rig_storage;

static void thesis(rig_storage *r, uint32_t beams, uint32_t columns, uint32_t donuts) {
    expect(oramg_thesis_rig(beams, columns, donuts, 33.537, r->elevation, r->motor, &r->rig),
           ORAMG_OK, "thesis rig");
}

/* Begins and finishes a plan of `rig` in `memory` (`bytes` long). */
static oramg_plan *plan_in(const oramg_rig *rig, void *memory, size_t bytes, void **seams) {
    oramg_plan *plan = NULL;
    size_t scratch_bytes = 0, seam_bytes = 0;
    expect(oramg_plan_begin(rig, memory, bytes, &plan), ORAMG_OK, "plan begin");
    expect(oramg_plan_fine_bytes(plan, &scratch_bytes, &seam_bytes), ORAMG_OK, "fine bytes");
    void *scratch = aligned(scratch_bytes);
    *seams = aligned(seam_bytes);
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, *seams, seam_bytes), ORAMG_OK,
           "plan finish");
    free(scratch);
    return plan;
}

/* A legacy packet of 16 columns from `first`, 16 pixels, all valid. */
#define PIXELS 16
#define LEGACY_BYTES (16 * (16 + 12 * PIXELS + 4))
static void legacy_packet(uint8_t *p, uint16_t frame, uint16_t first, uint32_t columns) {
    memset(p, 0, LEGACY_BYTES);
    for (uint32_t i = 0; i < 16; i++) {
        uint8_t *col = p + i * (16 + 12 * PIXELS + 4);
        uint16_t m = (uint16_t)(first + i);
        uint32_t encoder = (uint32_t)m * (90112u / columns), valid = 0xFFFFFFFFu;
        memcpy(col + 8, &m, 2);
        memcpy(col + 10, &frame, 2);
        memcpy(col + 12, &encoder, 4);
        for (uint32_t b = 0; b < PIXELS; b++) {
            uint32_t range = 3000u + 7u * b + m;
            memcpy(col + 16 + 12 * b, &range, 4);
        }
        memcpy(col + 16 + 12 * PIXELS, &valid, 4);
    }
}

static void stale_frames(void) {
    rig_storage small, big;
    thesis(&small, 16, 256, 2);
    thesis(&big, 64, 2048, 8);
    size_t small_bytes = 0, big_bytes = 0, frame_bytes = 0;
    expect(oramg_plan_bytes(&small.rig, &small_bytes), ORAMG_OK, "small plan bytes");
    expect(oramg_plan_bytes(&big.rig, &big_bytes), ORAMG_OK, "big plan bytes");
    check(big_bytes > small_bytes, "the big rig needs more plan memory");
    /* One plan memory block, big enough for either rig. */
    void *plan_memory = aligned(big_bytes), *seams = NULL, *seams2 = NULL;
    oramg_plan *plan = plan_in(&small.rig, plan_memory, big_bytes, &seams);
    expect(oramg_frame_bytes(plan, &frame_bytes), ORAMG_OK, "frame bytes");
    void *frame_memory = aligned(frame_bytes);
    oramg_frame *frame = NULL;
    expect(oramg_frame_init(plan, frame_memory, frame_bytes, &frame), ORAMG_OK, "frame init");
    static uint8_t packet[LEGACY_BYTES];
    legacy_packet(packet, 1, 0, 256);
    expect(oramg_frame_push_packet(frame, 0, packet, LEGACY_BYTES), ORAMG_OK, "push");

    /* The plan memory is begun again for a bigger rig: the old frame's
     * arrays are far too small for it. */
    oramg_plan *again = plan_in(&big.rig, plan_memory, big_bytes, &seams2);
    check(again == plan, "the same plan memory holds the new plan");
    size_t big_frame_bytes = 0;
    expect(oramg_frame_bytes(again, &big_frame_bytes), ORAMG_OK, "big frame bytes");
    check(big_frame_bytes > frame_bytes + (1u << 20), "the big rig's frames need MBs more");
    static uint32_t ranges[64 * 2048];
    expect(oramg_frame_set_ranges(frame, 0, ranges, 64 * 2048), ORAMG_E_STATE,
           "set_ranges on a frame of the plan's earlier generation");
    expect(oramg_frame_reset(frame), ORAMG_E_STATE, "reset on a stale frame");
    expect(oramg_frame_push_packet(frame, 0, packet, LEGACY_BYTES), ORAMG_E_STATE,
           "push on a stale frame");
    uint32_t max_v = 0, max_t = 0;
    expect(oramg_mesh_limits(again, &max_v, &max_t), ORAMG_OK, "big mesh limits");
    float *vertices = malloc(12u * max_v);
    uint32_t *triangles = malloc(12u * max_t);
    oramg_counts counts;
    expect(oramg_frame_mesh(frame, vertices, max_v, triangles, max_t, &counts), ORAMG_E_STATE,
           "mesh on a stale frame");

    /* Begun again for the same rig: still a new generation. */
    free(seams2);
    oramg_plan *same = plan_in(&small.rig, plan_memory, big_bytes, &seams2);
    expect(oramg_frame_reset(frame), ORAMG_E_STATE, "a frame of an earlier plan of the same rig");
    expect(oramg_frame_init(same, frame_memory, frame_bytes, &frame), ORAMG_OK,
           "a new frame in the same memory");
    expect(oramg_frame_push_packet(frame, 0, packet, LEGACY_BYTES), ORAMG_OK, "push on it");
    free(vertices);
    free(triangles);
    free(frame_memory);
    free(seams);
    free(seams2);
    free(plan_memory);
}

static void truthful_sizes(void) {
    rig_storage r;
    thesis(&r, 16, 256, 2);
    size_t bytes = 0, scratch_bytes = 0, seam_bytes = 0, frame_bytes = 0;
    expect(oramg_plan_bytes(&r.rig, &bytes), ORAMG_OK, "plan bytes");
    void *memory = aligned(bytes);
    oramg_plan *plan = NULL;
    expect(oramg_plan_begin(&r.rig, memory, bytes - 1, &plan), ORAMG_E_BUFFER_TOO_SMALL,
           "plan memory one byte short");
    check(oramg_needed_size() == bytes, "needed size: the plan's bytes");
    expect(oramg_plan_begin(&r.rig, memory, bytes, &plan), ORAMG_OK, "plan begin");
    expect(oramg_plan_fine_bytes(plan, &scratch_bytes, &seam_bytes), ORAMG_OK, "fine bytes");
    void *scratch = aligned(scratch_bytes), *seams = aligned(seam_bytes);
    expect(oramg_plan_finish(plan, scratch, scratch_bytes - 1, seams, seam_bytes),
           ORAMG_E_BUFFER_TOO_SMALL, "seam scratch one byte short");
    check(oramg_needed_size() == scratch_bytes, "needed size: the scratch bytes");
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, seams, seam_bytes - 1),
           ORAMG_E_BUFFER_TOO_SMALL, "seams one byte short");
    check(oramg_needed_size() == seam_bytes, "needed size: the seam bytes");
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, seams, 0), ORAMG_E_BUFFER_TOO_SMALL,
           "seams of 0 bytes");
    check(oramg_needed_size() == seam_bytes, "needed size: still the seam bytes");
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, seams, seam_bytes), ORAMG_OK,
           "finish after the failures");
    expect(oramg_frame_bytes(plan, &frame_bytes), ORAMG_OK, "frame bytes");
    void *frame_memory = aligned(frame_bytes);
    oramg_frame *frame = NULL;
    expect(oramg_frame_init(plan, frame_memory, 16, &frame), ORAMG_E_BUFFER_TOO_SMALL,
           "frame memory of 16 bytes");
    check(oramg_needed_size() == frame_bytes, "needed size: the frame bytes");
    expect(oramg_frame_init(plan, frame_memory, frame_bytes, &frame), ORAMG_OK, "frame init");
    uint32_t max_v = 0, max_t = 0;
    expect(oramg_mesh_limits(plan, &max_v, &max_t), ORAMG_OK, "mesh limits");
    float *vertices = malloc(12u * max_v);
    uint32_t *triangles = malloc(12u * max_t);
    oramg_counts counts;
    expect(oramg_frame_mesh(frame, vertices, max_v - 1, triangles, max_t, &counts),
           ORAMG_E_BUFFER_TOO_SMALL, "one vertex short");
    check(oramg_needed_size() == max_v, "needed size: the vertices");
    expect(oramg_frame_mesh(frame, vertices, max_v, triangles, max_t - 1, &counts),
           ORAMG_E_BUFFER_TOO_SMALL, "one triangle short");
    check(oramg_needed_size() == max_t, "needed size: the triangles");

    /* Packets: next frame, wrong length, bad donut; every push counted
     * once (bad donuts are not pushes of this frame). */
    static uint8_t packet[LEGACY_BYTES];
    uint32_t pushed = 0;
    for (uint16_t first = 0; first < 256; first += 16) {
        legacy_packet(packet, 3, first, 256);
        expect(oramg_frame_push_packet(frame, first & 16 ? 1 : 0, packet, LEGACY_BYTES),
               ORAMG_OK, "push of frame 3");
        pushed++;
    }
    legacy_packet(packet, 4, 0, 256);
    expect(oramg_frame_push_packet(frame, 0, packet, LEGACY_BYTES), ORAMG_E_STATE,
           "a packet of the next frame");
    expect(oramg_frame_push_packet(frame, 1, packet, LEGACY_BYTES), ORAMG_E_STATE,
           "a packet of the next frame on donut 1");
    pushed += 2;
    for (size_t len = 0; len < LEGACY_BYTES + 2; len += LEGACY_BYTES / 3) {
        oramg_status s = oramg_frame_push_packet(frame, 0, packet, len);
        check(s == ORAMG_E_BAD_PACKET || (len == LEGACY_BYTES && s == ORAMG_E_STATE),
              "a packet of a wrong length is rejected");
        pushed++;
    }
    expect(oramg_frame_push_packet(frame, 2, packet, LEGACY_BYTES), ORAMG_E_BAD_ARGUMENT,
           "donut 2 of 2");
    expect(oramg_frame_mesh(frame, vertices, max_v, triangles, max_t, &counts), ORAMG_OK, "mesh");
    printf("pushed %u: taken %u rejected %u other frame %u\n", pushed, counts.packets_taken,
           counts.packets_rejected, counts.packets_other_frame);
    check(counts.packets_taken + counts.packets_rejected + counts.packets_other_frame == pushed,
          "taken + rejected + other frame = every packet pushed");
    check(counts.packets_other_frame == 2, "both next-frame packets counted");
    check(counts.columns_placed + counts.columns_dropped == 16 * counts.packets_taken,
          "placed + dropped = the taken packets' columns");

    /* Handles that are no objects. */
    uint64_t *junk = aligned(512);
    memset(junk, 0xA5, 512);
    expect(oramg_frame_reset((oramg_frame *)(void *)junk), ORAMG_E_STATE, "junk as a frame");
    expect(oramg_frame_reset((oramg_frame *)(void *)((char *)frame_memory + 8)),
           ORAMG_E_MISALIGNED, "a misaligned frame");
    expect(oramg_frame_reset(NULL), ORAMG_E_NULL, "a NULL frame");
    expect(oramg_mesh_limits((const oramg_plan *)(const void *)junk, &max_v, &max_t),
           ORAMG_E_STATE, "junk as a plan");
    expect(oramg_frame_reset((oramg_frame *)(void *)plan), ORAMG_E_STATE, "a plan as a frame");
    free(junk);
    free(vertices);
    free(triangles);
    free(frame_memory);
    free(scratch);
    free(seams);
    free(memory);
}

int main(void) {
    if (oramg_init(ORAMG_ABI_VERSION) != ORAMG_OK) {
        printf("misuse: oramg_init FAILED\n");
        return 1;
    }
    stale_frames();
    truthful_sizes();
    if (failures) {
        printf("misuse: %d checks FAILED\n", failures);
        return 1;
    }
    printf("misuse: all checks passed\n");
    return 0;
}
