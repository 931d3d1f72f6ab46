// include_twice.cpp — the header works from C++ and survives being
// included twice (include guards, extern "C", no name clashes).
#include "oramg.h"
#include "oramg.h"

#include <cstdio>
#include <cstring>

int main() {
    double elevation[16], motor[6];
    oramg_rig rig;
    if (oramg_init(ORAMG_ABI_VERSION) != ORAMG_OK) {
        std::printf("FAILED: init\n");
        return 1;
    }
    if (oramg_thesis_rig(16, 1024, 6, 33.537, elevation, motor, &rig) != ORAMG_OK) {
        std::printf("FAILED: thesis rig\n");
        return 1;
    }
    std::size_t bytes = 0;
    oramg_status s = oramg_plan_bytes(&rig, &bytes);
    std::printf("c++: liboramg %u, plan %zu bytes, status %s\n", oramg_version(), bytes,
                oramg_status_str(s));
    char text[ORAMG_MESSAGE_BYTES];
    std::size_t written = 0;
    rig.reserved[1] = 1;
    oramg_status r = oramg_plan_bytes(&rig, &bytes);
    bool why = oramg_error_message(r, text, sizeof text, &written) == ORAMG_OK &&
               written == std::strlen(text) &&
               std::strcmp(text, "oramg_plan_bytes: rig.reserved[1]: 1 must be 0") == 0;
    return s == ORAMG_OK && bytes > 0 && r == ORAMG_E_RESERVED && why &&
                   std::strcmp(oramg_status_str(ORAMG_OK), "ok") == 0
               ? 0
               : 1;
}
