"""Reads a bag obsdet wrote, with the rosbags package (not obsdet's code).

Usage: read_bag.py BAG OUT_DIR

Prints one JSON object: per topic, its type and messages (log time, header
stamp, frame_id and the sizes of each); writes each mask's pixels to
OUT_DIR/mask_<sec>_<nanosec>.bin. The messages are decoded with the
definitions embedded in the bag.
"""
import json
import sys
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader


def main():
    bag, out = Path(sys.argv[1]), Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    topics = {}
    with AnyReader([bag]) as reader:
        for conn in reader.connections:
            topics[conn.topic] = {'type': conn.msgtype, 'messages': []}
        for conn, log_time, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            entry = {'log_time': log_time, 'sec': msg.header.stamp.sec, 'nanosec': msg.header.stamp.nanosec,
                     'frame_id': msg.header.frame_id}
            if conn.msgtype == 'sensor_msgs/msg/Image':
                entry.update(width=msg.width, height=msg.height, encoding=msg.encoding, step=msg.step)
                data = np.asarray(msg.data, dtype=np.uint8)
                data.tofile(out / f'mask_{msg.header.stamp.sec}_{msg.header.stamp.nanosec:09d}.bin')
            elif conn.msgtype == 'sensor_msgs/msg/PointCloud2':
                entry.update(width=msg.width, height=msg.height, point_step=msg.point_step,
                             fields=[f.name for f in msg.fields], bytes=len(msg.data))
            elif conn.msgtype == 'sensor_msgs/msg/LaserScan':
                entry.update(ranges=len(msg.ranges), angle_min=float(msg.angle_min), angle_max=float(msg.angle_max),
                             finite=int(np.isfinite(np.asarray(msg.ranges)).sum()))
            topics[conn.topic]['messages'].append(entry)
    print(json.dumps(topics))


if __name__ == '__main__':
    main()
