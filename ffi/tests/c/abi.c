/*
 * abi.c — the library refuses a program that has not declared its ABI
 * (issue 35: a version-1 program that skipped the documented check had
 * oramg_thesis_rig write 8 bytes past its 88-byte struct).
 *
 * A program of an earlier ABI never calls oramg_init: until it is called
 * every call but the version, status and message queries must return
 * ORAMG_E_ABI and write nothing — here into a "version-1 struct" of 88
 * bytes followed by a guard. Then oramg_init(ORAMG_ABI_VERSION) lets the
 * calls through, and a part of the program declaring another ABI refuses
 * every later call of the process, even after the right version again.
 *
 * Prints "abi: all checks passed"; exits 1 on any failure.
 */
#include "oramg.h"

#include <stdio.h>
#include <string.h>

static int failures;

static void expect(int ok, const char *what) {
    if (!ok) {
        printf("FAILED: %s\n", what);
        failures++;
    }
}

static int message_has(oramg_status s, const char *needle) {
    char text[ORAMG_MESSAGE_BYTES];
    if (oramg_error_message(s, text, sizeof text, NULL) != ORAMG_OK) return 0;
    if (strstr(text, needle) == NULL) {
        printf("  message: %s\n", text);
        return 0;
    }
    return 1;
}

/* A version-1 program's view: its oramg_rig was 88 bytes; the 8 after it
 * are its next variable. */
typedef struct {
    unsigned char v1_rig[88];
    unsigned char next_variable[8];
} v1_memory;

static int untouched(const v1_memory *m) {
    for (size_t i = 0; i < sizeof *m; i++) {
        if (((const unsigned char *)m)[i] != 0xA5) return 0;
    }
    return 1;
}

int main(void) {
    double elevation[16], motor[4];
    v1_memory memory;
    memset(&memory, 0xA5, sizeof memory);

    /* The queries that need no layout answer before any declaration. */
    expect(oramg_abi_version() == ORAMG_ABI_VERSION, "oramg_abi_version before init");
    expect(oramg_version() != 0, "oramg_version before init");

    /* Undeclared: refused, nothing written. */
    oramg_status s = oramg_thesis_rig(16, 256, 4, 33.537, elevation, motor, (oramg_rig *)&memory);
    expect(s == ORAMG_E_ABI, "an undeclared program's first call is ORAMG_E_ABI");
    expect(untouched(&memory), "nothing written past (or into) the version-1 struct");
    expect(message_has(s, "oramg_init(ORAMG_ABI_VERSION) was not called"),
           "the refusal says oramg_init was not called");
    size_t bytes = 0;
    oramg_rig rig;
    memset(&rig, 0, sizeof rig);
    expect(oramg_plan_bytes(&rig, &bytes) == ORAMG_E_ABI && bytes == 0,
           "every struct call is refused before init");
    expect(strcmp(oramg_status_str(ORAMG_E_ABI), "unknown status") != 0,
           "ORAMG_E_ABI has a generic text");

    /* Declared: the calls go through (again is harmless). */
    expect(oramg_init(ORAMG_ABI_VERSION) == ORAMG_OK, "oramg_init(ORAMG_ABI_VERSION)");
    expect(oramg_init(ORAMG_ABI_VERSION) == ORAMG_OK, "oramg_init twice");
    expect(oramg_thesis_rig(16, 256, 4, 33.537, elevation, motor, &rig) == ORAMG_OK,
           "oramg_thesis_rig after init");
    expect(oramg_plan_bytes(&rig, &bytes) == ORAMG_OK && bytes > 0, "oramg_plan_bytes after init");

    /* A part of the program compiled against another header declares its
     * ABI: refused, and from then on every call of the process. */
    s = oramg_init(ORAMG_ABI_VERSION - 1u);
    expect(s == ORAMG_E_ABI, "oramg_init of another ABI is ORAMG_E_ABI");
    char wanted[64];
    snprintf(wanted, sizeof wanted, "compiled for ABI %u, this library is ABI %u",
             ORAMG_ABI_VERSION - 1u, ORAMG_ABI_VERSION);
    expect(message_has(s, wanted), "the refusal names both ABIs");
    memset(&memory, 0xA5, sizeof memory);
    s = oramg_thesis_rig(16, 256, 4, 33.537, elevation, motor, (oramg_rig *)&memory);
    expect(s == ORAMG_E_ABI && untouched(&memory), "every call refused after another ABI");
    expect(message_has(s, "declared ABI"), "the later refusal names the declared ABI");
    expect(oramg_init(ORAMG_ABI_VERSION) == ORAMG_E_ABI,
           "the right ABI after another does not undo the refusal");
    expect(oramg_plan_bytes(&rig, &bytes) == ORAMG_E_ABI, "still refused");

    if (failures) {
        printf("abi: %d checks FAILED\n", failures);
        return 1;
    }
    printf("abi: all checks passed\n");
    return 0;
}
