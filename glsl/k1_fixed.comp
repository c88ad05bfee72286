#version 450
// K1: the fixed(64) policy. Columns u − s/2 … u + s/2 − 1, rows
// v − o_lo − s + 1 … v − o_lo, s = pc.fixed_size.
#include "common.glsl"

void main() {
    load_pivot();
    if (!s_valid) return;
    int s = int(pc.fixed_size);
    int o_lo = int(floor_div(pc.c_lo, s_pivot.z));
    ivec2 uv = ivec2(gl_WorkGroupID.xy);
    scan(uv.x - s / 2, uv.y - o_lo - s + 1, uint(s), uint(s), uint(s), uint(s));
}
