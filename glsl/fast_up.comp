#version 450
// vk-fast, pass 3 of 4: one invocation per pixel searches its own window.
// A pair found marks both its points (each is an obstacle by it; marks
// only go from 0 to 1, so the order of the invocations changes nothing),
// and a pixel some pair has marked already skips its search. (A compacted
// work list of the unmarked pixels for pass 4 was measured slower on
// lavapipe: the atomic appends scatter neighbouring pixels.)
#include "common.glsl"
#include "fast.glsl"
#include "fast_search.glsl"

void main() {
    uint u = gl_GlobalInvocationID.x;
    // Bottom rows first: a partner found above is marked before its own
    // row's turn, which then skips its search.
    uint v = pc.height - 1u - gl_GlobalInvocationID.y;
    if (u >= pc.width) return;
    uint x = v * pc.width + u;
    vec3 p = load(padded(u, v));
    if (!valid(p) || is_marked(x)) return;
    uint q = upward(u, v, p);
    if (q != NONE) {
        mark(x);
        mark(q);
    }
}
