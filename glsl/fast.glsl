// vk-fast's shared part: the scratch buffer the passes hand to each other
// and the conservative tile test. Included after common.glsl.
//
// Scratch, in 32-bit words (the fields: src/vk/layout.rs, `scratch`):
//   PIXEL_WORDS per pixel   o_lo, o_hi, a (fast_tiles); an invalid pixel
//                           has o_lo = 1 > o_hi = 0, no window
//   then TILE_WORDS a tile  its box lo, hi (float bits), o_lo, o_hi, a, count
//   then ROW_WORDS a row    the tile row's largest o_hi and a (fast_rows)
// Tiles are TILE × TILE pixels, row-major, ceil(W/TILE) across.
layout(std430, set = 0, binding = BINDING_SCRATCH) buffer Scratch { uint scratch[]; };

const uint EMPTY_O_LO = 0xffffffffu;

uint tiles_across() { return (pc.width + TILE - 1u) / TILE; }
uint tiles_down() { return (pc.height + TILE - 1u) / TILE; }
uint tile_base(uint t) { return PIXEL_WORDS * pc.width * pc.height + TILE_WORDS * t; }
uint row_base(uint ty) { return tile_base(tiles_across() * tiles_down()) + ROW_WORDS * ty; }

// The pixel's window reach (o_lo, o_hi, a); o_lo > o_hi when invalid.
uvec3 window_of(uint pixel) {
    uint b = PIXEL_WORDS * pixel;
    return uvec3(scratch[b + PIXEL_O_LO], scratch[b + PIXEL_O_HI], scratch[b + PIXEL_A]);
}

// The point of image pixel (u, v) from the padded planes.
uint padded(uint u, uint v) { return (v + pc.pad_top) * pc.pitch + u + pc.pad_x; }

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

// Whether a valid point of tile t may be compatible with the valid point p.
bool may_match(vec3 p, uint t, Reach k) {
    uint b = tile_base(t);
    // y first: the height band rejects most tiles before x and z are read.
    float y_lo = uintBitsToFloat(scratch[b + TILE_LO_Y]) - p.y - PAD;
    float y_hi = uintBitsToFloat(scratch[b + TILE_HI_Y]) - p.y + PAD;
    float dy_min = y_lo >= 0.0 ? y_lo : (y_hi <= 0.0 ? -y_hi : 0.0);
    float dy_max = y_lo >= 0.0 ? y_hi : (y_hi <= 0.0 ? -y_lo : max(-y_lo, y_hi));
    // An empty tile (lo = +inf, hi = -inf) fails here.
    if (!(dy_max > k.ht_lo && dy_min < k.hmax_hi)) return false;
    float r = min(dy_max, k.hmax_hi) * k.cone + PAD;
    float gx = gap(uintBitsToFloat(scratch[b + TILE_LO_X]), uintBitsToFloat(scratch[b + TILE_HI_X]), p.x);
    float gz = gap(uintBitsToFloat(scratch[b + TILE_LO_Z]), uintBitsToFloat(scratch[b + TILE_HI_Z]), p.z);
    return gx * gx + gz * gz <= r * r;
}
