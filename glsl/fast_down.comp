#version 450
// vk-fast, pass 4 of 4: one invocation per pixel that no pair has marked
// looks for a pivot below whose window holds it; a pair found marks both.
#include "common.glsl"
#include "fast.glsl"
#include "fast_search.glsl"

void main() {
    uint u = gl_GlobalInvocationID.x;
    uint v = gl_GlobalInvocationID.y;
    if (u >= pc.width) return;
    uint x = v * pc.width + u;
    vec3 p = load(padded(u, v));
    if (!valid(p) || is_marked(x)) return;
    uint y = downward(u, v, p);
    if (y != NONE) {
        mark(x);
        mark(y);
    }
}
