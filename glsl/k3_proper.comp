#version 450
// K3: the proper window, distributed over the work-group as in the
// paper's Eqs. (5)-(6) generalized to L lanes: the width 2a + 1 is rounded
// up to a multiple of 4, the height to a multiple of row_step[], which
// makes every rounded block a multiple of L cells (row_step = L / gcd(rw, L),
// the look-up table of the paper). The rounded-up cells are masked out,
// so the result is exactly the proper window's.
#include "common.glsl"

void main() {
    load_pivot();
    if (!s_valid) return;
    float z = s_pivot.z;
    int o_lo = int(floor_div(pc.c_lo, z));
    int o_hi = int(ceil_div(pc.c_hi, z));
    int a = int(ceil_div(pc.c_a, z));
    uint ww = uint(2 * a + 1);
    uint wh = uint(o_hi - o_lo + 1);
    uint rw = (ww + 3u) & ~3u;
    // The table has period L/4 (it holds 32 entries, enough for L <= 128).
    // max() keeps this a run-time operation on the spec constant rather
    // than an OpSpecConstantOp, which naga's SPIR-V reader rejects.
    uint cls = (rw / 4u) % (max(LANES, 4u) / 4u);
    uint step = row_step[cls / 4u][cls % 4u];
    uint rh = (wh + step - 1u) / step * step;
    ivec2 uv = ivec2(gl_WorkGroupID.xy);
    scan(uv.x - a, uv.y - o_hi, ww, wh, rw, rh);
}
