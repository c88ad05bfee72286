"""Patchwork++ (pypatchworkpp, not obsdet's code) on LiDAR scans, for
`obsdet bench --peer patchwork`.

Usage: patchwork.py OUT_DIR REPEAT SCAN.bin...

For each scan (KITTI velodyne .bin: float32 x y z reflectance) runs
Patchwork++ with its default parameters REPEAT times, writes the indices
of its non-ground points to OUT_DIR/<stem>.nonground (little-endian
uint32) and prints one JSON object: per scan, the fastest time in ms.
"""
import json
import sys
import time
from pathlib import Path

import numpy as np
import pypatchworkpp


def main():
    out, repeat, scans = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]
    out.mkdir(parents=True, exist_ok=True)
    params = pypatchworkpp.Parameters()
    params.verbose = False
    pw = pypatchworkpp.patchworkpp(params)
    times = {}
    for scan in scans:
        points = np.fromfile(scan, dtype='<f4').reshape(-1, 4).astype(np.float64)
        best = float('inf')
        for _ in range(repeat):
            t = time.perf_counter()
            pw.estimateGround(points)
            best = min(best, (time.perf_counter() - t) * 1e3)
        nonground = np.asarray(pw.getNongroundIndices(), dtype='<u4')
        nonground.tofile(out / (Path(scan).stem + '.nonground'))
        times[scan] = {'ms': best, 'points': int(len(points)), 'nonground': int(len(nonground))}
    print(json.dumps(times))


if __name__ == '__main__':
    main()
