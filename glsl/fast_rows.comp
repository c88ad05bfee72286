#version 450
// vk-fast, pass 2 of 4: per row of tiles, the largest o_hi and a of its
// pivots, so the downward search skips whole rows that cannot reach.
#include "common.glsl"
#include "fast.glsl"

void main() {
    uint ty = gl_GlobalInvocationID.x;
    if (ty >= tiles_down()) return;
    uint o_hi = 0u, a = 0u;
    for (uint tx = 0u; tx < tiles_across(); tx++) {
        uint t = tile_base(ty * tiles_across() + tx);
        o_hi = max(o_hi, scratch[t + TILE_O_HI]);
        a = max(a, scratch[t + TILE_A]);
    }
    scratch[row_base(ty) + ROW_O_HI] = o_hi;
    scratch[row_base(ty) + ROW_A] = a;
}
