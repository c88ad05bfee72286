#version 450
// vk-fast, pass 1 of 4: one invocation per 8×8 tile writes each pixel's
// proper window (the same exact division as K3) and the tile's bounds:
// the box of its valid points and the extremes of their windows.
#include "common.glsl"
#include "fast.glsl"

void main() {
    uint tx = gl_GlobalInvocationID.x;
    uint ty = gl_GlobalInvocationID.y;
    if (tx >= tiles_across() || ty >= tiles_down()) return;
    vec3 lo = vec3(uintBitsToFloat(0x7f800000u));
    vec3 hi = -lo;
    uint o_lo = EMPTY_O_LO, o_hi = 0u, a = 0u, count = 0u;
    for (uint v = ty * TILE; v < min(ty * TILE + TILE, pc.height); v++) {
        for (uint u = tx * TILE; u < min(tx * TILE + TILE, pc.width); u++) {
            uint b = PIXEL_WORDS * (v * pc.width + u);
            vec3 p = load(padded(u, v));
            if (!valid(p)) {
                // o_lo > o_hi: no row distance lies in this window.
                scratch[b + PIXEL_O_LO] = 1u;
                scratch[b + PIXEL_O_HI] = 0u;
                scratch[b + PIXEL_A] = 0u;
                continue;
            }
            float z = window_z(padded(u, v));
            uint w_lo = floor_div(pc.c_lo, z);
            uint w_hi = ceil_div(pc.c_hi, z);
            uint w_a = ceil_div(pc.c_a, z);
            scratch[b + PIXEL_O_LO] = w_lo;
            scratch[b + PIXEL_O_HI] = w_hi;
            scratch[b + PIXEL_A] = w_a;
            lo = min(lo, p);
            hi = max(hi, p);
            o_lo = min(o_lo, w_lo);
            o_hi = max(o_hi, w_hi);
            a = max(a, w_a);
            count++;
        }
    }
    uint t = tile_base(ty * tiles_across() + tx);
    scratch[t + TILE_LO_X] = floatBitsToUint(lo.x);
    scratch[t + TILE_LO_Y] = floatBitsToUint(lo.y);
    scratch[t + TILE_LO_Z] = floatBitsToUint(lo.z);
    scratch[t + TILE_HI_X] = floatBitsToUint(hi.x);
    scratch[t + TILE_HI_Y] = floatBitsToUint(hi.y);
    scratch[t + TILE_HI_Z] = floatBitsToUint(hi.z);
    scratch[t + TILE_O_LO] = o_lo;
    scratch[t + TILE_O_HI] = o_hi;
    scratch[t + TILE_A] = a;
    scratch[t + TILE_COUNT] = count;
}
