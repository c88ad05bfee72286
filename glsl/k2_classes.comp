#version 450
// K2: the classes(16,32,64) policy. s from Eq. (3) on max(w(p), h(p)):
// the smallest class that holds it, 64 beyond.
#include "common.glsl"

void main() {
    load_pivot();
    if (!s_valid) return;
    float z = s_pivot.z;
    uint m = max(ceil_div(pc.c_w, z), ceil_div(pc.c_h, z));
    int s = m <= 16u ? 16 : (m <= 32u ? 32 : 64);
    int o_lo = int(floor_div(pc.c_lo, z));
    ivec2 uv = ivec2(gl_WorkGroupID.xy);
    scan(uv.x - s / 2, uv.y - o_lo - s + 1, uint(s), uint(s), uint(s), uint(s));
}
