// vk-fast's shared part: the scratch buffer the passes hand to each other
// and the conservative tile test. Included after common.glsl.
#include "bounds.glsl"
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

// Whether a valid point of tile t may be compatible with the valid point p.
// y first: the height band rejects most tiles before x and z are read.
bool may_match(vec3 p, uint t, Reach k) {
    uint b = tile_base(t);
    float dy_max = band_dy_max(p.y, uintBitsToFloat(scratch[b + TILE_LO_Y]), uintBitsToFloat(scratch[b + TILE_HI_Y]), k);
    if (dy_max < 0.0) return false;
    vec2 lo = vec2(uintBitsToFloat(scratch[b + TILE_LO_X]), uintBitsToFloat(scratch[b + TILE_LO_Z]));
    vec2 hi = vec2(uintBitsToFloat(scratch[b + TILE_HI_X]), uintBitsToFloat(scratch[b + TILE_HI_Z]));
    return cone_meets(p, lo, hi, dy_max, k);
}
