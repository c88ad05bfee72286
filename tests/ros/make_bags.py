"""Writes rosbag2 test bags with the rosbags package (not obsdet's code).

Usage: make_bags.py MANIFEST.json OUT_DIR

The manifest (written by tests/ros.rs) lists depth frames as raw
little-endian uint16 files (millimetres), the camera matrix K and, per
frame, an accelerometer reading or null. Written:
  depth16_mcap/, depth16_db3/   16UC1 images (plain, row-padded step,
                                big-endian), camera_info, imu: both storages
  depth32_mcap/                 32FC1 images in metres
  cloud_mcap/                   organized PointCloud2 (x y z at offsets
                                4 8 12 of a 16-byte point), and cloud.pcd
                                (ASCII) with the very same float32 values
"""
import json
import sys
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_HUMBLE)
Image = TS.types['sensor_msgs/msg/Image']
CameraInfo = TS.types['sensor_msgs/msg/CameraInfo']
Imu = TS.types['sensor_msgs/msg/Imu']
PointCloud2 = TS.types['sensor_msgs/msg/PointCloud2']
PointField = TS.types['sensor_msgs/msg/PointField']
Header = TS.types['std_msgs/msg/Header']
Time = TS.types['builtin_interfaces/msg/Time']
Quaternion = TS.types['geometry_msgs/msg/Quaternion']
Vector3 = TS.types['geometry_msgs/msg/Vector3']
RegionOfInterest = TS.types['sensor_msgs/msg/RegionOfInterest']

FRAME_ID = 'camera_depth_optical_frame'


def header(ns):
    return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=FRAME_ID)


def camera_info(ns, w, h, k):
    return CameraInfo(
        header=header(ns), height=h, width=w, distortion_model='plumb_bob',
        d=np.zeros(5, dtype=np.float64), k=np.array(k, dtype=np.float64),
        r=np.eye(3).flatten(), p=np.array([k[0], 0, k[2], 0, 0, k[4], k[5], 0, 0, 0, 1, 0], dtype=np.float64),
        binning_x=0, binning_y=0,
        roi=RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))


def image_16(ns, depth, variant):
    h, w = depth.shape
    if variant == 'padded':
        step = w * 2 + 64
        rows = np.zeros((h, step), dtype=np.uint8)
        rows[:, :w * 2] = depth.astype('<u2').view(np.uint8).reshape(h, w * 2)
        return Image(header=header(ns), height=h, width=w, encoding='16UC1', is_bigendian=0, step=step,
                     data=rows.flatten())
    big = variant == 'big'
    data = depth.astype('>u2' if big else '<u2').view(np.uint8).flatten()
    return Image(header=header(ns), height=h, width=w, encoding='16UC1', is_bigendian=int(big), step=w * 2, data=data)


def image_32(ns, depth):
    h, w = depth.shape
    metres = np.where(depth == 0, np.nan, depth.astype(np.float64) / 1000.0).astype('<f4')
    return Image(header=header(ns), height=h, width=w, encoding='32FC1', is_bigendian=0, step=w * 4,
                 data=metres.view(np.uint8).flatten())


def imu(ns, accel):
    return Imu(header=header(ns), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
               orientation_covariance=np.zeros(9), angular_velocity=Vector3(x=0.0, y=0.0, z=0.0),
               angular_velocity_covariance=np.zeros(9),
               linear_acceleration=Vector3(x=accel[0], y=accel[1], z=accel[2]),
               linear_acceleration_covariance=np.zeros(9))


def write(path, plugin, topics):
    """topics: {name: (type, [(ns, message)])}"""
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {name: w.add_connection(name, kind, typestore=TS) for name, (kind, _) in topics.items()}
        stream = sorted(((ns, name, msg) for name, (_, msgs) in topics.items() for ns, msg in msgs),
                        key=lambda m: (m[0], m[1]))
        for ns, name, msg in stream:
            w.write(conns[name], ns, TS.serialize_cdr(msg, topics[name][0]))


def cloud(ns, depth, k):
    """An organized cloud in float32, 16 bytes a point: intensity, x, y, z."""
    h, w = depth.shape
    fx, cx, fy, cy = k[0], k[2], k[4], k[5]
    z = np.where(depth == 0, np.nan, depth.astype(np.float64) / 1000.0)
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pts = np.zeros((h, w, 4), dtype='<f4')
    pts[..., 0] = 1.0
    pts[..., 1] = ((u - cx) * z / fx).astype(np.float32)
    pts[..., 2] = ((v - cy) * z / fy).astype(np.float32)
    pts[..., 3] = z.astype(np.float32)
    fields = [PointField(name=n, offset=o, datatype=7, count=1) for n, o in
              [('intensity', 0), ('x', 4), ('y', 8), ('z', 12)]]
    msg = PointCloud2(header=header(ns), height=h, width=w, fields=fields, is_bigendian=False, point_step=16,
                      row_step=16 * w, data=pts.view(np.uint8).flatten(), is_dense=False)
    return msg, pts


def write_pcd(path, pts):
    h, w, _ = pts.shape
    with open(path, 'w') as f:
        f.write('# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n')
        f.write(f'WIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {w * h}\nDATA ascii\n')
        for p in pts.reshape(-1, 4):
            f.write(' '.join('nan' if np.isnan(c) else repr(float(c)) for c in p[1:]) + '\n')


def main():
    manifest = json.loads(Path(sys.argv[1]).read_text())
    out = Path(sys.argv[2])
    k = manifest['k']
    frames = [(f['stamp_ns'], np.fromfile(f['raw'], dtype='<u2').reshape(f['height'], f['width']), f['accel'])
              for f in manifest['frames']]
    w, h = frames[0][1].shape[1], frames[0][1].shape[0]
    variants = ['plain', 'padded', 'big']
    info = [(ns, camera_info(ns, w, h, k)) for ns, _, _ in frames]
    images = [(ns, image_16(ns, d, variants[i % 3])) for i, (ns, d, _) in enumerate(frames)]
    # IMU messages 10 ms before each frame that has an accelerometer reading.
    imus = [(ns - 10_000_000, imu(ns - 10_000_000, a)) for ns, _, a in frames if a is not None]
    topics = {
        '/camera/depth/image_raw': ('sensor_msgs/msg/Image', images),
        '/camera/depth/camera_info': ('sensor_msgs/msg/CameraInfo', info),
        '/imu/data': ('sensor_msgs/msg/Imu', imus),
    }
    write(out / 'depth16_mcap', StoragePlugin.MCAP, topics)
    write(out / 'depth16_db3', StoragePlugin.SQLITE3, topics)
    write(out / 'depth32_mcap', StoragePlugin.MCAP, {
        '/camera/depth/image_raw': ('sensor_msgs/msg/Image', [(ns, image_32(ns, d)) for ns, d, _ in frames]),
        '/camera/depth/camera_info': ('sensor_msgs/msg/CameraInfo', info),
    })
    ns, depth, _ = frames[0]
    msg, pts = cloud(ns, depth, k)
    write(out / 'cloud_mcap', StoragePlugin.MCAP, {'/camera/depth/points': ('sensor_msgs/msg/PointCloud2', [(ns, msg)])})
    write_pcd(out / 'cloud.pcd', pts)


if __name__ == '__main__':
    main()
