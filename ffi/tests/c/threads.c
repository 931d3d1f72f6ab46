/*
 * threads.c — one finished plan shared by two threads, each with its own
 * frame, meshing the same packets over and over (built with
 * -fsanitize=thread in CI: the header promises a finished plan is
 * read-only, so no data race may be reported). Every mesh must equal the
 * one made before the threads started.
 *
 * Usage: threads [ROUNDS]. Prints "threads: all checks passed" at the end;
 * exits 1 on any failure.
 */
#include "oramg.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BEAMS 16
#define COLUMNS 256
#define DONUTS 4
#define PIXELS 16
#define LEGACY_BYTES (16 * (16 + 12 * PIXELS + 4))

static const oramg_plan *plan;
static uint32_t max_vertices, max_triangles;
static unsigned rounds = 20;

static void *aligned(size_t bytes) {
    size_t rounded = (bytes + ORAMG_ALIGN - 1) / ORAMG_ALIGN * ORAMG_ALIGN;
    return aligned_alloc(ORAMG_ALIGN, rounded ? rounded : ORAMG_ALIGN);
}

static void legacy_packet(uint8_t *p, uint32_t d, uint16_t frame, uint16_t first) {
    memset(p, 0, LEGACY_BYTES);
    for (uint32_t i = 0; i < 16; i++) {
        uint8_t *col = p + i * (16 + 12 * PIXELS + 4);
        uint16_t m = (uint16_t)(first + i);
        uint32_t encoder = (uint32_t)m * (90112u / COLUMNS), valid = 0xFFFFFFFFu;
        memcpy(col + 8, &m, 2);
        memcpy(col + 10, &frame, 2);
        memcpy(col + 12, &encoder, 4);
        for (uint32_t b = 0; b < PIXELS; b++) {
            uint32_t k = d * 131u + m * 17u + b * 29u;
            uint32_t range = k % 97u == 0 ? 0 : 2000u + k % 700u;
            memcpy(col + 16 + 12 * b, &range, 4);
        }
        memcpy(col + 16 + 12 * PIXELS, &valid, 4);
    }
}

typedef struct {
    oramg_counts counts;
    float *vertices;
    uint32_t *triangles;
} mesh;

/* Feeds every packet of one frame into `frame` and meshes it into `out`. */
static oramg_status one_frame(oramg_frame *frame, uint16_t frame_id, mesh *out) {
    uint8_t packet[LEGACY_BYTES];
    oramg_status s = oramg_frame_reset(frame);
    for (uint32_t d = 0; d < DONUTS && s == ORAMG_OK; d++) {
        for (uint16_t first = 0; first < COLUMNS && s == ORAMG_OK; first += 16) {
            legacy_packet(packet, d, frame_id, first);
            s = oramg_frame_push_packet(frame, d, packet, LEGACY_BYTES);
        }
    }
    if (s != ORAMG_OK) return s;
    return oramg_frame_mesh(frame, out->vertices, max_vertices, out->triangles, max_triangles,
                            &out->counts);
}

static void mesh_alloc(mesh *m) {
    m->vertices = malloc(12u * max_vertices);
    m->triangles = malloc(12u * max_triangles);
}

static int same(const mesh *a, const mesh *b) {
    uint32_t t = a->counts.triangles_coarse + a->counts.triangles_seam;
    return memcmp(&a->counts, &b->counts, sizeof a->counts) == 0 &&
           memcmp(a->vertices, b->vertices, 12u * a->counts.vertices) == 0 &&
           memcmp(a->triangles, b->triangles, 12u * t) == 0;
}

static mesh reference;

typedef struct {
    oramg_frame *frame;
    int failures;
} worker;

static void *work(void *arg) {
    worker *w = arg;
    mesh m;
    mesh_alloc(&m);
    for (unsigned r = 0; r < rounds; r++) {
        oramg_status s = one_frame(w->frame, 9, &m);
        if (s != ORAMG_OK || !same(&m, &reference)) w->failures++;
    }
    free(m.vertices);
    free(m.triangles);
    return NULL;
}

int main(int argc, char **argv) {
    if (argc > 1) rounds = (unsigned)strtoul(argv[1], NULL, 10);
    double elevation[BEAMS], motor[DONUTS];
    oramg_rig rig;
    size_t bytes = 0, scratch_bytes = 0, seam_bytes = 0, frame_bytes = 0;
    oramg_plan *p = NULL;
    if (oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, 33.537, elevation, motor, &rig) ||
        oramg_plan_bytes(&rig, &bytes)) {
        printf("FAILED: rig\n");
        return 1;
    }
    void *memory = aligned(bytes);
    if (oramg_plan_begin(&rig, memory, bytes, &p) ||
        oramg_plan_fine_bytes(p, &scratch_bytes, &seam_bytes)) {
        printf("FAILED: plan begin\n");
        return 1;
    }
    void *scratch = aligned(scratch_bytes), *seams = aligned(seam_bytes);
    if (oramg_plan_finish(p, scratch, scratch_bytes, seams, seam_bytes) ||
        oramg_mesh_limits(p, &max_vertices, &max_triangles) ||
        oramg_frame_bytes(p, &frame_bytes)) {
        printf("FAILED: plan finish\n");
        return 1;
    }
    free(scratch);
    plan = p;
    void *memory_a = aligned(frame_bytes), *memory_b = aligned(frame_bytes);
    worker a = {0}, b = {0};
    if (oramg_frame_init(plan, memory_a, frame_bytes, &a.frame) ||
        oramg_frame_init(plan, memory_b, frame_bytes, &b.frame)) {
        printf("FAILED: frame init\n");
        return 1;
    }
    mesh_alloc(&reference);
    if (one_frame(a.frame, 9, &reference) != ORAMG_OK || reference.counts.vertices < 1000) {
        printf("FAILED: the reference mesh\n");
        return 1;
    }
    pthread_t ta, tb;
    pthread_create(&ta, NULL, work, &a);
    pthread_create(&tb, NULL, work, &b);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    printf("%u rounds per thread, %u vertices per mesh; failures: %d and %d\n", rounds,
           reference.counts.vertices, a.failures, b.failures);
    free(reference.vertices);
    free(reference.triangles);
    free(memory_a);
    free(memory_b);
    free(seams);
    free(memory);
    if (a.failures || b.failures) {
        printf("threads: FAILED\n");
        return 1;
    }
    printf("threads: all checks passed\n");
    return 0;
}
