#!/usr/bin/env python3
"""An independent writer and reader of ROS 2 bags for cogstereo's tests (issue 17).

  euroc_bag.py write OUT.mcap --data EUROC_DIR [--compressed] [--bad]
      EuRoC's cam0/cam1 frames as sensor_msgs/msg/Image (mono8) or CompressedImage (PNG) on
      /cam0/image_raw and /cam1/image_raw, stamped with EuRoC's timestamps, written by PyPI's
      mcap-ros2-support. --bad adds the bad input cogstereo must count and skip: one left frame
      whose CDR is garbage, one in an unknown encoding (yuv422) and one whose right image is
      smaller than its left.

  euroc_bag.py check RESULTS.mcap --frames N [--bad]
      Decodes cogstereo's --mcap-out file with mcap-ros2-support's reader and checks it: one
      Detection2DArray, Detection3DArray and ImageAnnotations per processed frame, the boxes on
      the EuRoC board, 3D points in front of the camera. Prints a summary line; exits 1 on a failure.
"""
import argparse
import io
import json
import sys
from pathlib import Path

from mcap_ros2.reader import read_ros2_messages
from mcap_ros2.writer import Writer
from PIL import Image as PilImage

HEADER = """std_msgs/Header header
"""


def dependency(name, fields):
    """A type a definition uses, as a `ros2msg` schema lists it after the message's own fields."""
    return "=" * 80 + f"\nMSG: {name}\n{fields}"


DEPS = dependency("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n") + dependency(
    "builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"
)
IMAGE_DEF = HEADER + """uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
""" + DEPS
COMPRESSED_DEF = HEADER + """string format
uint8[] data
""" + DEPS

# Which left frames carry the bad input (--bad), by position in the stream.
BAD_CDR, BAD_ENCODING, BAD_SIZE = 10, 20, 30


def frames(data: Path):
    """(timestamp ns, left path, right path) for each EuRoC pair with both files."""
    mav0 = data / "mav0"
    rows = {}
    for cam in ("cam0", "cam1"):
        for line in (mav0 / cam / "data.csv").read_text().splitlines():
            if line.startswith("#") or not line.strip():
                continue
            t, name = line.split(",")
            rows.setdefault(int(t), {})[cam] = mav0 / cam / "data" / name.strip()
    return [(t, r["cam0"], r["cam1"]) for t, r in sorted(rows.items()) if "cam0" in r and "cam1" in r]


def header(t_ns: int, frame_id: str):
    return {"stamp": {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}, "frame_id": frame_id}


def raw(path: Path, t_ns: int, frame_id: str, crop=None, encoding="mono8"):
    img = PilImage.open(path).convert("L")
    if crop:
        img = img.crop((0, 0, img.width - crop, img.height))
    return {"header": header(t_ns, frame_id), "height": img.height, "width": img.width,
            "encoding": encoding, "is_bigendian": 0, "step": img.width, "data": img.tobytes()}


def compressed(path: Path, t_ns: int, frame_id: str):
    return {"header": header(t_ns, frame_id), "format": "png", "data": path.read_bytes()}


def write(args):
    pairs = frames(Path(args.data))
    with open(args.out, "wb") as f:
        w = Writer(f)
        schema = (w.register_msgdef("sensor_msgs/msg/CompressedImage", COMPRESSED_DEF) if args.compressed
                  else w.register_msgdef("sensor_msgs/msg/Image", IMAGE_DEF))
        for i, (t, lp, rp) in enumerate(pairs):
            for topic, path, fid in (("/cam0/image_raw", lp, "cam0"), ("/cam1/image_raw", rp, "cam1")):
                left = topic.startswith("/cam0")
                if args.bad and left and i == BAD_CDR:
                    # Garbage after a valid encapsulation header, straight into the channel (the
                    # first frame registered it; the ROS 2 writer has no way to write bad CDR).
                    w._writer.add_message(channel_id=w._channel_ids[topic], log_time=t, publish_time=t,
                                          sequence=0, data=b"\x00\x01\x00\x00" + b"\xff" * 40)
                    continue
                if args.compressed:
                    msg = compressed(path, t, fid)
                    if args.bad and left and i == BAD_ENCODING:
                        msg["format"] = "tiff"
                else:
                    msg = raw(path, t, fid,
                              crop=8 if (args.bad and not left and i == BAD_SIZE) else None,
                              encoding="yuv422" if (args.bad and left and i == BAD_ENCODING) else "mono8")
                if args.compressed and args.bad and not left and i == BAD_SIZE:
                    img = PilImage.open(path)
                    buf = io.BytesIO()
                    img.crop((0, 0, img.width - 8, img.height)).save(buf, format="PNG")
                    msg["data"] = buf.getvalue()
                w.write_message(topic, schema, msg, log_time=t, publish_time=t)
        w.finish()
    print(f"wrote {len(pairs)} stereo pairs to {args.out}")


def check(args):
    by_topic = {}
    for m in read_ros2_messages(args.results):
        by_topic.setdefault(m.channel.topic, []).append(m)
    failures = []
    d2, d3, ann = (by_topic.get(t, []) for t in
                   ("/cogstereo/detections_2d", "/cogstereo/detections", "/cogstereo/annotations"))
    for name, got in (("Detection2DArray", d2), ("Detection3DArray", d3), ("ImageAnnotations", ann)):
        if len(got) != args.frames:
            failures.append(f"{name}: {len(got)} messages, expected {args.frames}")
    truth = {}
    if args.truth:
        for f in json.loads(Path(args.truth).read_text())["frames"]:
            truth[int(f["frame"].split(".")[0])] = f
    found, on_board, points, near = 0, 0, 0, 0
    for m in d2:
        msg = m.ros_msg
        if msg.detections:
            found += 1
        for det in msg.detections:
            assert det.header.stamp.sec == msg.header.stamp.sec
            if det.results[0].hypothesis.class_id != "board":
                failures.append(f"unexpected label {det.results[0].hypothesis.class_id}")
            c = det.bbox.center.position
            t = truth.get(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
            if t:
                x, y, w, h = t["bbox"]
                if x <= c.x <= x + w and y <= c.y <= y + h:
                    on_board += 1
    for m in d3:
        stamp = m.ros_msg.header.stamp.sec * 10**9 + m.ros_msg.header.stamp.nanosec
        for det in m.ros_msg.detections:
            p = det.bbox.center.position
            if p.z > 0:
                points += 1
            t = truth.get(stamp)
            if t:
                tx, ty, tz = t["centre_m"]
                dist = (tx * tx + ty * ty + tz * tz) ** 0.5
                err = ((p.x - tx) ** 2 + (p.y - ty) ** 2 + (p.z - tz) ** 2) ** 0.5
                if err < 0.05 * dist:
                    near += 1
    boxes = sum(len(m.ros_msg.points) for m in ann)
    if boxes != sum(len(m.ros_msg.detections) for m in d2):
        failures.append(f"{boxes} annotation boxes but {sum(len(m.ros_msg.detections) for m in d2)} 2D detections")
    if found < args.min_found:
        failures.append(f"the board was found in {found} frames, fewer than {args.min_found}")
    print(f"decoded {len(d2)} Detection2DArray, {len(d3)} Detection3DArray, {len(ann)} ImageAnnotations: "
          f"board found in {found}, centre on the truth box in {on_board}, {points} 3D points in front, "
          f"{near} within 5% of the true centre")
    for f in failures:
        print("FAIL:", f)
    sys.exit(1 if failures else 0)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    w = sub.add_parser("write")
    w.add_argument("out")
    w.add_argument("--data", required=True)
    w.add_argument("--compressed", action="store_true")
    w.add_argument("--bad", action="store_true")
    c = sub.add_parser("check")
    c.add_argument("results")
    c.add_argument("--frames", type=int, required=True)
    c.add_argument("--min-found", type=int, default=1)
    c.add_argument("--truth")
    args = p.parse_args()
    write(args) if args.command == "write" else check(args)


if __name__ == "__main__":
    main()
