/*
 * firmware.c — how firmware uses liboramg: plan once at start-up, then mesh
 * frames fed donut by donut as lidar packets, with no allocation per frame.
 * Also exercises every error code and prints the library's message for
 * each. Usage: firmware [frames] [legacy|rng19]
 *
 * The packets are simulated: the thesis rig (OS1-16, 1024 columns, 6 donuts
 * 33.537° apart) inside a sphere of radius 1 m, so every range is 1000 mm
 * and the mesh must close: triangles == 2 * vertices - 4. The sensor sends
 * legacy packets or, as firmware 2.x does, RNG19_RFL8_SIG16_NIR16 ones: the
 * rig's packet_profile says which, and the mesh is the same.
 *
 * It prints FNV-1a hashes of the plan's bytes and of each frame's mesh
 * bytes: CI compares them between the x86_64 build and the aarch64 build run
 * under qemu-aarch64 (bit identity across architectures).
 */
#include "oramg.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define BEAMS 16
#define COLUMNS 1024
#define DONUTS 6
#define LEGACY_BYTES (16 * (16 + 12 * BEAMS + 4))
#define RNG19_BYTES (64 + 16 * (12 + 12 * BEAMS))

static int failures = 0;

static void check(int ok, const char *what) {
    if (!ok) {
        printf("FAILED: %s\n", what);
        failures++;
    }
}

/* What went wrong in the last call, in the library's words (a fixed-size
 * buffer always holds the whole message). */
static const char *why(oramg_status s) {
    static char text[ORAMG_MESSAGE_BYTES];
    oramg_error_message(s, text, sizeof text, NULL);
    return text;
}

static void expect(oramg_status got, oramg_status want, const char *what) {
    if (got != want) {
        printf("FAILED: %s: got %u, want %u (%s): %s\n", what, (unsigned)got, (unsigned)want,
               oramg_status_str(want), why(got));
        failures++;
    } else if (got != ORAMG_OK) {
        printf("ok %-5u %-44s %s\n", (unsigned)want, what, why(got));
    } else {
        printf("ok %-5u %s\n", (unsigned)want, what);
    }
}

/* As expect(), and the message must contain `text`. */
static void expect_why(oramg_status got, oramg_status want, const char *text, const char *what) {
    expect(got, want, what);
    if (got == want && !strstr(why(got), text)) {
        printf("FAILED: %s: the message lacks \"%s\"\n", what, text);
        failures++;
    }
}

static void *aligned(size_t bytes) {
    size_t rounded = (bytes + ORAMG_ALIGN - 1) / ORAMG_ALIGN * ORAMG_ALIGN;
    return aligned_alloc(ORAMG_ALIGN, rounded ? rounded : ORAMG_ALIGN);
}

/* 64-bit FNV-1a over `bytes` bytes, continuing from `h`. */
static uint64_t fnv1a(uint64_t h, const void *data, size_t bytes) {
    const uint8_t *p = data;
    for (size_t i = 0; i < bytes; i++) {
        h = (h ^ p[i]) * 0x100000001b3ull;
    }
    return h;
}
#define FNV_OFFSET 0xcbf29ce484222325ull

static size_t round_align(size_t n) { return (n + ORAMG_ALIGN - 1) / ORAMG_ALIGN * ORAMG_ALIGN; }

static void put32(uint8_t *p, uint32_t v) { memcpy(p, &v, 4); }
static void put16(uint8_t *p, uint16_t v) { memcpy(p, &v, 2); }

/* One legacy packet: 16 columns starting at `first`, every range 1000 mm. */
static void legacy_packet(uint8_t *packet, uint16_t frame_id, uint16_t first) {
    memset(packet, 0, LEGACY_BYTES);
    for (int c = 0; c < 16; c++) {
        uint8_t *col = packet + c * (16 + 12 * BEAMS + 4);
        uint16_t m = (uint16_t)(first + c);
        put16(col + 8, m);
        put16(col + 10, frame_id);
        put32(col + 12, (uint32_t)m * 88u);
        for (int p = 0; p < BEAMS; p++) {
            put32(col + 16 + 12 * p, 1000u);
            put16(col + 16 + 12 * p + 4, 100);
        }
        put32(col + 16 + 12 * BEAMS, 0xFFFFFFFFu);
    }
}

/* The same as an RNG19_RFL8_SIG16_NIR16 packet: a 32-byte header with the
 * frame_id, 16 columns of a 12-byte header (status bit 0: valid) and
 * 12-byte pixels (19-bit range), a 32-byte footer. */
static void rng19_packet(uint8_t *packet, uint16_t frame_id, uint16_t first) {
    memset(packet, 0, RNG19_BYTES);
    put16(packet + 2, frame_id);
    for (int c = 0; c < 16; c++) {
        uint8_t *col = packet + 32 + c * (12 + 12 * BEAMS);
        put16(col + 8, (uint16_t)(first + c));
        put16(col + 10, 1);
        for (int p = 0; p < BEAMS; p++) {
            put32(col + 12 + 12 * p, 1000u);
            col[12 + 12 * p + 4] = 100;
        }
    }
}

int main(int argc, char **argv) {
    int frames = argc > 1 ? atoi(argv[1]) : 2;
    int rng19 = argc > 2 && strcmp(argv[2], "rng19") == 0;
    size_t packet_bytes = rng19 ? RNG19_BYTES : LEGACY_BYTES;
    printf("liboramg %u.%u.%u\n", oramg_version() >> 16, (oramg_version() >> 8) & 0xff,
           oramg_version() & 0xff);
    /* A library built for another layout of the structs must not be
     * called: the ABI number says so before anything else is. */
    check(oramg_abi_version() == ORAMG_ABI_VERSION, "ABI matches the header");
    /* ...and the library checks it too: until oramg_init declares the
     * header's ABI every other call is refused (ORAMG_E_ABI). */
    check(oramg_init(ORAMG_ABI_VERSION) == ORAMG_OK, "ABI declared");
    check(oramg_version() == ((ORAMG_VERSION_MAJOR << 16) | (ORAMG_VERSION_MINOR << 8) |
                              ORAMG_VERSION_PATCH), "version matches the header");

    /* --- start-up: the plan --- */
    /* The rig's tables, e.g. read from the sensor's metadata: the plan
     * copies them, so they are freed as soon as oramg_plan_begin returns. */
    double *elevation = malloc(sizeof(double) * BEAMS), *motor = malloc(sizeof(double) * DONUTS);
    oramg_rig rig;
    expect(oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, 33.537, elevation, motor, &rig), ORAMG_OK,
           "thesis rig");
    rig.packet_profile = rng19 ? ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16 : ORAMG_PROFILE_LEGACY;
    size_t plan_bytes = 0, scratch_bytes = 0, seam_bytes = 0, frame_bytes = 0;
    expect(oramg_plan_bytes(&rig, &plan_bytes), ORAMG_OK, "plan size query");
    void *plan_mem = aligned(plan_bytes);
    oramg_plan *plan = NULL;
    expect_why(oramg_plan_begin(&rig, plan_mem, plan_bytes - 1, &plan), ORAMG_E_BUFFER_TOO_SMALL,
               "bytes given", "plan memory one byte short");
    check(oramg_needed_size() == plan_bytes, "needed size reported");
    expect(oramg_plan_begin(&rig, (char *)plan_mem + 1, plan_bytes, &plan), ORAMG_E_MISALIGNED,
           "misaligned plan memory");
    oramg_rig bad = rig;
    bad.reserved[0] = 1;
    expect_why(oramg_plan_begin(&bad, plan_mem, plan_bytes, &plan), ORAMG_E_RESERVED,
               "rig.reserved[0]: 1 must be 0", "reserved field not 0");
    check(plan == NULL, "no plan on failure");
    expect(oramg_plan_begin(&rig, plan_mem, plan_bytes, &plan), ORAMG_OK, "plan coarse stage");
    free(elevation);
    free(motor);
    rig.elevation_deg = rig.motor_deg = NULL; /* gone: the plan has its own copy */
    expect(oramg_frame_bytes(plan, &frame_bytes), ORAMG_E_STATE, "frame of an unfinished plan");
    expect(oramg_plan_fine_bytes(plan, &scratch_bytes, &seam_bytes), ORAMG_OK, "fine mesh sizes");
    void *scratch = aligned(scratch_bytes);
    void *seams = aligned(seam_bytes);
    /* The library writes the seam list, not the padding after it up to
     * seam_bytes: zeroed here, so that the plan hash below covers defined
     * bytes only. */
    memset(seams, 0, seam_bytes);
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, seams, seam_bytes), ORAMG_OK,
           "plan fine stage");
    expect(oramg_plan_finish(plan, scratch, scratch_bytes, seams, seam_bytes), ORAMG_E_STATE,
           "finishing twice");
    free(scratch); /* only needed while finishing */
    {
        /* The plan's data: its tables (directions and origins as float[3],
         * keep mask and cell candidates as one byte per point), which
         * oramg_plan_begin lays out at the end of plan memory, each block
         * rounded to ORAMG_ALIGN, and the seam triangles. The plan object
         * before the tables holds a pointer, so it is not hashed. */
        size_t points = (size_t)BEAMS * COLUMNS * DONUTS;
        size_t tables = 2 * round_align(12 * points) + 2 * round_align(points);
        uint64_t h = fnv1a(FNV_OFFSET, (const char *)plan_mem + plan_bytes - tables, tables);
        h = fnv1a(h, seams, seam_bytes);
        printf("plan fnv1a64 %016llx (%zu table bytes, %zu seam bytes)\n", (unsigned long long)h,
               tables, seam_bytes);
    }

    uint32_t max_vertices = 0, max_triangles = 0;
    expect(oramg_mesh_limits(plan, &max_vertices, &max_triangles), ORAMG_OK, "mesh limits");
    expect(oramg_frame_bytes(plan, &frame_bytes), ORAMG_OK, "frame size query");
    void *frame_mem = aligned(frame_bytes);
    oramg_frame *frame = NULL;
    expect(oramg_frame_init(plan, frame_mem, frame_bytes, &frame), ORAMG_OK, "frame init");
    float *vertices = malloc(sizeof(float) * 3 * max_vertices);
    uint32_t *triangles = malloc(sizeof(uint32_t) * 3 * max_triangles);
    uint8_t packet[LEGACY_BYTES > RNG19_BYTES ? LEGACY_BYTES : RNG19_BYTES];

    /* --- the acquisition loop: no allocation below --- */
    oramg_counts counts;
    for (int f = 0; f < frames; f++) {
        expect(oramg_frame_reset(frame), ORAMG_OK, "frame reset");
        for (uint32_t d = 0; d < DONUTS; d++) {
            for (uint16_t first = 0; first < COLUMNS; first += 16) {
                if (rng19) {
                    rng19_packet(packet, (uint16_t)(f * DONUTS + d), first);
                } else {
                    legacy_packet(packet, (uint16_t)(f * DONUTS + d), first);
                }
                oramg_status s = oramg_frame_push_packet(frame, d, packet, packet_bytes);
                if (s != ORAMG_OK) {
                    expect(s, ORAMG_OK, "push packet");
                }
            }
        }
        expect(oramg_frame_mesh(frame, vertices, max_vertices, triangles, max_triangles, &counts),
               ORAMG_OK, "mesh frame");
        uint32_t total = counts.triangles_coarse + counts.triangles_seam;
        printf("frame %d: %u vertices, %u coarse + %u seam = %u triangles, %u columns\n", f,
               counts.vertices, counts.triangles_coarse, counts.triangles_seam, total,
               counts.columns_placed);
        check(total == 2 * counts.vertices - 4, "full sphere closes: triangles == 2 * vertices - 4");
        check(counts.vertices == max_vertices, "every kept point is a vertex");
        check(counts.columns_placed == DONUTS * COLUMNS, "every column placed");
        check(counts.packets_taken == DONUTS * COLUMNS / ORAMG_COLUMNS_PER_PACKET &&
                  counts.columns_dropped == 0 && counts.packets_rejected == 0 &&
                  counts.packets_other_frame == 0,
              "every packet taken, nothing dropped");
        for (uint32_t t = 0; t < 3 * total; t++) {
            if (triangles[t] >= counts.vertices) {
                check(0, "triangle index in range");
                break;
            }
        }
        uint64_t h = fnv1a(FNV_OFFSET, &counts, sizeof counts);
        h = fnv1a(h, vertices, sizeof(float) * 3 * counts.vertices);
        h = fnv1a(h, triangles, sizeof(uint32_t) * 3 * total);
        printf("mesh fnv1a64 %016llx (frame %d)\n", (unsigned long long)h, f);
    }

    /* --- the last frame again on the GPU, if this liboramg has one --- */
    oramg_gpu *gpu = NULL;
    expect(oramg_gpu_create(NULL, &gpu), ORAMG_E_NULL, "GPU of a NULL plan");
    expect(oramg_gpu_mesh(NULL, frame, vertices, max_vertices, triangles, max_triangles, &counts),
           ORAMG_E_NULL, "GPU mesh without a GPU object");
    /* In each frame memory: device buffers with copies, then zero-copy
     * mapped host memory (a Jetson's default); both must give the CPU's
     * bytes. */
    static const oramg_gpu_memory memories[2] = {ORAMG_GPU_MEMORY_DEVICE,
                                                 ORAMG_GPU_MEMORY_MAPPED};
    static const char *const memory_names[3] = {"auto", "device", "mapped"};
    for (int m = 0; m < 2; m++) {
        oramg_status gs = oramg_gpu_create_with_memory(plan, memories[m], &gpu);
        if (oramg_gpu_built()) {
            if (gs != ORAMG_OK) {
                printf("gpu: cannot run here: %s\n", why(gs));
            }
            check(gs == ORAMG_OK || gs == ORAMG_E_GPU, "GPU created, or why not reported");
        } else {
            expect(gs, ORAMG_E_GPU_UNAVAILABLE, "GPU calls without the CUDA backend");
            check(gpu == NULL, "no GPU object");
        }
        if (gs == ORAMG_OK) {
            oramg_gpu_memory used = 0;
            expect(oramg_gpu_memory_mode(gpu, &used), ORAMG_OK, "GPU memory mode");
            check(used == memories[m], "GPU frame memory as asked");
            float *gpu_vertices = malloc(sizeof(float) * 3 * max_vertices);
            uint32_t *gpu_triangles = malloc(sizeof(uint32_t) * 3 * max_triangles);
            oramg_counts gpu_counts;
            expect(oramg_gpu_submit_donut(gpu, frame, 1), ORAMG_E_STATE, "GPU donut out of order");
            for (int pass = 0; pass < 2; pass++) {
                /* Pass 0 streams donut by donut; pass 1 lets mesh submit all. */
                for (uint32_t d = 0; pass == 0 && d < DONUTS; d++) {
                    expect(oramg_gpu_submit_donut(gpu, frame, d), ORAMG_OK, "GPU donut submitted");
                }
                memset(gpu_vertices, 0, sizeof(float) * 3 * max_vertices);
                expect(oramg_gpu_mesh(gpu, frame, gpu_vertices, max_vertices, gpu_triangles,
                                      max_triangles, &gpu_counts),
                       ORAMG_OK, "GPU mesh");
                uint32_t total = counts.triangles_coarse + counts.triangles_seam;
                int same = memcmp(&gpu_counts, &counts, sizeof counts) == 0 &&
                           memcmp(gpu_vertices, vertices, sizeof(float) * 3 * counts.vertices) == 0 &&
                           memcmp(gpu_triangles, triangles, sizeof(uint32_t) * 3 * total) == 0;
                check(same, "GPU mesh byte-identical to the CPU's");
                printf("gpu pass %d (%s memory): %u vertices, %u triangles, %s\n", pass,
                       memory_names[used < 3 ? used : 0], gpu_counts.vertices,
                       gpu_counts.triangles_coarse + gpu_counts.triangles_seam,
                       same ? "byte-identical" : "DIFFERENT");
            }
            free(gpu_vertices);
            free(gpu_triangles);
        }
        oramg_gpu_destroy(gpu);
        gpu = NULL;
    }
    oramg_gpu_destroy(NULL);

    /* --- every other error code --- */
    expect(oramg_plan_bytes(NULL, &plan_bytes), ORAMG_E_NULL, "NULL rig");
    expect(oramg_frame_mesh(frame, NULL, 0, triangles, max_triangles, &counts), ORAMG_E_NULL,
           "NULL vertex buffer");
    expect_why(oramg_frame_mesh(frame, vertices, max_vertices - 1, triangles, max_triangles,
                                &counts),
               ORAMG_E_BUFFER_TOO_SMALL, "vertex_capacity", "vertex capacity one short");
    check(oramg_needed_size() == max_vertices, "needed vertex capacity reported");
    expect_why(oramg_frame_mesh(frame, (float *)((char *)vertices + 1), max_vertices, triangles,
                                max_triangles, &counts),
               ORAMG_E_MISALIGNED, "alignof(float)", "misaligned vertex array");
    double elevation2[BEAMS], motor2[DONUTS];
    expect(oramg_thesis_rig(BEAMS, COLUMNS, DONUTS, 33.537, elevation2, motor2, &rig), ORAMG_OK,
           "thesis rig again, on the stack");
    bad = rig;
    bad.beams = 12;
    expect_why(oramg_plan_bytes(&bad, &plan_bytes), ORAMG_E_INVALID_RIG, "rig.beams: 12", "12 beams");
    bad = rig;
    bad.min_range_mm = 0;
    expect_why(oramg_plan_bytes(&bad, &plan_bytes), ORAMG_E_INVALID_RIG, "rig.min_range_mm",
               "zero minimum range");
    elevation2[5] = -91;
    expect_why(oramg_plan_bytes(&rig, &plan_bytes), ORAMG_E_INVALID_RIG,
               "rig.elevation_deg[5]: -91 is not strictly inside (-90, 90)", "beam 5 at -91°");
    elevation2[5] = 4.88;
    bad = rig;
    bad.pixels_per_column = 48;
    expect(oramg_plan_bytes(&bad, &plan_bytes), ORAMG_E_INVALID_RIG, "48 pixels per column");
    bad = rig;
    bad.pixels_per_column = 64;
    bad.channel_offset = 3;
    bad.channel_stride = 5; /* beam 15 would be channel 78 */
    expect(oramg_plan_bytes(&bad, &plan_bytes), ORAMG_E_INVALID_RIG, "channel map past the packet");
    bad = rig;
    bad.packet_profile = ORAMG_PROFILE_RNG19_RFL8_SIG16_NIR16_RGB16_DUAL + 1; /* past the last profile */
    expect_why(oramg_plan_bytes(&bad, &plan_bytes), ORAMG_E_INVALID_RIG, "rig.packet_profile",
               "unknown packet profile");
    expect_why(oramg_frame_push_packet(frame, 0, packet, 100), ORAMG_E_BAD_PACKET,
               "bytes: 100", "truncated packet");
    expect(oramg_frame_push_packet(frame, 99, packet, packet_bytes), ORAMG_E_BAD_ARGUMENT,
           "donut out of range");
    if (rng19) {
        rng19_packet(packet, 4242, 0);
    } else {
        legacy_packet(packet, 4242, 0);
    }
    expect(oramg_frame_push_packet(frame, 0, packet, packet_bytes), ORAMG_E_STATE,
           "packet of another frame before reset");
    /* Nothing is lost silently: the refused packets are counted. */
    expect(oramg_frame_mesh(frame, vertices, max_vertices, triangles, max_triangles, &counts),
           ORAMG_OK, "mesh, counting the refused packets");
    check(counts.packets_rejected == 1 && counts.packets_other_frame == 1,
          "one packet rejected, one of another frame");
    static uint32_t ranges[COLUMNS * BEAMS];
    for (int i = 0; i < COLUMNS * BEAMS; i++) ranges[i] = 1000;
    ranges[7] = 0x100000; /* 21 bits */
    expect(oramg_frame_set_ranges(frame, 1, ranges, COLUMNS * BEAMS), ORAMG_E_BAD_RANGE,
           "range over 20 bits");
    ranges[7] = 1000;
    expect(oramg_frame_set_ranges(frame, 1, ranges, COLUMNS * BEAMS), ORAMG_OK, "set ranges");
    expect(oramg_frame_set_ranges(frame, 1, ranges, 5), ORAMG_E_BAD_ARGUMENT, "wrong range count");

    /* A rig whose beams all look up: its caps cannot be stitched. */
    double up[BEAMS];
    for (int b = 0; b < BEAMS; b++) up[b] = 30.0 - b;
    oramg_rig sky = rig;
    sky.elevation_deg = up;
    size_t sky_bytes = 0, sky_scratch = 0, sky_seams = 0;
    expect(oramg_plan_bytes(&sky, &sky_bytes), ORAMG_OK, "sky rig size");
    void *sky_mem = aligned(sky_bytes);
    oramg_plan *sky_plan = NULL;
    expect(oramg_plan_begin(&sky, sky_mem, sky_bytes, &sky_plan), ORAMG_OK, "sky rig coarse");
    expect(oramg_plan_fine_bytes(sky_plan, &sky_scratch, &sky_seams), ORAMG_OK, "sky fine sizes");
    void *sky_scratch_mem = aligned(sky_scratch), *sky_seam_mem = aligned(sky_seams);
    expect(oramg_plan_finish(sky_plan, sky_scratch_mem, sky_scratch, sky_seam_mem, sky_seams),
           ORAMG_E_FINE_MESH, "sky rig cannot be stitched");
    free(sky_scratch_mem);
    free(sky_seam_mem);
    free(sky_mem);

    static _Alignas(16) unsigned char junk[256];
    expect(oramg_frame_reset((oramg_frame *)junk), ORAMG_E_STATE, "memory that holds no frame");
    expect(oramg_frame_reset((oramg_frame *)(junk + 4)), ORAMG_E_MISALIGNED, "misaligned handle");
    check(strcmp(oramg_status_str(ORAMG_E_PANIC), "internal panic (a bug; please report)") == 0,
          "panic status has a text");
    check(strcmp(oramg_status_str((oramg_status)4242), "unknown status") == 0, "unknown status");
    check(strcmp(why(4242), "unknown status 4242") == 0, "unknown status message");

    free(vertices);
    free(triangles);
    free(frame_mem);
    free(seams);
    free(plan_mem);
    if (failures) {
        printf("firmware: %d check(s) failed\n", failures);
        return 1;
    }
    printf("firmware: all checks passed\n");
    return 0;
}
