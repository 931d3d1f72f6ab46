/*
 * plans64.c — the header's promises on many threads, under a counting
 * allocator (issue 35: the plans-in-use map allocated a node per plan,
 * 3 882–5 798 allocations for 12 threads × 200 frames):
 *
 *  1. 64 threads, each with its own plan and frame, all in calls at once:
 *     begin, finish, frame init, then ROUNDS frames of packets and a mesh
 *     each. No call may allocate: this program replaces malloc and its
 *     kin, and counts every allocation made on a thread while it is inside
 *     an oramg call. Every mesh must equal the one made before.
 *  2. A begin on memory that overlaps a plan in use — 16 bytes into it,
 *     while another thread meshes a frame of that plan — is refused with
 *     ORAMG_E_STATE, the message saying where.
 *
 * Usage: plans64 [ROUNDS]. Prints "plans64: all checks passed"; exits 1 on
 * any failure.
 */
#define _POSIX_C_SOURCE 200809L
#include "oramg.h"

#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* --- The counting allocator: glibc lets a program replace malloc; these
 * forward to glibc's own, counting the calls made inside an oramg call. */
extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
extern void *__libc_memalign(size_t, size_t);
extern void __libc_free(void *);

static _Thread_local int inside_oramg;
static atomic_long allocations_inside;

static void count(void) {
    if (inside_oramg) atomic_fetch_add(&allocations_inside, 1);
}
void *malloc(size_t n) {
    count();
    return __libc_malloc(n);
}
void *calloc(size_t n, size_t size) {
    count();
    return __libc_calloc(n, size);
}
void *realloc(void *p, size_t n) {
    count();
    return __libc_realloc(p, n);
}
void free(void *p) { __libc_free(p); }
void *memalign(size_t align, size_t n) {
    count();
    return __libc_memalign(align, n);
}
void *aligned_alloc(size_t align, size_t n) {
    count();
    return __libc_memalign(align, n);
}
int posix_memalign(void **out, size_t align, size_t n) {
    count();
    void *p = __libc_memalign(align, n);
    if (p == NULL) return ENOMEM;
    *out = p;
    return 0;
}

/* Every oramg call of the worker threads goes through this. */
#define CALL(expr) (inside_oramg = 1, s = (expr), inside_oramg = 0, s)

#define THREADS 64
#define BEAMS 16
#define COLUMNS 256
#define DONUTS 4
#define PIXELS 16
#define LEGACY_BYTES (16 * (16 + 12 * PIXELS + 4))

static unsigned rounds = 50;
static oramg_rig rig;
static size_t plan_bytes, scratch_bytes, seam_bytes, frame_bytes;
static uint32_t max_vertices, max_triangles;
static oramg_counts reference_counts;
static float *reference_vertices;
static pthread_barrier_t start_together;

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

/* One thread's memory, all allocated before it starts counting. */
typedef struct {
    void *plan_memory, *scratch, *seams, *frame_memory;
    float *vertices;
    uint32_t *triangles;
    uint8_t (*packets)[LEGACY_BYTES];
    int failures;
    unsigned meshes;
} worker;

static void *work(void *arg) {
    worker *w = arg;
    oramg_status s;
    oramg_plan *plan = NULL;
    oramg_frame *frame = NULL;
    oramg_counts counts;
    pthread_barrier_wait(&start_together);
    if (CALL(oramg_plan_begin(&rig, w->plan_memory, plan_bytes, &plan)) ||
        CALL(oramg_plan_finish(plan, w->scratch, scratch_bytes, w->seams, seam_bytes)) ||
        CALL(oramg_frame_init(plan, w->frame_memory, frame_bytes, &frame))) {
        w->failures++;
        return NULL;
    }
    for (unsigned r = 0; r < rounds; r++) {
        s = CALL(oramg_frame_reset(frame));
        for (uint32_t d = 0; d < DONUTS && s == ORAMG_OK; d++) {
            for (uint32_t k = 0; k < COLUMNS / 16 && s == ORAMG_OK; k++) {
                s = CALL(oramg_frame_push_packet(frame, d, w->packets[d * (COLUMNS / 16) + k],
                                                 LEGACY_BYTES));
            }
        }
        if (s == ORAMG_OK) {
            s = CALL(oramg_frame_mesh(frame, w->vertices, max_vertices, w->triangles,
                                      max_triangles, &counts));
        }
        if (s != ORAMG_OK || memcmp(&counts, &reference_counts, sizeof counts) != 0 ||
            memcmp(w->vertices, reference_vertices, 12u * counts.vertices) != 0) {
            w->failures++;
        } else {
            w->meshes++;
        }
    }
    return NULL;
}

/* --- 2: a begin 16 bytes into a plan a mesh call is using. */
#define BIG_BEAMS 128
#define BIG_COLUMNS 2048

static oramg_frame *big_frame;
static float *big_vertices;
static uint32_t *big_triangles, big_max_vertices, big_max_triangles;
static atomic_int big_meshing;
static oramg_status big_status;

static void *mesh_big(void *arg) {
    (void)arg;
    oramg_counts counts;
    atomic_store(&big_meshing, 1);
    big_status = oramg_frame_mesh(big_frame, big_vertices, big_max_vertices, big_triangles, big_max_triangles,
                     &counts);
    atomic_store(&big_meshing, 2);
    return NULL;
}

/* Returns 1 when the refusal was seen, 0 when the mesh ended before the
 * begin could be tried (inconclusive), -1 on a failure. */
static int overlap_once(void) {
    double elevation[BIG_BEAMS], motor[2];
    oramg_rig big;
    size_t bytes = 0, scratch = 0, seams = 0, fbytes = 0;
    oramg_plan *plan = NULL, *again = NULL;
    if (oramg_thesis_rig(BIG_BEAMS, BIG_COLUMNS, 2, 180.0, elevation, motor, &big) ||
        oramg_plan_bytes(&big, &bytes)) {
        printf("FAILED: the big rig\n");
        return -1;
    }
    unsigned char *memory = aligned(bytes + 64);
    if (oramg_plan_begin(&big, memory, bytes, &plan) ||
        oramg_plan_fine_bytes(plan, &scratch, &seams)) {
        return -1;
    }
    void *scratch_memory = aligned(scratch), *seam_memory = aligned(seams);
    if (oramg_plan_finish(plan, scratch_memory, scratch, seam_memory, seams) ||
        oramg_mesh_limits(plan, &big_max_vertices, &big_max_triangles) ||
        oramg_frame_bytes(plan, &fbytes)) {
        return -1;
    }
    void *frame_memory = aligned(fbytes);
    uint32_t *ranges = malloc(4u * BIG_BEAMS * BIG_COLUMNS);
    for (uint32_t i = 0; i < BIG_BEAMS * BIG_COLUMNS; i++) ranges[i] = 3000u + i % 1000u;
    big_vertices = malloc(12u * big_max_vertices);
    big_triangles = malloc(12u * big_max_triangles);
    if (oramg_frame_init(plan, frame_memory, fbytes, &big_frame) ||
        oramg_frame_set_ranges(big_frame, 0, ranges, BIG_BEAMS * BIG_COLUMNS) ||
        oramg_frame_set_ranges(big_frame, 1, ranges, BIG_BEAMS * BIG_COLUMNS)) {
        return -1;
    }
    /* The mesh call writes the caller's vertex array while it holds the
     * plan: its first vertex written (a sentinel before) proves the call
     * is inside. No sleep decides it: a begin that goes through once the
     * call has returned is inconclusive (retried on fresh memory: the
     * mesher makes no call on the overwritten plan), and one that goes
     * through while the call is still inside is the failure. */
    memset(big_vertices, 0xFF, 12u * big_max_vertices);
    atomic_store(&big_meshing, 0);
    pthread_t t;
    pthread_create(&t, NULL, mesh_big, NULL);
    const volatile uint32_t *first_vertex = (const volatile uint32_t *)big_vertices;
    while (first_vertex[0] == 0xFFFFFFFFu && atomic_load(&big_meshing) != 2) {
    }
    int result;
    oramg_status s = oramg_plan_begin(&big, memory + 16, bytes, &again);
    int still_meshing = atomic_load(&big_meshing) == 1;
    char text[ORAMG_MESSAGE_BYTES];
    oramg_error_message(s, text, sizeof text, NULL);
    if (s == ORAMG_E_STATE) {
        result = strstr(text, "16 bytes from its start") != NULL ? 1 : -1;
        if (result < 0) printf("FAILED: the refusal does not say where: %s\n", text);
    } else if (s == ORAMG_OK && !still_meshing) {
        printf("(the mesh (status %u) ended before the begin was tried: again)\n", big_status);
        result = 0;
    } else {
        printf("FAILED: a begin 16 bytes into a plan being meshed returned %u (%s)\n", s, text);
        result = -1;
    }
    pthread_join(t, NULL);
    free(ranges);
    free(big_vertices);
    free(big_triangles);
    free(frame_memory);
    free(seam_memory);
    free(scratch_memory);
    free(memory);
    return result;
}

int main(int argc, char **argv) {
    if (argc > 1) rounds = (unsigned)strtoul(argv[1], NULL, 10);
    double elevation[BEAMS], motor[DONUTS];
    oramg_plan *p = NULL;
    oramg_frame *f = NULL;
    /* The library's one allocation (its panic hook) comes with its first
     * call: counted here, it shows the counter sees the library's
     * allocations (the Rust allocator calls this program's malloc). */
    oramg_status s;
    if (CALL(oramg_init(ORAMG_ABI_VERSION)) != ORAMG_OK || atomic_load(&allocations_inside) < 1) {
        printf("FAILED: the counter did not see the first call's allocation\n");
        return 1;
    }
    atomic_store(&allocations_inside, 0);
    if (oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, 33.537, elevation, motor, &rig) ||
        oramg_plan_bytes(&rig, &plan_bytes)) {
        printf("FAILED: rig\n");
        return 1;
    }
    void *memory = aligned(plan_bytes);
    if (oramg_plan_begin(&rig, memory, plan_bytes, &p) ||
        oramg_plan_fine_bytes(p, &scratch_bytes, &seam_bytes)) {
        printf("FAILED: plan begin\n");
        return 1;
    }
    void *scratch = aligned(scratch_bytes), *seams = aligned(seam_bytes);
    if (oramg_plan_finish(p, scratch, scratch_bytes, seams, seam_bytes) ||
        oramg_mesh_limits(p, &max_vertices, &max_triangles) || oramg_frame_bytes(p, &frame_bytes)) {
        printf("FAILED: plan finish\n");
        return 1;
    }
    static uint8_t packets[DONUTS * (COLUMNS / 16)][LEGACY_BYTES];
    for (uint32_t d = 0; d < DONUTS; d++) {
        for (uint32_t k = 0; k < COLUMNS / 16; k++) {
            legacy_packet(packets[d * (COLUMNS / 16) + k], d, 9, (uint16_t)(16 * k));
        }
    }
    void *frame_memory = aligned(frame_bytes);
    reference_vertices = malloc(12u * max_vertices);
    uint32_t *triangles = malloc(12u * max_triangles);
    s = oramg_frame_init(p, frame_memory, frame_bytes, &f);
    for (uint32_t i = 0; i < DONUTS * (COLUMNS / 16) && s == ORAMG_OK; i++) {
        s = oramg_frame_push_packet(f, i / (COLUMNS / 16), packets[i], LEGACY_BYTES);
    }
    if (s || oramg_frame_mesh(f, reference_vertices, max_vertices, triangles, max_triangles,
                              &reference_counts) ||
        reference_counts.vertices < 1000) {
        printf("FAILED: the reference mesh\n");
        return 1;
    }
    free(triangles);
    free(frame_memory);
    free(scratch);
    free(seams);
    free(memory);

    /* 1: 64 plans in use on 64 threads. */
    static worker workers[THREADS];
    pthread_t threads[THREADS];
    pthread_barrier_init(&start_together, NULL, THREADS);
    for (int t = 0; t < THREADS; t++) {
        worker *w = &workers[t];
        w->plan_memory = aligned(plan_bytes);
        w->scratch = aligned(scratch_bytes);
        w->seams = aligned(seam_bytes);
        w->frame_memory = aligned(frame_bytes);
        w->vertices = malloc(12u * max_vertices);
        w->triangles = malloc(12u * max_triangles);
        w->packets = packets;
    }
    for (int t = 0; t < THREADS; t++) pthread_create(&threads[t], NULL, work, &workers[t]);
    int failures = 0;
    unsigned meshes = 0;
    for (int t = 0; t < THREADS; t++) {
        pthread_join(threads[t], NULL);
        failures += workers[t].failures;
        meshes += workers[t].meshes;
        free(workers[t].plan_memory);
        free(workers[t].scratch);
        free(workers[t].seams);
        free(workers[t].frame_memory);
        free(workers[t].vertices);
        free(workers[t].triangles);
    }
    long counted = atomic_load(&allocations_inside);
    printf("%d threads x %u frames: %u meshes equal the reference, %d failures, "
           "%ld allocations inside oramg calls\n",
           THREADS, rounds, meshes, failures, counted);
    if (failures || counted != 0 || meshes != THREADS * rounds) failures++;

    /* 2: overlapping begins refused (retried where the mesh ended before
     * the begin was tried: its timing is the scheduler's). */
    int overlap = 0;
    for (int attempt = 0; attempt < 20 && overlap == 0; attempt++) overlap = overlap_once();
    printf("overlapping begin: %s\n",
           overlap == 1 ? "refused while the plan was in use" : "NOT shown refused");
    if (overlap != 1) failures++;

    if (failures) {
        printf("plans64: FAILED\n");
        return 1;
    }
    printf("plans64: all checks passed\n");
    return 0;
}
