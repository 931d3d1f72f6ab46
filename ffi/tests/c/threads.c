/*
 * threads.c — one finished plan shared by two threads, each with its own
 * frame, meshing the same packets over and over (built with
 * -fsanitize=thread in CI: the header promises a finished plan is
 * read-only, so no data race may be reported). Every mesh must equal the
 * one made before the threads started.
 *
 * With "rebegin" as the second argument a third thread begins the plan's
 * memory again and again while the two mesh (a caller's mistake): a begin
 * while a frame is meshed must be refused (ORAMG_E_STATE), a frame whose
 * plan was begun again must be refused too, and no ORAMG_OK mesh may
 * differ from the reference.
 *
 * Usage: threads [ROUNDS] [rebegin]. Prints "threads: all checks passed"
 * at the end; exits 1 on any failure.
 */
#include "oramg.h"

#include <pthread.h>
#include <stdatomic.h>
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
static int rebegin_mode;
static oramg_rig the_rig;
static void *plan_memory;
static size_t plan_bytes;
static atomic_int workers_done;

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
    int refused;
} worker;

static void *work(void *arg) {
    worker *w = arg;
    mesh m;
    mesh_alloc(&m);
    for (unsigned r = 0; r < rounds; r++) {
        oramg_status s = one_frame(w->frame, 9, &m);
        if (rebegin_mode && s == ORAMG_E_STATE) {
            w->refused++;
        } else if (s != ORAMG_OK || !same(&m, &reference)) {
            w->failures++;
        }
    }
    free(m.vertices);
    free(m.triangles);
    return NULL;
}

typedef struct {
    int begun, refused, other;
} rebeginner;

static void *rebegin(void *arg) {
    rebeginner *r = arg;
    while (!atomic_load(&workers_done)) {
        oramg_plan *again = NULL;
        oramg_status s = oramg_plan_begin(&the_rig, plan_memory, plan_bytes, &again);
        if (s == ORAMG_OK) r->begun++;
        else if (s == ORAMG_E_STATE) r->refused++;
        else r->other++;
    }
    return NULL;
}

int main(int argc, char **argv) {
    if (argc > 1) rounds = (unsigned)strtoul(argv[1], NULL, 10);
    rebegin_mode = argc > 2 && strcmp(argv[2], "rebegin") == 0;
    double elevation[BEAMS], motor[DONUTS];
    oramg_rig rig;
    size_t bytes = 0, scratch_bytes = 0, seam_bytes = 0, frame_bytes = 0;
    oramg_plan *p = NULL;
    if (oramg_init(ORAMG_ABI_VERSION) != ORAMG_OK) {
        printf("threads: oramg_init FAILED\n");
        return 1;
    }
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
    the_rig = rig;
    plan_memory = memory;
    plan_bytes = bytes;
    pthread_t ta, tb, tr;
    rebeginner r = {0};
    pthread_create(&ta, NULL, work, &a);
    pthread_create(&tb, NULL, work, &b);
    if (rebegin_mode) pthread_create(&tr, NULL, rebegin, &r);
    pthread_join(ta, NULL);
    pthread_join(tb, NULL);
    atomic_store(&workers_done, 1);
    if (rebegin_mode) pthread_join(tr, NULL);
    printf("%u rounds per thread, %u vertices per mesh; failures: %d and %d\n", rounds,
           reference.counts.vertices, a.failures, b.failures);
    if (rebegin_mode) {
        printf("re-begins: %d done, %d refused, %d other; frames refused: %d and %d\n",
               r.begun, r.refused, r.other, a.refused, b.refused);
        /* Each begin either done or refused (which one depends on where
         * the meshers are), nothing else; no mesh differs (above). */
        if (r.begun + r.refused == 0 || r.other != 0) a.failures++;
    }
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
