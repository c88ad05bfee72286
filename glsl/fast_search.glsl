// vk-fast's two searches, as in the `cpu` backend (src/cpu/proper.rs, where
// each pruning step is argued exact): the proper mask holds x iff some
// compatible y has y ∈ W(x) (upward) or x ∈ W(y) (downward). Each search
// stops at its first partner and returns it (NONE without one); tiles whose
// bounds exclude every partner are skipped. Included after fast.glsl.
const uint NONE = 0xffffffffu;

// The candidate at (uq, vq), height band first (most candidates fail it).
bool partner(vec3 p, uint uq, uint vq, bool pivot_first) {
    uint qi = padded(uq, vq);
    float yq = cloud[qi + pc.plane];
    precise float ady = abs(yq - p.y);
    if (!(pc.ht < ady && ady < pc.hmax)) return false;
    vec3 q = vec3(cloud[qi], yq, cloud[qi + 2u * pc.plane]);
    return valid(q) && (pivot_first ? compatible(q, p) : compatible(p, q));
}

uint upward(uint u, uint v, vec3 p) {
    Reach k = reach();
    uvec3 r = window_of(v * pc.width + u);
    if (v < r.x) return NONE;
    uint v1 = v - r.x;
    uint v0 = v >= r.y ? v - r.y : 0u;
    uint u0 = u >= r.z ? u - r.z : 0u;
    uint u1 = min(u + r.z, pc.width - 1u);
    for (uint ty = v0 / TILE; ty <= v1 / TILE; ty++) {
        for (uint tx = u0 / TILE; tx <= u1 / TILE; tx++) {
            if (!may_match(p, ty * tiles_across() + tx, k)) continue;
            // One flat loop over the tile's part of the window: CPU devices
            // run every loop at least once per lane group, so nesting costs.
            uint ua = max(tx * TILE, u0), ub = min(tx * TILE + TILE - 1u, u1);
            uint vb = min(ty * TILE + TILE - 1u, v1);
            for (uint uq = ua, vq = max(ty * TILE, v0); vq <= vb;) {
                if ((uq != u || vq != v) && partner(p, uq, vq, false)) return vq * pc.width + uq;
                if (uq == ub) {
                    uq = ua;
                    vq++;
                } else {
                    uq++;
                }
            }
        }
    }
    return NONE;
}

uint downward(uint u, uint v, vec3 p) {
    Reach k = reach();
    for (uint ty = v / TILE; ty < tiles_down(); ty++) {
        uint row_hi = scratch[row_base(ty) + ROW_O_HI];
        uint row_a = scratch[row_base(ty) + ROW_A];
        uint top = ty * TILE;
        if (top > v + row_hi) continue; // no pivot of this tile row reaches x
        uint c0 = (u >= row_a ? u - row_a : 0u) / TILE;
        uint c1 = min(u + row_a, pc.width - 1u) / TILE;
        uint bottom = min(top + TILE - 1u, pc.height - 1u);
        for (uint tx = c0; tx <= c1; tx++) {
            uint t = ty * tiles_across() + tx;
            uint b = tile_base(t);
            uint left = tx * TILE;
            uint right = min(left + TILE - 1u, pc.width - 1u);
            uint gap_u = u < left ? left - u : (u > right ? u - right : 0u);
            // Some pivot y of the tile must have v_y − o_hi ≤ v ≤ v_y − o_lo.
            if (scratch[b + TILE_COUNT] == 0u || gap_u > scratch[b + TILE_A] || top > v + scratch[b + TILE_O_HI] ||
                bottom < v + scratch[b + TILE_O_LO] || !may_match(p, t, k)) {
                continue;
            }
            for (uint uy = left, vy = max(top, v); vy <= bottom;) {
                // The pair first: its height band rejects most candidates
                // with one load, before the window's three.
                if ((uy != u || vy != v) && partner(p, uy, vy, true)) {
                    uvec3 r = window_of(vy * pc.width + uy);
                    uint dv = vy - v;
                    uint du = uy > u ? uy - u : u - uy;
                    if (dv >= r.x && dv <= r.y && du <= r.z) return vy * pc.width + uy;
                }
                if (uy == right) {
                    uy = left;
                    vy++;
                } else {
                    uy++;
                }
            }
        }
    }
    return NONE;
}
