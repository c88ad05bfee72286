// Shared by every kernel: the push-constant block, the exact division by
// depth, validity, the compatibility predicate (the GLSL twin of
// src/method.rs), the mask marks and the window scan. docs/method.md is
// normative; every float operation that decides a result is `precise`
// (no contraction into fused multiply-adds).
#extension GL_EXT_control_flow_attributes : enable
#extension GL_KHR_memory_scope_semantics : require

// One work-group per pivot: x = column, y = row of the dispatch.
layout(local_size_x_id = 0) in;
// L, the subgroup size the work distribution is rounded for (K3).
layout(constant_id = 1) const uint LANES = 8;

// The push-constant block `pc`, the BINDING_* numbers, TILE and the
// scratch fields: generated from src/vk/layout.rs.
#include "layout.glsl"

// The cloud: padded planes x, y, z (level-frame ones in the level frame,
// NaN where the camera-frame point is invalid) and, in the level frame,
// the camera-frame z; the padding holds a NaN sentinel.
layout(std430, set = 0, binding = BINDING_CLOUD) readonly buffer Cloud { float cloud[]; };
// One byte a pixel, packed four to a word, set with atomics.
layout(std430, set = 0, binding = BINDING_MARKS) buffer Marks { uint marks[]; };
// K3's row granularity for each window width class (see k3_proper.comp).
layout(std140, set = 0, binding = BINDING_ROUNDING) uniform Rounding { uvec4 row_step[ROUNDING_ENTRIES / 4u]; };

bool finite(float v) {
    return (floatBitsToUint(v) & 0x7f800000u) != 0x7f800000u;
}

// In the level frame the host wrote NaN for every camera-invalid point, and
// a valid point with a non-finite level coordinate is compatible with
// nothing (docs/method.md), so finiteness alone decides there.
bool valid(vec3 p) {
    return finite(p.x) && finite(p.y) && finite(p.z) && (pc.level != 0u || p.z > 0.0);
}

// The camera-frame depth of padded index i, which sizes its windows.
float window_z(uint i) {
    return cloud[i + pc.zplane * pc.plane];
}

vec3 load(uint i) {
    return vec3(cloud[i], cloud[i + pc.plane], cloud[i + 2u * pc.plane]);
}

// The least k >= 0 with float(k) * z >= c, capped at pc.cap.
uint ceil_div(float c, float z) {
    precise float q = c * (1.0 / z);
    uint k = q >= float(pc.cap) ? pc.cap : (q > 0.0 ? uint(ceil(q)) : 0u);
    for (;;) { precise float t = float(k - 1u) * z; if (k == 0u || !(t >= c)) break; k--; }
    for (;;) { precise float t = float(k) * z; if (k >= pc.cap || t >= c) break; k++; }
    return k;
}

// The greatest k >= 0 with float(k) * z <= c, capped at pc.cap.
uint floor_div(float c, float z) {
    precise float q = c * (1.0 / z);
    uint k = q >= float(pc.cap) ? pc.cap : (q > 0.0 ? uint(floor(q)) : 0u);
    for (;;) { precise float t = float(k) * z; if (k == 0u || t <= c) break; k--; }
    for (;;) { precise float t = float(k + 1u) * z; if (k >= pc.cap || !(t <= c)) break; k++; }
    return k;
}

// docs/method.md, compatibility: one rounding per operation, this order.
bool compatible(vec3 p, vec3 q) {
    precise float dx = q.x - p.x;
    precise float dy = q.y - p.y;
    precise float dz = q.z - p.z;
    precise float ady = abs(dy);
    precise float lhs = ady * ady;
    precise float rhs = pc.s2 * ((dx * dx + dy * dy) + dz * dz);
    return pc.ht < ady && ady < pc.hmax && lhs > rhs;
}

void mark(uint pixel) {
    uint word = pixel >> 2;
    uint bit = 1u << ((pixel & 3u) * 8u);
    // A relaxed atomic read first: an obstacle is found by many pairs, and
    // a read-modify-write per pair serializes on CPU devices. Marks only
    // ever go from 0 to 1, so skipping an already set one changes nothing.
    if ((atomicLoad(marks[word], gl_ScopeDevice, gl_StorageSemanticsBuffer, gl_SemanticsRelaxed) & bit) == 0u) {
        atomicOr(marks[word], bit);
    }
}

bool is_marked(uint pixel) {
    uint bit = 1u << ((pixel & 3u) * 8u);
    return (atomicLoad(marks[pixel >> 2], gl_ScopeDevice, gl_StorageSemanticsBuffer, gl_SemanticsRelaxed) & bit) != 0u;
}

// The pivot, loaded once by invocation 0 (the paper's optimization).
shared vec3 s_pivot;
shared bool s_valid;

// Loads the pivot of this work-group into shared memory. Call from every
// invocation, in uniform control flow.
void load_pivot() {
    if (gl_LocalInvocationIndex == 0u) {
        uvec2 uv = gl_WorkGroupID.xy;
        vec3 p = load((uv.y + pc.pad_top) * pc.pitch + uv.x + pc.pad_x);
        s_pivot = p;
        s_valid = valid(p);
    }
    barrier();
}

// Compares the pivot with the `ww × wh` cells from image (u0, v0), the
// cells distributed over the work-group as an `rw × rh` block (rw ≥ ww,
// rh ≥ wh); cells beyond ww × wh are masked out and never read. Cells
// outside the image land in the padding, whose sentinel is never valid.
void scan(int u0, int v0, uint ww, uint wh, uint rw, uint rh) {
    uvec2 uv = gl_WorkGroupID.xy;
    uint p_index = (uv.y + pc.pad_top) * pc.pitch + uv.x + pc.pad_x;
    vec3 p = s_pivot;
    // Invocation i takes cells i, i + G, i + 2G, … of the rw-wide block;
    // (du, dv) advance by (G mod rw, G / rw) with one carry, so the loop
    // has no integer division (slow on CPU devices such as lavapipe).
    uint group = gl_WorkGroupSize.x;
    uint step_u = group % rw;
    uint step_v = group / rw;
    uint du = gl_LocalInvocationIndex % rw;
    uint dv = gl_LocalInvocationIndex / rw;
    bool pivot_hit = false;
    for (; dv < rh; ) {
        if (du < ww && dv < wh) {
            int uq = u0 + int(du);
            int vq = v0 + int(dv);
            uint q_index = uint(vq + int(pc.pad_top)) * pc.pitch + uint(uq + int(pc.pad_x));
            // y first: most candidates fail the height band, and each load
            // is costly on CPU devices. The decision is the same boolean
            // (valid ∧ compatible), only evaluated in another order; a NaN
            // y fails the band as it fails validity.
            float yq = cloud[q_index + pc.plane];
            precise float ady = abs(yq - p.y);
            if (pc.ht < ady && ady < pc.hmax && q_index != p_index) {
                vec3 q = vec3(cloud[q_index], yq, cloud[q_index + 2u * pc.plane]);
                if (valid(q) && compatible(p, q)) {
                    pivot_hit = true;
                    mark(uint(vq) * pc.width + uint(uq));
                }
            }
        }
        du += step_u;
        dv += step_v;
        if (du >= rw) {
            du -= rw;
            dv += 1u;
        }
    }
    // The pivot's own mark, once per invocation instead of once per pair.
    if (pivot_hit) {
        mark(uv.y * pc.width + uv.x);
    }
}
