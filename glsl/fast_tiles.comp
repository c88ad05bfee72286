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
            uint b = 3u * (v * pc.width + u);
            vec3 p = load(padded(u, v));
            if (!valid(p)) {
                // o_lo > o_hi: no row distance lies in this window.
                scratch[b] = 1u;
                scratch[b + 1u] = 0u;
                scratch[b + 2u] = 0u;
                continue;
            }
            float z = window_z(padded(u, v));
            uint w_lo = floor_div(pc.c_lo, z);
            uint w_hi = ceil_div(pc.c_hi, z);
            uint w_a = ceil_div(pc.c_a, z);
            scratch[b] = w_lo;
            scratch[b + 1u] = w_hi;
            scratch[b + 2u] = w_a;
            lo = min(lo, p);
            hi = max(hi, p);
            o_lo = min(o_lo, w_lo);
            o_hi = max(o_hi, w_hi);
            a = max(a, w_a);
            count++;
        }
    }
    uint t = tile_base(ty * tiles_across() + tx);
    scratch[t] = floatBitsToUint(lo.x);
    scratch[t + 1u] = floatBitsToUint(lo.y);
    scratch[t + 2u] = floatBitsToUint(lo.z);
    scratch[t + 3u] = floatBitsToUint(hi.x);
    scratch[t + 4u] = floatBitsToUint(hi.y);
    scratch[t + 5u] = floatBitsToUint(hi.z);
    scratch[t + 6u] = o_lo;
    scratch[t + 7u] = o_hi;
    scratch[t + 8u] = a;
    scratch[t + 9u] = count;
}
