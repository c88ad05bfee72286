#version 450
// vk-full: the full definition (every pair of the cloud, no window), as
// cpu-full searches it (src/cpu/full.rs): the host bins the valid points
// into a 3-D grid and lists each filled cell's candidate cells (those whose
// tight boxes may match its own); here one invocation per sorted point
// visits its cell's candidates, skips those whose box cannot match the
// point itself, then likewise their leaves (sub-cubes with tight boxes,
// cpu-full's), and stops at its first partner, which marks both. Neighbour
// invocations are points of one cell: they walk the same candidate cells
// and read the same points at once (one load serves the whole subgroup on
// a GPU), and a cell's work is its points times its candidates, spread
// over as many lanes as it has points.
#include "common.glsl"
#include "bounds.glsl"

layout(std430, set = 0, binding = BINDING_FULL) readonly buffer Full { uint full[]; };

vec3 point_at(uint j) {
    uint b = FULL_POINT_WORDS * j;
    return vec3(uintBitsToFloat(full[b]), uintBitsToFloat(full[b + 1u]), uintBitsToFloat(full[b + 2u]));
}

uint pixel_of(uint j) {
    return full[FULL_POINT_WORDS * j + FULL_POINT_PIXEL];
}

void main() {
    uint i = gl_GlobalInvocationID.y * pc.width + gl_GlobalInvocationID.x;
    if (gl_GlobalInvocationID.x >= pc.width || i >= pc.full_count) return;
    uint pixel = pixel_of(i);
    // Found as another point's partner already: an obstacle.
    if (is_marked(pixel)) return;
    vec3 p = point_at(i);
    Reach k = reach();
    uint own = pc.full_cells + FULL_CELL_WORDS * full[FULL_POINT_WORDS * pc.full_count + i];
    uint c0 = pc.full_cands + full[own + FULL_CELL_CANDS];
    uint c1 = c0 + full[own + FULL_CELL_CAND_COUNT];
    for (uint c = c0; c < c1; c++) {
        uint cell = pc.full_cells + FULL_CELL_WORDS * full[c];
        uint lo = cell + FULL_CELL_LO, hi = cell + FULL_CELL_HI;
        float dy_max = band_dy_max(p.y, uintBitsToFloat(full[lo + 1u]), uintBitsToFloat(full[hi + 1u]), k);
        if (dy_max < 0.0) continue;
        vec2 lo_xz = vec2(uintBitsToFloat(full[lo]), uintBitsToFloat(full[lo + 2u]));
        vec2 hi_xz = vec2(uintBitsToFloat(full[hi]), uintBitsToFloat(full[hi + 2u]));
        if (!cone_meets(p, lo_xz, hi_xz, dy_max, k)) continue;
        // The cell's leaves (its sub-cubes' tight boxes), each skipped when
        // its box cannot hold a partner of p, as the cell was.
        uint l0 = full[cell + FULL_CELL_LEAF];
        uint l1 = l0 + FULL_LEAF_WORDS * full[cell + FULL_CELL_LEAF_COUNT];
        for (uint l = l0; l < l1; l += FULL_LEAF_WORDS) {
            uint llo = l + FULL_LEAF_LO, lhi = l + FULL_LEAF_HI;
            float leaf_dy = band_dy_max(p.y, uintBitsToFloat(full[llo + 1u]), uintBitsToFloat(full[lhi + 1u]), k);
            if (leaf_dy < 0.0) continue;
            vec2 llo_xz = vec2(uintBitsToFloat(full[llo]), uintBitsToFloat(full[llo + 2u]));
            vec2 lhi_xz = vec2(uintBitsToFloat(full[lhi]), uintBitsToFloat(full[lhi + 2u]));
            if (!cone_meets(p, llo_xz, lhi_xz, leaf_dy, k)) continue;
            uint j0 = full[l + FULL_LEAF_START];
            uint j1 = j0 + full[l + FULL_LEAF_COUNT];
            for (uint j = j0; j < j1; j++) {
                // y first: most candidates fail the height band, and each
                // load is costly on CPU devices. The decision is the same
                // boolean (compatible() starts with the same band test).
                float yq = uintBitsToFloat(full[FULL_POINT_WORDS * j + 1u]);
                precise float ady = abs(yq - p.y);
                if (!(pc.ht < ady && ady < pc.hmax) || j == i) continue;
                if (compatible(p, point_at(j))) {
                    mark(pixel);
                    mark(pixel_of(j));
                    return;
                }
            }
        }
    }
}
