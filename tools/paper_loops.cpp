// An independent C++ version of the paper's projected loops, the yardstick
// of obsdet's cpu-single and cpu-multi (`obsdet bench --cxx` builds it with
// g++ -O3 -march=native -ffp-contract=off -fopenmp and runs it on the same
// frames). Written from docs/method.md, not from the Rust code: the proper
// window of each valid pivot, four nested loops (pivot row, pivot column,
// window row, window column), validity precomputed, every window pixel
// visited, no pruning and no early exit; rows of pivots handed out one at
// a time (OpenMP dynamic) for the threaded run. -ffp-contract=off keeps one
// f32 rounding per operation (no fused multiply-add), as the definition
// asks, so the mask is bit-identical to obsdet's.
//
// Usage: paper_loops FRAME.bin MASK_OUT REPEAT
// FRAME.bin (little-endian): "OBSDETPL", u32 width, u32 height, f32 c_lo,
// c_hi, c_a, ht, hmax, s2, then width·height f32 each of x, y, z (the
// coordinates the predicate sees), the camera-frame z that sizes windows,
// and one byte of validity per pixel. Prints one JSON line:
// {"single_ms": best of REPEAT, "multi_ms": best of REPEAT, "threads": n};
// writes the threaded run's mask (one byte a pixel) to MASK_OUT.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

namespace {

struct Frame {
    uint32_t w = 0, h = 0;
    float c_lo = 0, c_hi = 0, c_a = 0, ht = 0, hmax = 0, s2 = 0;
    std::vector<float> x, y, z, wz;
    std::vector<uint8_t> valid;
};

// The least k >= 0 with float(k) * z >= c, capped at cap.
uint32_t ceil_div(float c, float z, uint32_t cap) {
    double q = std::ceil(double(c) / double(z));
    uint32_t k = std::isnan(q) ? 0 : uint32_t(std::min(std::max(q, 0.0), double(cap)));
    while (k > 0 && float(k - 1) * z >= c) k--;
    while (k < cap && !(float(k) * z >= c)) k++;
    return k;
}

// The greatest k >= 0 with float(k) * z <= c, capped at cap.
uint32_t floor_div(float c, float z, uint32_t cap) {
    double q = std::floor(double(c) / double(z));
    uint32_t k = std::isnan(q) ? 0 : uint32_t(std::min(std::max(q, 0.0), double(cap)));
    while (k > 0 && !(float(k) * z <= c)) k--;
    while (k < cap && float(k + 1) * z <= c) k++;
    return k;
}

inline bool compatible(const Frame& f, float px, float py, float pz, float qx, float qy, float qz) {
    float dx = qx - px, dy = qy - py, dz = qz - pz;
    float ady = std::fabs(dy);
    return f.ht < ady && ady < f.hmax && ady * ady > f.s2 * ((dx * dx + dy * dy) + dz * dz);
}

// The window of pivot (u, v): the pivot row's loop body.
template <typename Mark>
void pivot_row(const Frame& f, uint32_t v, uint8_t* mask, Mark mark) {
    const uint32_t cap = std::max(f.w, f.h);
    for (uint32_t u = 0; u < f.w; u++) {
        const size_t p = size_t(v) * f.w + u;
        if (!f.valid[p]) continue;
        const float z = f.wz[p];
        const int64_t o_lo = floor_div(f.c_lo, z, cap), o_hi = ceil_div(f.c_hi, z, cap), a = ceil_div(f.c_a, z, cap);
        const int64_t u0 = std::max<int64_t>(0, int64_t(u) - a), u1 = std::min<int64_t>(f.w - 1, int64_t(u) + a);
        const int64_t v0 = std::max<int64_t>(0, int64_t(v) - o_hi), v1 = std::min<int64_t>(f.h - 1, int64_t(v) - o_lo);
        const float px = f.x[p], py = f.y[p], pz = f.z[p];
        bool hit = false;
        for (int64_t vq = v0; vq <= v1; vq++) {
            const size_t row = size_t(vq) * f.w;
            for (int64_t uq = u0; uq <= u1; uq++) {
                const size_t q = row + size_t(uq);
                if (f.valid[q] && compatible(f, px, py, pz, f.x[q], f.y[q], f.z[q])) {
                    mark(mask, q);
                    hit = true;
                }
            }
        }
        if (hit) mark(mask, p);
    }
}

bool read(const char* path, Frame& f) {
    std::ifstream in(path, std::ios::binary);
    char magic[8];
    if (!in.read(magic, 8) || std::memcmp(magic, "OBSDETPL", 8) != 0) return false;
    float c[6];
    if (!in.read(reinterpret_cast<char*>(&f.w), 4) || !in.read(reinterpret_cast<char*>(&f.h), 4)) return false;
    if (!in.read(reinterpret_cast<char*>(c), sizeof c)) return false;
    f.c_lo = c[0], f.c_hi = c[1], f.c_a = c[2], f.ht = c[3], f.hmax = c[4], f.s2 = c[5];
    const size_t n = size_t(f.w) * f.h;
    for (auto* plane : {&f.x, &f.y, &f.z, &f.wz}) {
        plane->resize(n);
        if (!in.read(reinterpret_cast<char*>(plane->data()), std::streamsize(n * 4))) return false;
    }
    f.valid.resize(n);
    return bool(in.read(reinterpret_cast<char*>(f.valid.data()), std::streamsize(n)));
}

double ms_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 4) {
        std::fprintf(stderr, "usage: paper_loops FRAME.bin MASK_OUT REPEAT\n");
        return 2;
    }
    Frame f;
    if (!read(argv[1], f)) {
        std::fprintf(stderr, "paper_loops: %s is not a complete frame file\n", argv[1]);
        return 1;
    }
    const int repeat = std::max(1, std::atoi(argv[3]));
    const size_t n = size_t(f.w) * f.h;
    std::vector<uint8_t> single(n), multi(n);
    double best_single = 1e300, best_multi = 1e300;
    for (int r = 0; r < repeat; r++) {
        std::fill(single.begin(), single.end(), 0);
        auto t = std::chrono::steady_clock::now();
        for (uint32_t v = 0; v < f.h; v++) pivot_row(f, v, single.data(), [](uint8_t* m, size_t i) { m[i] = 1; });
        best_single = std::min(best_single, ms_since(t));
    }
    for (int r = 0; r < repeat; r++) {
        std::fill(multi.begin(), multi.end(), 0);
        auto t = std::chrono::steady_clock::now();
        // Marks only go from 0 to 1: relaxed atomic byte stores.
#pragma omp parallel for schedule(dynamic, 1)
        for (int64_t v = 0; v < int64_t(f.h); v++) {
            pivot_row(f, uint32_t(v), multi.data(), [](uint8_t* m, size_t i) {
                __atomic_store_n(&m[i], uint8_t(1), __ATOMIC_RELAXED);
            });
        }
        best_multi = std::min(best_multi, ms_since(t));
    }
    if (single != multi) {
        std::fprintf(stderr, "paper_loops: the threaded mask differs from the single-threaded one\n");
        return 1;
    }
    std::ofstream out(argv[2], std::ios::binary);
    if (!out.write(reinterpret_cast<const char*>(multi.data()), std::streamsize(n))) {
        std::fprintf(stderr, "paper_loops: cannot write %s\n", argv[2]);
        return 1;
    }
    std::printf("{\"single_ms\": %.3f, \"multi_ms\": %.3f, \"threads\": %d}\n", best_single, best_multi,
                omp_get_max_threads());
    return 0;
}
