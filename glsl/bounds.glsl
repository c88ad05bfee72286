// The conservative box test shared by vk-fast (tiles) and vk-full (grid
// cells), the GLSL side of src/cpu/bounds.rs: whether some point of the box
// [lo, hi] may be compatible with the valid point p. Included after
// common.glsl.
//
// Relative slack on every bound (src/cpu/bounds.rs: SLACK), and an absolute
// one for underflow. The bounds are taken in f32 from values each pair's
// f32 arithmetic also sees: rounding is monotone, so a tile's box still
// contains every pair's computed dy, and 1e-3 is far above the predicate's
// few-ulp rounding; only pairs the predicate rejects are skipped.
const float SLACK = 1e-3;
const float PAD = 1e-6;

float gap(float lo, float hi, float v) {
    return v < lo ? lo - v : (v > hi ? v - hi : 0.0);
}

// The bounds' constants, computed once per search (not per tile).
struct Reach {
    float ht_lo;
    float hmax_hi;
    float cone; // dx² + dz² < dy² · cot² θ_T for a compatible pair, widened
};

Reach reach() {
    return Reach(pc.ht * (1.0 - SLACK), pc.hmax * (1.0 + SLACK), sqrt(((1.0 - pc.s2) / pc.s2) * (1.0 + SLACK) + 1e-5));
}

// The largest |dy| between p and a box whose y spans [lo_y, hi_y], or -1
// when no |dy| of it can lie in the height band (an empty box, lo = +inf
// and hi = -inf, fails here).
float band_dy_max(float p_y, float lo_y, float hi_y, Reach k) {
    float y_lo = lo_y - p_y - PAD;
    float y_hi = hi_y - p_y + PAD;
    float dy_min = y_lo >= 0.0 ? y_lo : (y_hi <= 0.0 ? -y_hi : 0.0);
    float dy_max = y_lo >= 0.0 ? y_hi : (y_hi <= 0.0 ? -y_lo : max(-y_lo, y_hi));
    return (dy_max > k.ht_lo && dy_min < k.hmax_hi) ? dy_max : -1.0;
}

// Whether the box's x and z reach within the slope cone of height dy_max.
bool cone_meets(vec3 p, vec2 lo_xz, vec2 hi_xz, float dy_max, Reach k) {
    float r = min(dy_max, k.hmax_hi) * k.cone + PAD;
    float gx = gap(lo_xz.x, hi_xz.x, p.x);
    float gz = gap(lo_xz.y, hi_xz.y, p.z);
    return gx * gx + gz * gz <= r * r;
}

// Both tests: y first, since the height band rejects most boxes.
bool box_may_match(vec3 p, vec3 lo, vec3 hi, Reach k) {
    float dy_max = band_dy_max(p.y, lo.y, hi.y, k);
    return dy_max >= 0.0 && cone_meets(p, lo.xz, hi.xz, dy_max, k);
}
