/* Runs the no_std probe on the host: the rig, the plan, the seams, the
 * packet assembler and the CPU reference's mesh of the synthetic sphere,
 * all in caller memory with no allocator. Prints the mesh's triangles;
 * fails when the probe gives 0 (an error, or a mesh that does not close
 * the sphere: triangles = 2 x kept points - 4). */
#include <stdint.h>
#include <stdio.h>

uint32_t oramg_nostd_probe(void);

/* The precompiled `core` names an unwinding personality even with
 * panic = "abort"; it is never called. */
void rust_eh_personality(void) {}

int main(void) {
    uint32_t triangles = oramg_nostd_probe();
    if (triangles == 0) {
        fprintf(stderr, "no_std probe failed\n");
        return 1;
    }
    printf("no_std probe: %u triangles, the sphere closed\n", triangles);
    return 0;
}
