/*
 * contract.c — checks the promises of oramg.h one by one: the status type
 * and codes, the text of oramg_error_message() for every rig field and for
 * buffers, the reserved fields, the packet profile (RNG19 packets give the
 * same mesh as legacy ones), the packet and column counters, the output
 * arrays' alignment, the out-parameters on failure, and that the rig's
 * tables may be freed after oramg_plan_begin().
 *
 * Usage: contract OUT — also writes the mesh of the RNG19 frame to OUT
 * (the oramg_counts struct, then the vertices and triangles) so the Rust
 * test can compare it with the Rust path's mesh of the same packets.
 * Prints "ok ..." per check, "FAILED: ..." per failure, and
 * "contract: all checks passed" at the end.
 */
#include "oramg.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The header's promises about sizes and types, checked by the compiler. */
_Static_assert(sizeof(oramg_status) == 4, "oramg_status is 32 bits");
_Static_assert((oramg_status)-1 > 0, "oramg_status is unsigned");
_Static_assert(sizeof(ORAMG_OK) == 4 && sizeof(ORAMG_E_PANIC) == 4, "codes are 32-bit");
_Static_assert(ORAMG_PROFILE_LEGACY == 0, "a zeroed rig reads legacy packets");
_Static_assert(sizeof(((oramg_rig *)0)->reserved) == 8, "two reserved words");
_Static_assert(sizeof(oramg_mount) == 112, "oramg_mount: 4 words, 9 + 3 doubles");

#define BEAMS 16
#define COLUMNS 256
#define DONUTS 6
#define PIXELS 16
#define LEGACY_BYTES (16 * (16 + 12 * PIXELS + 4))
#define RNG19_BYTES (64 + 16 * (12 + 12 * PIXELS))
#define FRAME_ID 7

static int failures = 0;
static const char *out_path;

static void check(int ok, const char *what) {
    if (ok) {
        printf("ok %s\n", what);
    } else {
        printf("FAILED: %s\n", what);
        failures++;
    }
}

static const char *message(oramg_status s) {
    static char text[ORAMG_MESSAGE_BYTES];
    size_t written = 0;
    if (oramg_error_message(s, text, sizeof text, &written) != ORAMG_OK ||
        written != strlen(text)) {
        printf("FAILED: the message of %u does not fit ORAMG_MESSAGE_BYTES\n", (unsigned)s);
        failures++;
    }
    return text;
}

/* `got` must be `want`, and its message must contain `text`. */
static void expect(oramg_status got, oramg_status want, const char *text, const char *what) {
    const char *m = message(got);
    if (got != want || (text && !strstr(m, text))) {
        printf("FAILED: %s: got %u, want %u; message \"%s\", want it to contain \"%s\"\n", what,
               (unsigned)got, (unsigned)want, m, text ? text : "");
        failures++;
    } else {
        printf("ok %u %s: %s\n", (unsigned)want, what, m);
    }
}

static void *aligned(size_t bytes) {
    size_t rounded = (bytes + ORAMG_ALIGN - 1) / ORAMG_ALIGN * ORAMG_ALIGN;
    return aligned_alloc(ORAMG_ALIGN, rounded ? rounded : ORAMG_ALIGN);
}

static void put16(uint8_t *p, uint16_t v) { memcpy(p, &v, 2); }
static void put32(uint8_t *p, uint32_t v) { memcpy(p, &v, 4); }

/* The scene: the range of beam b in column c of donut d (19 bits, some 0).
 * The Rust test computes the same. */
static uint32_t scene_range(uint32_t d, uint32_t c, uint32_t b) {
    uint32_t k = d * 131u + c * 17u + b * 29u;
    return k % 97u == 0 ? 0 : 2000u + k % 700u;
}

/* Column c of donut d is sent with an invalid status (the Rust test too). */
static int scene_invalid(uint32_t d, uint32_t c) { return c % 64u == 5u + d; }

/* A legacy packet of donut d: columns first.. first+15. */
static void legacy_packet(uint8_t *p, uint32_t d, uint16_t frame, uint16_t first) {
    memset(p, 0, LEGACY_BYTES);
    for (uint32_t i = 0; i < 16; i++) {
        uint8_t *col = p + i * (16 + 12 * PIXELS + 4);
        uint16_t m = (uint16_t)(first + i);
        put16(col + 8, m);
        put16(col + 10, frame);
        put32(col + 12, (uint32_t)m * (90112u / COLUMNS));
        for (uint32_t b = 0; b < PIXELS; b++) {
            put32(col + 16 + 12 * b, scene_range(d, m, b));
        }
        put32(col + 16 + 12 * PIXELS, scene_invalid(d, m) ? 0u : 0xFFFFFFFFu);
    }
}

/* The same columns as an RNG19_RFL8_SIG16_NIR16 packet. */
static void rng19_packet(uint8_t *p, uint32_t d, uint16_t frame, uint16_t first) {
    memset(p, 0, RNG19_BYTES);
    put16(p + 2, frame);
    for (uint32_t i = 0; i < 16; i++) {
        uint8_t *col = p + 32 + i * (12 + 12 * PIXELS);
        uint16_t m = (uint16_t)(first + i);
        put16(col + 8, m);
        put16(col + 10, scene_invalid(d, m) ? 0 : 1);
        for (uint32_t b = 0; b < PIXELS; b++) {
            /* The bits above the 19 of the range must be ignored. */
            put32(col + 12 + 12 * b, scene_range(d, m, b) | 0xFFF80000u);
            col[12 + 12 * b + 4] = 100;
        }
    }
}

typedef struct {
    void *plan_mem, *seams;
    oramg_plan *plan;
    void *frame_mem;
    oramg_frame *frame;
} built;

/* Builds a plan and a frame of `rig` (mounted as `mount` says, unless
 * NULL), whose tables (heap_rig) are scribbled over and freed as soon as
 * oramg_plan_begin has returned. */
static oramg_status build_mounted(const oramg_rig *rig, const oramg_mount *mount, built *out) {
    size_t bytes = 0, scratch_bytes = 0, seam_bytes = 0, frame_bytes = 0;
    memset(out, 0, sizeof *out);
    oramg_status s = mount ? oramg_plan_bytes_mounted(rig, mount, &bytes)
                           : oramg_plan_bytes(rig, &bytes);
    if (s != ORAMG_OK) return s;
    out->plan_mem = aligned(bytes);
    s = mount ? oramg_plan_begin_mounted(rig, mount, out->plan_mem, bytes, &out->plan)
              : oramg_plan_begin(rig, out->plan_mem, bytes, &out->plan);
    double *elevation = (double *)rig->elevation_deg, *motor = (double *)rig->motor_deg;
    for (uint32_t b = 0; b < rig->beams; b++) elevation[b] = NAN;
    for (uint32_t d = 0; d < rig->donuts; d++) motor[d] = NAN;
    free(elevation);
    free(motor);
    if (s != ORAMG_OK) return s;
    if ((s = oramg_plan_fine_bytes(out->plan, &scratch_bytes, &seam_bytes)) != ORAMG_OK) return s;
    void *scratch = aligned(scratch_bytes);
    out->seams = aligned(seam_bytes);
    s = oramg_plan_finish(out->plan, scratch, scratch_bytes, out->seams, seam_bytes);
    free(scratch);
    if (s != ORAMG_OK) return s;
    if ((s = oramg_frame_bytes(out->plan, &frame_bytes)) != ORAMG_OK) return s;
    out->frame_mem = aligned(frame_bytes);
    return oramg_frame_init(out->plan, out->frame_mem, frame_bytes, &out->frame);
}

static oramg_status build(const oramg_rig *rig, built *out) {
    return build_mounted(rig, NULL, out);
}

static void release(built *b) {
    free(b->frame_mem);
    free(b->seams);
    free(b->plan_mem);
}

typedef struct {
    oramg_counts counts;
    float *vertices;
    uint32_t *triangles;
    uint32_t max_vertices, max_triangles;
} mesh;

static oramg_status mesh_frame(const built *b, mesh *m) {
    oramg_status s = oramg_mesh_limits(b->plan, &m->max_vertices, &m->max_triangles);
    if (s != ORAMG_OK) return s;
    m->vertices = malloc(sizeof(float) * 3 * m->max_vertices);
    m->triangles = malloc(sizeof(uint32_t) * 3 * m->max_triangles);
    return oramg_frame_mesh(b->frame, m->vertices, m->max_vertices, m->triangles,
                            m->max_triangles, &m->counts);
}

/* The counts, vertices and triangles of `m`, for the Rust side to read. */
static void write_mesh(const char *path, const mesh *m) {
    FILE *out = fopen(path, "wb");
    check(out != NULL, "the mesh file opens");
    if (out) {
        uint32_t total = m->counts.triangles_coarse + m->counts.triangles_seam;
        fwrite(&m->counts, sizeof m->counts, 1, out);
        fwrite(m->vertices, sizeof(float) * 3, m->counts.vertices, out);
        fwrite(m->triangles, sizeof(uint32_t) * 3, total, out);
        fclose(out);
    }
}

static int same_mesh(const mesh *a, const mesh *b) {
    uint32_t ta = a->counts.triangles_coarse + a->counts.triangles_seam;
    return memcmp(&a->counts, &b->counts, sizeof a->counts) == 0 &&
           memcmp(a->vertices, b->vertices, sizeof(float) * 3 * a->counts.vertices) == 0 &&
           memcmp(a->triangles, b->triangles, sizeof(uint32_t) * 3 * ta) == 0;
}

/* Feeds every packet of the scene, in `profile`. */
static void feed(const built *b, uint32_t profile) {
    static uint8_t packet[LEGACY_BYTES > RNG19_BYTES ? LEGACY_BYTES : RNG19_BYTES];
    size_t bytes = profile == ORAMG_PROFILE_LEGACY ? LEGACY_BYTES : RNG19_BYTES;
    for (uint32_t d = 0; d < DONUTS; d++) {
        for (uint16_t first = 0; first < COLUMNS; first += 16) {
            if (profile == ORAMG_PROFILE_LEGACY) {
                legacy_packet(packet, d, FRAME_ID, first);
            } else {
                rng19_packet(packet, d, FRAME_ID, first);
            }
            oramg_status s = oramg_frame_push_packet(b->frame, d, packet, bytes);
            if (s != ORAMG_OK) expect(s, ORAMG_OK, NULL, "push a scene packet");
        }
    }
}

/* The thesis rig with its tables in heap memory, so they can be freed. */
static oramg_rig heap_rig(double **elevation, double **motor) {
    oramg_rig rig;
    *elevation = malloc(sizeof(double) * BEAMS);
    *motor = malloc(sizeof(double) * DONUTS);
    if (oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, 33.537, *elevation, *motor, &rig) != ORAMG_OK) {
        printf("FAILED: thesis rig\n");
        exit(1);
    }
    return rig;
}

static void rig_field_messages(const oramg_rig *good) {
    double elevation[ORAMG_MAX_BEAMS], azimuth[BEAMS] = {0}, motor[ORAMG_MAX_DONUTS];
    int32_t shift[BEAMS] = {0};
    size_t bytes = 0;
    memcpy(elevation, good->elevation_deg, sizeof(double) * BEAMS);
    memcpy(motor, good->motor_deg, sizeof(double) * DONUTS);
    oramg_rig r;
#define RIG_CASE(setup, status, text)                                                         \
    do {                                                                                      \
        r = *good;                                                                            \
        r.elevation_deg = elevation;                                                          \
        r.motor_deg = motor;                                                                  \
        memcpy(elevation, good->elevation_deg, sizeof(double) * BEAMS);                       \
        memcpy(motor, good->motor_deg, sizeof(double) * DONUTS);                              \
        memset(azimuth, 0, sizeof azimuth);                                                   \
        memset(shift, 0, sizeof shift);                                                       \
        setup;                                                                                \
        bytes = 12345;                                                                        \
        expect(oramg_plan_bytes(&r, &bytes), status, "oramg_plan_bytes: " text, #setup);      \
        check(bytes == 12345, "  *bytes untouched on failure");                               \
    } while (0)
    RIG_CASE(r.beams = 12, ORAMG_E_INVALID_RIG, "rig.beams: 12 is not a power of two");
    RIG_CASE(r.beams = 2 * ORAMG_MAX_BEAMS, ORAMG_E_INVALID_RIG, "rig.beams: 256 is outside 8..=128");
    RIG_CASE(r.beams = ORAMG_MIN_BEAMS / 2, ORAMG_E_INVALID_RIG, "rig.beams: 4 is outside 8..=128");
    RIG_CASE(r.columns = 100, ORAMG_E_INVALID_RIG, "rig.columns: 100 is not a power of two");
    RIG_CASE(r.columns = 2 * ORAMG_MAX_COLUMNS, ORAMG_E_INVALID_RIG,
             "rig.columns: 16384 is outside 256..=8192");
    RIG_CASE(r.donuts = 0, ORAMG_E_INVALID_RIG, "rig.donuts: 0 is outside 1..=64");
    RIG_CASE(r.donuts = ORAMG_MAX_DONUTS + 1, ORAMG_E_INVALID_RIG, "rig.donuts: 65 is outside 1..=64");
    RIG_CASE(elevation[5] = -91, ORAMG_E_INVALID_RIG,
             "rig.elevation_deg[5]: -91 is not strictly inside (-90, 90)");
    RIG_CASE(elevation[3] = NAN, ORAMG_E_INVALID_RIG, "rig.elevation_deg[3]: NaN is not a finite number");
    RIG_CASE(elevation[4] = elevation[3], ORAMG_E_INVALID_RIG,
             "rig.elevation_deg[4]: 9.03 breaks the strict order of rig.elevation_deg[3] = 9.03");
    RIG_CASE((r.azimuth_offset_deg = azimuth, azimuth[2] = 190), ORAMG_E_INVALID_RIG,
             "rig.azimuth_offset_deg[2]: 190 is outside [-180, 180]");
    RIG_CASE((r.azimuth_offset_deg = azimuth, azimuth[9] = INFINITY), ORAMG_E_INVALID_RIG,
             "rig.azimuth_offset_deg[9]: inf is not a finite number");
    RIG_CASE((r.column_shift = shift, shift[7] = -COLUMNS), ORAMG_E_INVALID_RIG,
             "rig.column_shift[7]: -256 is not smaller in magnitude than rig.columns");
    RIG_CASE(motor[2] = INFINITY, ORAMG_E_INVALID_RIG, "rig.motor_deg[2]: inf is not a finite number");
    RIG_CASE(r.beam_origin_offset_mm = -1, ORAMG_E_INVALID_RIG,
             "rig.beam_origin_offset_mm: -1 is not a finite number in [0, 1000)");
    RIG_CASE(r.min_range_mm = 0, ORAMG_E_INVALID_RIG, "rig.min_range_mm: 0 is below 1");
    RIG_CASE(r.max_range_mm = ORAMG_MAX_RANGE_MM + 1, ORAMG_E_INVALID_RIG,
             "rig.max_range_mm: 1048576 exceeds 1048575");
    RIG_CASE((r.min_range_mm = 5000, r.max_range_mm = 4000), ORAMG_E_INVALID_RIG,
             "rig.min_range_mm: 5000 exceeds rig.max_range_mm (4000)");
    RIG_CASE(r.max_range_ratio_permille = 999, ORAMG_E_INVALID_RIG,
             "rig.max_range_ratio_permille: 999 is neither 0 (off) nor at least 1000");
    RIG_CASE(r.max_seam_edge_deg = 0, ORAMG_E_INVALID_RIG, "rig.max_seam_edge_deg: 0 is not inside (0, 180]");
    RIG_CASE(r.pixels_per_column = 48, ORAMG_E_INVALID_RIG,
             "rig.pixels_per_column: 48 is not 16, 32, 64 or 128");
    RIG_CASE((r.pixels_per_column = 64, r.channel_offset = 3, r.channel_stride = 5),
             ORAMG_E_INVALID_RIG,
             "rig.channel_offset + rig.channel_stride * (rig.beams - 1) = 3 + 5 * 15 is not below "
             "64 pixels per column");
    RIG_CASE(r.packet_profile = 13, ORAMG_E_INVALID_RIG,
             "rig.packet_profile: 13 is not one of the ORAMG_PROFILE_* values (0..=12)");
    RIG_CASE(r.reserved[0] = 1, ORAMG_E_RESERVED, "rig.reserved[0]: 1 must be 0");
    RIG_CASE(r.reserved[1] = 3, ORAMG_E_RESERVED, "rig.reserved[1]: 3 must be 0");
    RIG_CASE(r.elevation_deg = NULL, ORAMG_E_NULL, "rig.elevation_deg is NULL");
    RIG_CASE(r.motor_deg = NULL, ORAMG_E_NULL, "rig.motor_deg is NULL");
#undef RIG_CASE

    /* The limits themselves are accepted. */
    for (uint32_t b = 0; b < ORAMG_MAX_BEAMS; b++) elevation[b] = 60.0 - b * (120.0 / ORAMG_MAX_BEAMS);
    for (uint32_t d = 0; d < ORAMG_MAX_DONUTS; d++) motor[d] = d * 3.0;
    r = *good;
    r.elevation_deg = elevation;
    r.motor_deg = motor;
    r.beams = ORAMG_MAX_BEAMS;
    r.columns = ORAMG_MAX_COLUMNS;
    r.donuts = ORAMG_MAX_DONUTS;
    expect(oramg_plan_bytes(&r, &bytes), ORAMG_OK, NULL, "the grid limits are valid");
    r.beams = ORAMG_MIN_BEAMS;
    r.columns = ORAMG_MIN_COLUMNS;
    r.donuts = ORAMG_MIN_DONUTS;
    r.pixels_per_column = 16; /* 0 would mean 8, which no packet has */
    expect(oramg_plan_bytes(&r, &bytes), ORAMG_OK, NULL, "the smallest grid is valid");

    /* oramg_plan_begin reports the same, with its own name. */
    r = *good;
    r.reserved[1] = 2;
    oramg_plan *plan = (oramg_plan *)&r; /* a sentinel: must stay */
    static _Alignas(16) unsigned char memory[64];
    expect(oramg_plan_begin(&r, memory, sizeof memory, &plan), ORAMG_E_RESERVED,
           "oramg_plan_begin: rig.reserved[1]: 2 must be 0", "plan_begin, reserved");
    check(plan == (oramg_plan *)&r, "  *plan untouched on failure");
    expect(oramg_thesis_rig(BEAMS, 1000, DONUTS, 33.537, elevation, motor, &r),
           ORAMG_E_INVALID_RIG, "oramg_thesis_rig: columns: 1000 is not a power of two",
           "thesis rig, columns not a power of two");
    expect(oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, NAN, elevation, motor, &r),
           ORAMG_E_INVALID_RIG, "oramg_thesis_rig: motor_deg[0]: NaN is not a finite number",
           "thesis rig, NaN step");
}

static void error_message_rules(void) {
    oramg_rig bad;
    double e[BEAMS], m[DONUTS];
    size_t bytes = 0, written = 0;
    char small[10];
    oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, 33.537, e, m, &bad);
    bad.beams = 12;
    oramg_status s = oramg_plan_bytes(&bad, &bytes);
    const char *full = "oramg_plan_bytes: rig.beams: 12 is not a power of two";
    expect(s, ORAMG_E_INVALID_RIG, full, "the failure to describe");
    check(strcmp(message(s), full) == 0, "the whole message, exactly");
    /* Truncation: as much as fits, NUL-terminated, and the full length. */
    memset(small, 'x', sizeof small);
    check(oramg_error_message(s, small, sizeof small, &written) == ORAMG_E_BUFFER_TOO_SMALL,
          "a 10-byte buffer is too small");
    check(written == strlen(full) && strlen(small) == 9 && strncmp(small, full, 9) == 0,
          "  truncated to 9 characters, written = the full length");
    written = 0;
    check(oramg_error_message(s, NULL, 0, &written) == ORAMG_E_BUFFER_TOO_SMALL &&
              written == strlen(full),
          "NULL buffer of length 0 asks for the length");
    written = 777;
    check(oramg_error_message(s, NULL, 5, &written) == ORAMG_E_NULL && written == 777,
          "NULL buffer of length 5 is ORAMG_E_NULL, *written untouched");
    check(oramg_error_message(s, small, sizeof small, NULL) == ORAMG_E_BUFFER_TOO_SMALL,
          "written may be NULL");
    /* Asking does not change the record: the same text again. */
    check(strcmp(message(s), full) == 0, "the message survives being asked for");
    /* Another status gets its generic text. */
    check(strcmp(message(ORAMG_E_NULL), oramg_status_str(ORAMG_E_NULL)) == 0,
          "another status: the generic text");
    check(strcmp(message(4242), "unknown status 4242") == 0, "an unknown status");
    check(strcmp(message(ORAMG_OK), "ok") == 0, "ORAMG_OK");
    /* A success since: the generic text. */
    bad.beams = BEAMS;
    expect(oramg_plan_bytes(&bad, &bytes), ORAMG_OK, NULL, "a success");
    check(strcmp(message(ORAMG_E_INVALID_RIG), oramg_status_str(ORAMG_E_INVALID_RIG)) == 0,
          "after a success, the generic text");

    /* Buffers too small: which one and how big; needed size kept. */
    static _Alignas(16) unsigned char memory[256];
    oramg_plan *plan = NULL;
    char want[128];
    snprintf(want, sizeof want, "oramg_plan_begin: bytes: 256 bytes given, %zu needed", bytes);
    expect(oramg_plan_begin(&bad, memory, sizeof memory, &plan), ORAMG_E_BUFFER_TOO_SMALL, want,
           "plan memory too small");
    check(oramg_needed_size() == bytes, "  oramg_needed_size is the plan's bytes");
    oramg_error_message(ORAMG_E_BUFFER_TOO_SMALL, small, 2, &written);
    check(oramg_needed_size() == bytes, "  oramg_error_message does not change it");
    expect(oramg_plan_begin(&bad, memory + 8, sizeof memory, &plan), ORAMG_E_MISALIGNED,
           "is not aligned to ORAMG_ALIGN (16 bytes)", "misaligned plan memory");
    expect(oramg_plan_begin(&bad, NULL, sizeof memory, &plan), ORAMG_E_NULL,
           "oramg_plan_begin: memory is NULL", "NULL plan memory");
}

static void profiles_and_counters(void) {
    double *elevation, *motor;
    built legacy, rng19;
    /* The rig's tables are freed right after oramg_plan_begin (in build):
     * the plans copied them. */
    oramg_rig rig = heap_rig(&elevation, &motor);
    rig.packet_profile = ORAMG_PROFILE_LEGACY;
    expect(build(&rig, &legacy), ORAMG_OK, NULL, "legacy plan and frame, tables freed after begin");
    rig = heap_rig(&elevation, &motor);
    rig.packet_profile = ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16;
    expect(build(&rig, &rng19), ORAMG_OK, NULL, "RNG19 plan and frame, tables freed after begin");

    mesh a, b;
    feed(&legacy, ORAMG_PROFILE_LEGACY);
    feed(&rng19, ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16);
    expect(mesh_frame(&legacy, &a), ORAMG_OK, NULL, "legacy mesh");
    expect(mesh_frame(&rng19, &b), ORAMG_OK, NULL, "RNG19 mesh");
    printf("RNG19 frame: %u vertices, %u triangles, %u columns placed, %u dropped\n",
           b.counts.vertices, b.counts.triangles_coarse + b.counts.triangles_seam,
           b.counts.columns_placed, b.counts.columns_dropped);
    check(b.counts.vertices > 1000 && b.counts.triangles_coarse > 1000, "the RNG19 mesh is not empty");
    check(same_mesh(&a, &b), "RNG19 packets give the legacy packets' mesh, byte for byte");
    check(b.counts.packets_taken == DONUTS * COLUMNS / 16 && b.counts.packets_rejected == 0 &&
              b.counts.packets_other_frame == 0,
          "every scene packet taken");
    check(b.counts.columns_dropped == DONUTS * (COLUMNS / 64) &&
              b.counts.columns_placed == DONUTS * COLUMNS - b.counts.columns_dropped,
          "the invalid columns are the dropped ones");

    static uint8_t packet[LEGACY_BYTES];
    rng19_packet(packet, 0, FRAME_ID, 0);
    expect(oramg_frame_push_packet(legacy.frame, 0, packet, RNG19_BYTES), ORAMG_E_BAD_PACKET,
           "bytes: 3328, but the plan's LEGACY packets of 16 pixels per column have 3392",
           "an RNG19 packet into a legacy plan");
    legacy_packet(packet, 0, FRAME_ID, 0);
    expect(oramg_frame_push_packet(rng19.frame, 0, packet, LEGACY_BYTES), ORAMG_E_BAD_PACKET,
           "bytes: 3392, but the plan's RNG19_RFL8_SIG16_NIR16 packets of 16 pixels per column "
           "have 3328",
           "a legacy packet into an RNG19 plan");

    write_mesh(out_path, &b);

    /* The counters: every packet and every column accounted for. */
    oramg_counts c;
    expect(oramg_frame_reset(rng19.frame), ORAMG_OK, NULL, "reset");
    expect(oramg_frame_mesh(rng19.frame, b.vertices, b.max_vertices, b.triangles, b.max_triangles, &c),
           ORAMG_OK, NULL, "mesh an empty frame");
    check(c.packets_taken == 0 && c.packets_rejected == 0 && c.packets_other_frame == 0 &&
              c.columns_placed == 0 && c.columns_dropped == 0 && c.vertices == 0,
          "reset clears every counter");
    rng19_packet(packet, 1, FRAME_ID, 64); /* column 70 invalid (donut 1) */
    put16(packet + 32 + 2 * (12 + 12 * PIXELS) + 8, 5000); /* column 2: id past the columns */
    expect(oramg_frame_push_packet(rng19.frame, 1, packet, RNG19_BYTES), ORAMG_OK, NULL,
           "a packet with an invalid column and a bad measurement_id");
    expect(oramg_frame_push_packet(rng19.frame, 1, packet, RNG19_BYTES), ORAMG_OK, NULL,
           "the same packet again (duplicates)");
    expect(oramg_frame_push_packet(rng19.frame, 1, packet, 100), ORAMG_E_BAD_PACKET,
           "bytes: 100", "a truncated packet");
    rng19_packet(packet, 1, FRAME_ID + 1, 80);
    expect(oramg_frame_push_packet(rng19.frame, 1, packet, RNG19_BYTES), ORAMG_E_STATE,
           "donut 1: packet of frame_id 8 while frame_id 7 is being assembled: not taken "
           "(counted in packets_other_frame)",
           "a packet of the next frame");
    expect(oramg_frame_push_packet(rng19.frame, DONUTS, packet, RNG19_BYTES), ORAMG_E_BAD_ARGUMENT,
           "donut: 6 is not below the rig's 6 donuts", "a donut out of range (not counted)");
    expect(oramg_frame_mesh(rng19.frame, b.vertices, b.max_vertices, b.triangles, b.max_triangles, &c),
           ORAMG_OK, NULL, "mesh");
    printf("counts: taken %u, rejected %u, other frame %u, placed %u, dropped %u\n",
           c.packets_taken, c.packets_rejected, c.packets_other_frame, c.columns_placed,
           c.columns_dropped);
    check(c.packets_taken == 2 && c.packets_rejected == 1 && c.packets_other_frame == 1,
          "packets: 2 taken, 1 rejected, 1 of another frame");
    check(c.columns_placed == 14 && c.columns_dropped == 2 + 16,
          "columns: 14 placed; dropped: 1 invalid + 1 bad id, then 16 again");
    check(c.columns_placed + c.columns_dropped == ORAMG_COLUMNS_PER_PACKET * c.packets_taken,
          "every column of a taken packet placed or dropped");
    expect(oramg_frame_reset(rng19.frame), ORAMG_OK, NULL, "reset for the next frame");
    expect(oramg_frame_push_packet(rng19.frame, 1, packet, RNG19_BYTES), ORAMG_OK, NULL,
           "the other frame's packet, pushed again after the reset, is taken");

    /* Legacy columns carry their own frame_id: one of another frame inside
     * a taken packet is dropped, and counted. */
    expect(oramg_frame_reset(legacy.frame), ORAMG_OK, NULL, "legacy reset");
    legacy_packet(packet, 2, FRAME_ID, 16); /* columns 16..31: all valid */
    put16(packet + 3 * (16 + 12 * PIXELS + 4) + 10, FRAME_ID + 1);
    expect(oramg_frame_push_packet(legacy.frame, 2, packet, LEGACY_BYTES), ORAMG_OK, NULL,
           "a legacy packet with a column of another frame");
    expect(oramg_frame_mesh(legacy.frame, a.vertices, a.max_vertices, a.triangles, a.max_triangles, &c),
           ORAMG_OK, NULL, "mesh");
    check(c.packets_taken == 1 && c.columns_placed == 15 && c.columns_dropped == 1,
          "the other frame's column is counted in columns_dropped");

    /* Output arrays: alignment, overlap, capacities; *counts untouched. */
    oramg_counts sentinel;
    memset(&sentinel, 0xAB, sizeof sentinel);
    c = sentinel;
    float *odd = (float *)((char *)a.vertices + 2);
    expect(oramg_frame_mesh(legacy.frame, odd, a.max_vertices - 1, a.triangles, a.max_triangles, &c),
           ORAMG_E_MISALIGNED, "vertices (0x", "vertices not aligned to alignof(float)");
    check(strstr(message(ORAMG_E_MISALIGNED), "is not aligned to alignof(float) (4 bytes)") != NULL,
          "  the message states the alignment");
    uint32_t *shared = (uint32_t *)a.vertices;
    expect(oramg_frame_mesh(legacy.frame, a.vertices, a.max_vertices, shared, a.max_triangles, &c),
           ORAMG_E_BAD_ARGUMENT, "overlap", "vertices and triangles overlap");
    char want[160];
    snprintf(want, sizeof want, "triangle_capacity: %u triangles given, %u needed",
             a.max_triangles - 1, a.max_triangles);
    expect(oramg_frame_mesh(legacy.frame, a.vertices, a.max_vertices, a.triangles,
                            a.max_triangles - 1, &c),
           ORAMG_E_BUFFER_TOO_SMALL, want, "triangle capacity one short");
    check(oramg_needed_size() == a.max_triangles, "  needed size: the triangles");
    check(memcmp(&c, &sentinel, sizeof c) == 0, "*counts untouched on failure");
    uint32_t mv = 99;
    expect(oramg_mesh_limits(legacy.plan, &mv, NULL), ORAMG_E_NULL,
           "oramg_mesh_limits: max_triangles is NULL", "mesh limits, NULL max_triangles");
    check(mv == 99, "  max_vertices untouched");
    size_t sb = 99;
    expect(oramg_plan_fine_bytes(legacy.plan, &sb, NULL), ORAMG_E_NULL, "seam_bytes is NULL",
           "fine bytes, NULL seam_bytes");
    check(sb == 99, "  scratch_bytes untouched");
    static uint32_t ranges[COLUMNS * BEAMS];
    ranges[77] = ORAMG_MAX_RANGE_MM + 1;
    expect(oramg_frame_set_ranges(legacy.frame, 0, ranges, COLUMNS * BEAMS), ORAMG_E_BAD_RANGE,
           "ranges[77]: 1048576 exceeds 1048575", "a range past 20 bits");
    expect(oramg_frame_set_ranges(legacy.frame, 0, ranges, 5), ORAMG_E_BAD_ARGUMENT,
           "count: 5, but a donut has columns * beams = 4096 ranges", "a wrong range count");

    /* Handles. */
    static _Alignas(16) unsigned char junk[256];
    expect(oramg_frame_reset((oramg_frame *)junk), ORAMG_E_STATE, "holds no frame",
           "memory that holds no frame");
    expect(oramg_frame_reset((oramg_frame *)(junk + 4)), ORAMG_E_MISALIGNED,
           "is not aligned to ORAMG_ALIGN (16 bytes), so it is no oramg_frame", "a misaligned frame handle");
    oramg_gpu *gpu = (oramg_gpu *)junk;
    oramg_status gs = oramg_gpu_create(NULL, &gpu);
    expect(gs, ORAMG_E_NULL, "oramg_gpu_create: plan is NULL", "GPU of a NULL plan");
    check(gpu == NULL, "  *gpu is NULL on failure");
    if (!oramg_gpu_built()) {
        gpu = (oramg_gpu *)junk;
        expect(oramg_gpu_create(legacy.plan, &gpu), ORAMG_E_GPU_UNAVAILABLE,
               "built without the CUDA backend", "GPU without the backend");
        check(gpu == NULL, "  *gpu is NULL on failure");
    }
    oramg_gpu_destroy(NULL);
    check(strstr(message(oramg_gpu_built() ? ORAMG_E_NULL : ORAMG_E_GPU_UNAVAILABLE),
                 "oramg_gpu_create") != NULL,
          "oramg_gpu_destroy leaves the last failure as it was");
    gpu = (oramg_gpu *)junk;
    expect(oramg_gpu_create_with_memory(legacy.plan, 7, &gpu), ORAMG_E_BAD_ARGUMENT,
           "memory: 7 is none of ORAMG_GPU_MEMORY_AUTO (0)", "an unknown GPU memory");
    check(gpu == NULL, "  *gpu is NULL on failure");
    expect(oramg_gpu_create_with_memory(NULL, ORAMG_GPU_MEMORY_MAPPED, &gpu), ORAMG_E_NULL,
           "plan is NULL", "a mapped GPU of a NULL plan");
    oramg_gpu_memory mode = 99;
    expect(oramg_gpu_memory_mode(NULL, &mode), ORAMG_E_NULL, "gpu is NULL",
           "the memory of a NULL GPU");
    check(mode == 99, "  *memory is untouched on failure");
    if (!oramg_gpu_built()) {
        gpu = (oramg_gpu *)junk;
        expect(oramg_gpu_create_with_memory(legacy.plan, ORAMG_GPU_MEMORY_MAPPED, &gpu),
               ORAMG_E_GPU_UNAVAILABLE, "built without the CUDA backend",
               "a mapped GPU without the backend");
        check(gpu == NULL, "  *gpu is NULL on failure");
    }

    free(a.vertices);
    free(a.triangles);
    free(b.vertices);
    free(b.triangles);
    release(&legacy);
    release(&rng19);
}

static void failed_plans(void) {
    /* A rig whose beams all look up: its caps cannot be stitched, and the
     * plan can never be finished after that. */
    double up[BEAMS], m[DONUTS];
    oramg_rig sky;
    oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, 33.537, up, m, &sky);
    for (int b = 0; b < BEAMS; b++) up[b] = 30.0 - b;
    size_t bytes = 0, scratch_bytes = 0, seam_bytes = 0;
    expect(oramg_plan_bytes(&sky, &bytes), ORAMG_OK, NULL, "sky rig size");
    void *mem = aligned(bytes);
    oramg_plan *plan = NULL;
    expect(oramg_plan_begin(&sky, mem, bytes, &plan), ORAMG_OK, NULL, "sky rig coarse stage");
    expect(oramg_plan_fine_bytes(plan, &scratch_bytes, &seam_bytes), ORAMG_OK, NULL, "sizes");
    void *scratch = aligned(scratch_bytes), *seams = aligned(seam_bytes);
    expect(oramg_plan_finish(plan, scratch, scratch_bytes - 1, seams, seam_bytes),
           ORAMG_E_BUFFER_TOO_SMALL, "scratch_bytes: ", "scratch one byte short (may retry)");
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, seams, seam_bytes - 1),
           ORAMG_E_BUFFER_TOO_SMALL, "seam_bytes: ", "seams one byte short (may retry)");
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, seams, seam_bytes), ORAMG_E_FINE_MESH,
           "oramg_plan_finish: fine mesh: beam elevations must include both positive and negative",
           "the sky rig cannot be stitched");
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, seams, seam_bytes), ORAMG_E_STATE,
           "oramg_plan_finish failed on it", "a failed plan cannot be finished again");
    size_t fb = 5;
    expect(oramg_frame_bytes(plan, &fb), ORAMG_E_STATE, "oramg_frame_bytes: plan: oramg_plan_finish failed",
           "nor used");
    check(fb == 5, "  *bytes untouched");
    free(scratch);
    free(seams);
    free(mem);
}

/* oramg_mount: every field's check, a zero mount is the plain plan, and a
 * lever arm's mesh is written to OUT.mounted for the Rust side to compare
 * with the core's plan of the same rig. */
static void mounts(const oramg_rig *good) {
    oramg_mount m;
    size_t bytes = 0, plain = 0;
    expect(oramg_plan_bytes(good, &plain), ORAMG_OK, NULL, "plan bytes");
    expect(oramg_plan_bytes_mounted(good, NULL, &bytes), ORAMG_E_NULL,
           "oramg_plan_bytes_mounted: mount", "no mount");
#define MOUNT_CASE(edit, status, text)                                  \
    do {                                                                \
        memset(&m, 0, sizeof m);                                        \
        m.struct_size = sizeof m;                                       \
        edit;                                                           \
        expect(oramg_plan_bytes_mounted(good, &m, &bytes), status, text, \
               "mount: " #edit);                                        \
    } while (0)
    MOUNT_CASE(m.struct_size = 8, ORAMG_E_BAD_ARGUMENT,
               "mount.struct_size: 8 is not sizeof(oramg_mount)");
    MOUNT_CASE(m.reserved[1] = 4, ORAMG_E_RESERVED, "mount.reserved[1]: 4 must be 0");
    MOUNT_CASE(m.lever_arm_mm[2] = 1500.0, ORAMG_E_INVALID_RIG,
               "mount.lever_arm_mm[2]: 1500 is not a finite number within");
    MOUNT_CASE(m.lever_arm_mm[0] = NAN, ORAMG_E_INVALID_RIG, "mount.lever_arm_mm[0]: NaN");
    MOUNT_CASE(m.rotation[0][0] = 2.0, ORAMG_E_INVALID_RIG, "mount.rotation: not a proper rotation");
    MOUNT_CASE(m.seam_parallax_range_mm = ORAMG_MAX_RANGE_MM + 1, ORAMG_E_INVALID_RIG,
               "mount.seam_parallax_range_mm: 1048576");
    MOUNT_CASE((void)0, ORAMG_OK, NULL);
    check(bytes == plain, "a mount needs no more plan memory");
#undef MOUNT_CASE

    double *elevation, *motor;
    built plain_plan, zero, lever;
    mesh a, b, c;
    oramg_rig rig = heap_rig(&elevation, &motor);
    expect(build(&rig, &plain_plan), ORAMG_OK, NULL, "plain plan");
    memset(&m, 0, sizeof m);
    m.struct_size = sizeof m;
    rig = heap_rig(&elevation, &motor);
    expect(build_mounted(&rig, &m, &zero), ORAMG_OK, NULL, "zero mount: thesis mounting, no lever arm");
    /* The thesis mounting given as rows, with a lever arm. */
    const double thesis[3][3] = {{0, 0, 1}, {0, 1, 0}, {-1, 0, 0}};
    memcpy(m.rotation, thesis, sizeof thesis);
    m.lever_arm_mm[0] = 50.0;
    m.lever_arm_mm[1] = -20.0;
    m.lever_arm_mm[2] = 10.0;
    rig = heap_rig(&elevation, &motor);
    expect(build_mounted(&rig, &m, &lever), ORAMG_OK, NULL, "lever arm (50, -20, 10) mm");
    /* A parallax range far too near for its lever arm (1 mm for 1 m):
     * refused at begin, naming both (it was taken there and failed at
     * finish, blaming the beam elevations). */
    oramg_mount near = m;
    near.lever_arm_mm[0] = 1000.0;
    near.lever_arm_mm[1] = 0.0;
    near.lever_arm_mm[2] = 0.0;
    near.seam_parallax_range_mm = 1;
    built refused;
    rig = heap_rig(&elevation, &motor);
    expect(build_mounted(&rig, &near, &refused), ORAMG_E_INVALID_RIG,
           "oramg_plan_begin_mounted: mount.lever_arm_mm and mount.seam_parallax_range_mm: the "
           "lever arm (1000 mm) seen at the seam parallax range (1 mm)",
           "a 1 m lever arm at a 1 mm parallax range");
    release(&refused);
    feed(&plain_plan, ORAMG_PROFILE_LEGACY);
    feed(&zero, ORAMG_PROFILE_LEGACY);
    feed(&lever, ORAMG_PROFILE_LEGACY);
    expect(mesh_frame(&plain_plan, &a), ORAMG_OK, NULL, "plain mesh");
    expect(mesh_frame(&zero, &b), ORAMG_OK, NULL, "zero-mount mesh");
    expect(mesh_frame(&lever, &c), ORAMG_OK, NULL, "lever-arm mesh");
    check(same_mesh(&a, &b), "a zero mount gives the plain plan's mesh, byte for byte");
    check(c.counts.vertices > 1000 &&
              memcmp(a.vertices, c.vertices, sizeof(float) * 3 * a.counts.vertices) != 0,
          "the lever arm moves the vertices");
    size_t n = strlen(out_path);
    char *path = malloc(n + sizeof ".mounted");
    memcpy(path, out_path, n);
    memcpy(path + n, ".mounted", sizeof ".mounted");
    write_mesh(path, &c);
    free(path);
    mesh *all[3] = {&a, &b, &c};
    for (int k = 0; k < 3; k++) {
        free(all[k]->vertices);
        free(all[k]->triangles);
    }
    release(&plain_plan);
    release(&zero);
    release(&lever);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        printf("usage: contract OUT\n");
        return 2;
    }
    out_path = argv[1];
    if (oramg_init(ORAMG_ABI_VERSION) != ORAMG_OK) {
        printf("FAILED: oramg_init\n");
        return 1;
    }
    double elevation[BEAMS], motor[DONUTS];
    oramg_rig good;
    expect(oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, 33.537, elevation, motor, &good), ORAMG_OK, NULL,
           "thesis rig");
    check(good.packet_profile == ORAMG_PROFILE_LEGACY && good.reserved[0] == 0 &&
              good.reserved[1] == 0,
          "the thesis rig: legacy profile, reserved fields 0");
    rig_field_messages(&good);
    error_message_rules();
    profiles_and_counters();
    mounts(&good);
    failed_plans();
    if (failures) {
        printf("contract: %d check(s) failed\n", failures);
        return 1;
    }
    printf("contract: all checks passed\n");
    return 0;
}
