/*
 * obsdet from C: detect obstacles in a raw 16-bit depth frame and write the
 * mask (one byte a pixel, 1 = obstacle). Dependency-free C99.
 *
 *   cc -std=c99 examples/detect_depth.c -Iinclude -Ltarget/release -lobsdet \
 *      -Wl,-rpath,target/release -o detect_depth
 *   ./detect_depth WIDTH HEIGHT DEPTH.raw SCALE FX FY CX CY BACKEND MASK.out
 *
 * DEPTH.raw: WIDTH·HEIGHT little-endian uint16 values, SCALE per metre
 * (1000 = millimetres), 0 = no reading. BACKEND: cpu, vk-fast, … or
 * "default". It also shows how bad calls are reported (status + message),
 * and measures heights along gravity (the level frame: a floor estimate,
 * then a down vector as an IMU would give it), writing that mask to
 * MASK.out.level; and how a robot node bounds the threads and passes an
 * image whose rows are padded (ROS sensor_msgs/Image.step).
 */
#include "obsdet.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fail(const char *what) {
    fprintf(stderr, "detect_depth: %s: %s\n", what, obsdet_last_error());
    return 1;
}

/* A call that must fail with `want`: prints its message. */
static int expect(ObsdetStatus got, ObsdetStatus want, const char *what) {
    if (got != want) {
        fprintf(stderr, "detect_depth: %s returned %d, expected %d\n", what, (int)got, (int)want);
        return 1;
    }
    printf("rejected %s: %s\n", what, obsdet_last_error());
    return 0;
}

int main(int argc, char **argv) {
    if (argc != 11) {
        fprintf(stderr, "usage: %s WIDTH HEIGHT DEPTH.raw SCALE FX FY CX CY BACKEND MASK.out\n", argv[0]);
        return 2;
    }
    unsigned width = (unsigned)strtoul(argv[1], NULL, 10), height = (unsigned)strtoul(argv[2], NULL, 10);
    size_t n = (size_t)width * height;
    double scale = atof(argv[4]);
    ObsdetCamera camera = {atof(argv[5]), atof(argv[6]), atof(argv[7]), atof(argv[8])};
    const char *backend = strcmp(argv[9], "default") == 0 ? NULL : argv[9];

    uint16_t *depth = malloc(n * sizeof *depth);
    uint8_t *mask = malloc(n);
    FILE *in = fopen(argv[3], "rb");
    if (!depth || !mask || !in || fread(depth, sizeof *depth, n, in) != n) {
        fprintf(stderr, "detect_depth: cannot read %zu depth values from %s\n", n, argv[3]);
        return 1;
    }
    fclose(in);
    /* The raw file is little-endian; so are the machines this example targets. */

    ObsdetParams params;
    if (obsdet_params_preset("kinect", &params) != OBSDET_STATUS_OK) return fail("preset");
    params.focal = camera.fy;
    ObsdetDetector *detector = NULL;
    if (obsdet_detector_new(backend, &params, &camera, width, height, &detector) != OBSDET_STATUS_OK)
        return fail("obsdet_detector_new");

    ObsdetResult result;
    ObsdetStatus status = obsdet_detect_depth_u16(detector, depth, n, scale, mask, n, &result);
    if (status == OBSDET_STATUS_DEVICE_LOST) {
        /* The GPU is gone for this detector: a robot would free it and go on
         * with a new one, or with the "cpu" backend. */
        fprintf(stderr, "detect_depth: the GPU was lost (%s); free the detector and create another\n",
                obsdet_last_error());
        obsdet_detector_free(detector);
        return 2;
    }
    if (status != OBSDET_STATUS_OK) return fail("obsdet_detect_depth_u16");
    printf("obsdet %s: %llu obstacles, %llu valid points, %.2f ms\n", obsdet_version(),
           (unsigned long long)result.obstacles, (unsigned long long)result.valid, result.ms);

    /* The level frame: heights along gravity, here from the floor estimate;
     * a robot with an IMU would call obsdet_detector_set_down per frame. */
    uint8_t *level_mask = malloc(n);
    if (!level_mask) return 1;
    if (obsdet_detector_set_level(detector, OBSDET_LEVEL_AUTO) != OBSDET_STATUS_OK) return fail("set_level");
    if (obsdet_detect_depth_u16(detector, depth, n, scale, level_mask, n, &result) != OBSDET_STATUS_OK)
        return fail("obsdet_detect_depth_u16 (level frame)");
    printf("level frame: %llu obstacles, down (%.4f, %.4f, %.4f), camera %.3f m above the floor\n",
           (unsigned long long)result.obstacles, result.down[0], result.down[1], result.down[2],
           result.floor_height_m);
    /* What a planner takes: the objects, a laser scan and a grid of that frame. */
    ObsdetObject objects[64];
    size_t count = 0;
    ObsdetObstacleFrame frame;
    if (obsdet_detector_objects(detector, 0, objects, 64, &count, NULL, 0, &frame) != OBSDET_STATUS_OK)
        return fail("obsdet_detector_objects");
    printf("%zu objects in the %s frame\n", count, frame == OBSDET_OBSTACLE_FRAME_LEVEL ? "level" : "camera");
    for (size_t k = 0; k < count && k < 64; k++)
        printf("object %u: %llu points, %.3f m high, %.3f m away, pixels %u,%u-%u,%u\n", objects[k].id,
               (unsigned long long)objects[k].points, objects[k].height_m, objects[k].distance_m,
               objects[k].pixel_box[0], objects[k].pixel_box[1], objects[k].pixel_box[2], objects[k].pixel_box[3]);
    /* Arrays sized by a first call that reports what they need. */
    ObsdetScanInfo scan;
    if (obsdet_detector_scan(detector, NAN, NAN, NAN, NULL, 0, &scan) != OBSDET_STATUS_BAD_INPUT)
        return fail("obsdet_detector_scan (size)");
    float *ranges = malloc((size_t)scan.count * sizeof *ranges);
    if (!ranges || obsdet_detector_scan(detector, NAN, NAN, NAN, ranges, (size_t)scan.count, &scan) != OBSDET_STATUS_OK)
        return fail("obsdet_detector_scan");
    size_t returns = 0;
    for (size_t k = 0; k < scan.count; k++) returns += isfinite(ranges[k]) ? 1 : 0;
    printf("scan: %llu bins from %.3f rad, %zu with an obstacle\n", (unsigned long long)scan.count, scan.angle_min,
           returns);
    free(ranges);
    ObsdetGridInfo grid;
    (void)obsdet_detector_grid(detector, NAN, NULL, 0, &grid);
    int8_t *cells = malloc((size_t)(grid.width * grid.height));
    if (!cells || obsdet_detector_grid(detector, NAN, cells, (size_t)(grid.width * grid.height), &grid) != OBSDET_STATUS_OK)
        return fail("obsdet_detector_grid");
    size_t occupied = 0;
    for (size_t k = 0; k < grid.width * grid.height; k++) occupied += cells[k] == 100 ? 1 : 0;
    printf("grid: %llux%llu cells of %.2f m, %zu occupied\n", (unsigned long long)grid.width,
           (unsigned long long)grid.height, grid.resolution, occupied);
    free(cells);

    ObsdetResult given;
    if (obsdet_detector_set_down(detector, result.down[0], result.down[1], result.down[2]) != OBSDET_STATUS_OK ||
        obsdet_detect_depth_u16(detector, depth, n, scale, mask + 0, n, &given) != OBSDET_STATUS_OK)
        return fail("obsdet_detector_set_down");
    if (given.level != OBSDET_LEVEL_GIVEN || given.obstacles != result.obstacles) {
        fprintf(stderr, "detect_depth: the given down vector gave %llu obstacles, the estimate %llu\n",
                (unsigned long long)given.obstacles, (unsigned long long)result.obstacles);
        return 1;
    }
    if (obsdet_detector_set_level(detector, OBSDET_LEVEL_CAMERA) != OBSDET_STATUS_OK) return fail("set_level");
    if (obsdet_detect_depth_u16(detector, depth, n, scale, mask, n, &result) != OBSDET_STATUS_OK)
        return fail("obsdet_detect_depth_u16 (camera frame)");

    if (strcmp(obsdet_version(), OBSDET_VERSION_STRING) != 0) {
        fprintf(stderr, "detect_depth: header %s, library %s\n", OBSDET_VERSION_STRING, obsdet_version());
        return 1;
    }
    /* One thread, rows padded to a step of 2·width + 6 bytes: the same mask. */
    size_t step = 2 * (size_t)width + 6;
    unsigned char *padded = calloc(step, height);
    uint8_t *step_mask = malloc(n);
    if (!padded || !step_mask) return 1;
    for (uint32_t v = 0; v < height; v++) memcpy(padded + v * step, depth + (size_t)v * width, 2 * (size_t)width);
    if (obsdet_detector_set_threads(detector, 1) != OBSDET_STATUS_OK) return fail("obsdet_detector_set_threads");
    if (obsdet_detect_depth_u16_step(detector, padded, step * height, step, scale, step_mask, n, NULL) !=
        OBSDET_STATUS_OK)
        return fail("obsdet_detect_depth_u16_step");
    if (memcmp(step_mask, mask, n) != 0) {
        fprintf(stderr, "detect_depth: the padded image on one thread gave another mask\n");
        return 1;
    }
    printf("obsdet %d.%d.%d: one thread, rows of %zu bytes: the same mask\n", OBSDET_VERSION_MAJOR,
           OBSDET_VERSION_MINOR, OBSDET_VERSION_PATCH, step);
    if (obsdet_detector_set_threads(detector, 0) != OBSDET_STATUS_OK) return fail("obsdet_detector_set_threads");

    int bad = 0;
    bad |= expect(obsdet_detect_depth_u16_step(detector, padded, step * height, 2 * (size_t)width - 1, scale,
                                               step_mask, n, NULL),
                  OBSDET_STATUS_INVALID_ARGUMENT, "a row step shorter than a row");
    free(padded);
    free(step_mask);
    bad |= expect(obsdet_detector_set_down(detector, 0.0, 0.0, 0.0), OBSDET_STATUS_INVALID_ARGUMENT,
                  "a zero down vector");
    bad |= expect(obsdet_detect_depth_u16(NULL, depth, n, scale, mask, n, NULL), OBSDET_STATUS_NULL_POINTER,
                  "a NULL detector");
    bad |= expect(obsdet_detect_depth_u16(detector, NULL, n, scale, mask, n, NULL), OBSDET_STATUS_NULL_POINTER,
                  "a NULL depth image");
    bad |= expect(obsdet_detect_depth_u16(detector, depth, n - 1, scale, mask, n, NULL), OBSDET_STATUS_BAD_INPUT,
                  "a depth image of the wrong size");
    bad |= expect(obsdet_detect_depth_u16(detector, depth, n, scale, mask, n - 1, NULL), OBSDET_STATUS_BAD_INPUT,
                  "a mask of the wrong size");
    bad |= expect(obsdet_detect_depth_u16(detector, depth, n, -1.0, mask, n, NULL), OBSDET_STATUS_INVALID_ARGUMENT,
                  "a negative depth scale");
    ObsdetDetector *none = NULL;
    bad |= expect(obsdet_detector_new("gpu-magic", &params, &camera, width, height, &none), OBSDET_STATUS_BACKEND,
                  "an unknown backend");
    params.theta_deg = 95.0;
    bad |= expect(obsdet_detector_new(NULL, &params, &camera, width, height, &none), OBSDET_STATUS_INVALID_ARGUMENT,
                  "a slope above 90 degrees");
    if (bad || none != NULL) return 1;

    FILE *out = fopen(argv[10], "wb");
    if (!out || fwrite(mask, 1, n, out) != n || fclose(out) != 0) {
        fprintf(stderr, "detect_depth: cannot write %s\n", argv[10]);
        return 1;
    }
    char level_path[4096];
    snprintf(level_path, sizeof level_path, "%s.level", argv[10]);
    out = fopen(level_path, "wb");
    if (!out || fwrite(level_mask, 1, n, out) != n || fclose(out) != 0) {
        fprintf(stderr, "detect_depth: cannot write %s\n", level_path);
        return 1;
    }
    free(level_mask);
    obsdet_detector_free(detector);
    free(depth);
    free(mask);
    return 0;
}
