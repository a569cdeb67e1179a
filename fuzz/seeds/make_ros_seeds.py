#!/usr/bin/env python3
"""Writes the seeds of the cdr_image and mcap_image targets (see fuzz/README.md) from the first
EuRoC frame pair, cropped small, with PyPI's mcap-ros2-support (its CDR serializer and writer)."""
import io
import sys
from pathlib import Path

from mcap.writer import CompressionType
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.writer import Writer
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "crates/cogstereo-ros/python"))
from euroc_bag import COMPRESSED_DEF, IMAGE_DEF, frames  # noqa: E402

data = Path(sys.argv[1])
here = Path(__file__).resolve().parent
t, left, right = frames(data)[0]
encode = serialize_dynamic("sensor_msgs/msg/Image", IMAGE_DEF)["sensor_msgs/msg/Image"]


def crop(path, w=24, h=16, mode="L"):
    return Image.open(path).convert(mode).crop((627, 186, 627 + w, 186 + h))


def raw_msg(img, encoding):
    channels = {"L": 1, "RGB": 3, "RGBA": 4}[img.mode]
    return {"header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "cam0"},
            "height": img.height, "width": img.width, "encoding": encoding, "is_bigendian": 0,
            "step": img.width * channels, "data": img.tobytes()}


(here / "cdr_image").mkdir(exist_ok=True)
(here / "cdr_image/euroc-mono8-24x16.cdr").write_bytes(bytes(encode(raw_msg(crop(left), "mono8"))))
(here / "cdr_image/euroc-rgb8-8x4.cdr").write_bytes(bytes(encode(raw_msg(crop(left, 8, 4, "RGB"), "rgb8"))))
(here / "mcap_image").mkdir(exist_ok=True)
for name, compression in (("euroc-raw-zstd.mcap", CompressionType.ZSTD), ("euroc-png-none.mcap", CompressionType.NONE)):
    with open(here / "mcap_image" / name, "wb") as f:
        w = Writer(f, compression=compression)
        if "png" in name:
            s = w.register_msgdef("sensor_msgs/msg/CompressedImage", COMPRESSED_DEF)
            for topic, p in (("/cam0/image_raw", left), ("/cam1/image_raw", right)):
                buf = io.BytesIO()
                crop(p).save(buf, format="PNG")
                w.write_message(topic, s, {"header": raw_msg(crop(p), "mono8")["header"], "format": "png",
                                           "data": buf.getvalue()}, log_time=t)
        else:
            s = w.register_msgdef("sensor_msgs/msg/Image", IMAGE_DEF)
            for topic, p in (("/cam0/image_raw", left), ("/cam1/image_raw", right)):
                w.write_message(topic, s, raw_msg(crop(p), "mono8"), log_time=t)
        w.finish()
print("seeds written")
