// include_twice.cpp — the header works from C++ and survives being
// included twice (include guards, extern "C", no name clashes).
#include "oramg.h"
#include "oramg.h"

#include <cstdio>
#include <cstring>

int main() {
    double elevation[16], motor[6];
    oramg_rig rig;
    if (oramg_thesis_rig(16, 1024, 6, 33.537, elevation, motor, &rig) != ORAMG_OK) {
        std::printf("FAILED: thesis rig\n");
        return 1;
    }
    std::size_t bytes = 0;
    oramg_status s = oramg_plan_bytes(&rig, &bytes);
    std::printf("c++: liboramg %u, plan %zu bytes, status %s\n", oramg_version(), bytes,
                oramg_status_str(s));
    return s == ORAMG_OK && bytes > 0 && std::strcmp(oramg_status_str(ORAMG_OK), "ok") == 0 ? 0 : 1;
}
