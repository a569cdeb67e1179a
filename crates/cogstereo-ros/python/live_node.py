#!/usr/bin/env python3
"""A real Zenoh peer for `cogstereo node` (issue 17): PyPI's eclipse-zenoh publishes EuRoC's
frames as rmw_zenoh would (sensor_msgs/msg/Image in CDR made by mcap-ros2-support's
serializer, on rmw_zenoh keys, with rmw_zenoh's attachment), and reads the node's detections
back (decoded by mcap-ros2-support's deserializer from message definitions written here, not
taken from cogstereo).

  live_node.py check --bin target/release/cogstereo --data EUROC_DIR --kb K.db
      Lockstep: each pair is sent once the previous one's detections came back, so every pair is
      processed. Checks one Detection2DArray and one Detection3DArray per pair, stamped with the
      left image's header, on keys with a RIHS01 hash and with a 33-byte attachment whose
      sequence counts up; the board's box centre on the truth box and its 3D point within 5% of
      the true centre in most frames; then the bad input (malformed CDR, an unknown encoding, a
      size mismatch) counted in the node's summary, and the node still running after it.

  live_node.py load --bin ... --data ... --kb ... [--rate 20] [--seconds 60]
      Publishes at a fixed rate (the EuRoC frames over and over, restamped) and reports what
      the node processed and dropped, and the most images that waited at once.
"""
import argparse
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import zenoh
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

sys.path.insert(0, str(Path(__file__).resolve().parent))
import euroc_bag  # noqa: E402  (the frames and the Image definition of the bag tests)

IMAGE_TYPE = "sensor_msgs::msg::dds_::Image_"
# sensor_msgs/msg/Image's RIHS01 hash in Jazzy (what rmw_zenoh publishers put in their key);
# the node subscribes with a wildcard on the hash, so any is accepted.
IMAGE_HASH = "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47"

# The Header and Time definitions that the bag tests' Image definition depends on.
HEADER_DEFS = euroc_bag.DEPS
dep = euroc_bag.dependency
XYZ = "float64 x\nfloat64 y\nfloat64 z\n"
HYPOTHESIS_DEFS = (
    dep("vision_msgs/ObjectHypothesisWithPose", "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n")
    + dep("vision_msgs/ObjectHypothesis", "string class_id\nfloat64 score\n")
    + dep("geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose pose\nfloat64[36] covariance\n")
    + dep("geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n")
    + dep("geometry_msgs/Point", XYZ)
    + dep("geometry_msgs/Quaternion", XYZ + "float64 w\n")
)


def detection_array(dim, bbox_fields, bbox_deps):
    """vision_msgs 4.x's DetectionNDArray for dim "2D" or "3D", as in its .msg files."""
    return (
        f"std_msgs/Header header\nvision_msgs/Detection{dim}[] detections\n"
        + dep(
            f"vision_msgs/Detection{dim}",
            f"std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\nvision_msgs/BoundingBox{dim} bbox\nstring id\n",
        )
        + dep(f"vision_msgs/BoundingBox{dim}", bbox_fields)
        + bbox_deps
        + HYPOTHESIS_DEFS
        + HEADER_DEFS
    )


DET2D_DEF = detection_array(
    "2D",
    "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    dep("vision_msgs/Pose2D", "vision_msgs/Point2D position\nfloat64 theta\n")
    + dep("vision_msgs/Point2D", "float64 x\nfloat64 y\n"),
)
DET3D_DEF = detection_array(
    "3D", "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size\n", dep("geometry_msgs/Vector3", XYZ)
)

DECODE_2D = generate_dynamic("vision_msgs/msg/Detection2DArray", DET2D_DEF)["vision_msgs/msg/Detection2DArray"]
DECODE_3D = generate_dynamic("vision_msgs/msg/Detection3DArray", DET3D_DEF)["vision_msgs/msg/Detection3DArray"]
ENCODE_IMAGE = serialize_dynamic("sensor_msgs/msg/Image", euroc_bag.IMAGE_DEF)["sensor_msgs/msg/Image"]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stamp_ns(header):
    return header.stamp.sec * 10**9 + header.stamp.nanosec


class Peer:
    """The Python side: a Zenoh session connected to the node, publishing images and
    collecting the node's detections by left stamp."""

    def __init__(self, endpoint, domain=0):
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
        conf.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        self.session = zenoh.open(conf)
        self.domain = domain
        self.lock = threading.Condition()
        self.d2, self.d3 = {}, {}
        self.problems = []
        self.sequences = {"2d": [], "3d": []}
        self.gids = {"2d": set(), "3d": set()}
        self.subs = [
            self.session.declare_subscriber(f"{domain}/cogstereo/detections_2d/*/*", lambda s: self.on(s, "2d")),
            self.session.declare_subscriber(f"{domain}/cogstereo/detections/*/*", lambda s: self.on(s, "3d")),
        ]
        self.pubs = {}
        self.seq = 0

    def on(self, sample, kind):
        key = str(sample.key_expr)
        chunks = key.split("/")
        want = "vision_msgs::msg::dds_::Detection2DArray_" if kind == "2d" else "vision_msgs::msg::dds_::Detection3DArray_"
        h = chunks[-1]
        if chunks[-2] != want or not (h.startswith("RIHS01_") and len(h) == 71):
            self.problems.append(f"{kind}: unexpected key {key}")
        att = sample.attachment
        if att is None or len(att.to_bytes()) != 33:
            self.problems.append(f"{kind}: attachment is not rmw_zenoh's 33 bytes")
        else:
            b = att.to_bytes()
            seq, _ts = struct.unpack("<qq", b[:16])
            self.sequences[kind].append(seq)
            self.gids[kind].add(b[17:])
        try:
            msg = (DECODE_2D if kind == "2d" else DECODE_3D)(sample.payload.to_bytes())
        except Exception as e:  # a payload the independent decoder cannot read is a failure
            self.problems.append(f"{kind}: cannot decode: {e}")
            return
        with self.lock:
            (self.d2 if kind == "2d" else self.d3)[stamp_ns(msg.header)] = msg
            self.lock.notify_all()

    def publisher(self, topic):
        if topic not in self.pubs:
            key = f"{self.domain}/{topic.lstrip('/')}/{IMAGE_TYPE}/{IMAGE_HASH}"
            # A camera driver that must not lose a frame on the way: the node's slot is what drops.
            self.pubs[topic] = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
        return self.pubs[topic]

    def put(self, topic, payload):
        self.seq += 1
        attachment = struct.pack("<qqB", self.seq, time.time_ns(), 16) + bytes(16)
        self.publisher(topic).put(payload, attachment=attachment)

    def send_pair(self, t, left, right):
        self.put("/cam0/image_raw", ENCODE_IMAGE(euroc_bag.raw(left, t, "cam0")))
        self.put("/cam1/image_raw", ENCODE_IMAGE(euroc_bag.raw(right, t, "cam1")))

    def tokens(self):
        replies = self.session.liveliness().get(f"@ros2_lv/{self.domain}/**")
        return [str(r.ok.key_expr) for r in replies if r.ok is not None]

    def wait_for_node(self, timeout):
        """The node's liveliness tokens, once those of both image subscriptions are seen (its
        subscribers are declared before their tokens, so the routes are up)."""
        end = time.time() + timeout
        while time.time() < end:
            tokens = self.tokens()
            subs = [t for t in tokens if "/MS/" in t]
            if any("%cam0%image_raw" in t for t in subs) and any("%cam1%image_raw" in t for t in subs):
                return tokens
            time.sleep(0.1)
        sys.exit(f"error: the node's subscription tokens did not appear within {timeout} s")

    def wait_for(self, t, timeout):
        end = time.time() + timeout
        with self.lock:
            while not (t in self.d2 and t in self.d3):
                left = end - time.time()
                if left <= 0:
                    return False
                self.lock.wait(left)
        return True

    def close(self):
        for s in self.subs:
            s.undeclare()
        self.session.close()


def check_tokens(tokens):
    """The tokens as rmw_zenoh's design document lays them out."""
    problems = []
    nodes = [t for t in tokens if "/NN/" in t]
    if len(nodes) != 1 or not nodes[0].endswith("/NN/%/%/cogstereo"):
        problems.append(f"node token: {nodes}")
    for topic, typ in (("%cogstereo%detections", "Detection3DArray_"), ("%cogstereo%detections_2d", "Detection2DArray_")):
        pubs = [t for t in tokens if "/MP/" in t and f"/{topic}/vision_msgs::msg::dds_::{typ}/RIHS01_" in t]
        if len(pubs) != 1:
            problems.append(f"no publisher token for {topic}: {tokens}")
    return problems


def start_node(args, port, extra=()):
    mav0 = Path(args.data) / "mav0"
    cmd = [args.bin, "node", "--kb", args.kb, "--json", "--listen", f"tcp/127.0.0.1:{port}",
           "--calib", str(mav0 / "cam0" / "sensor.yaml"), "--calib", str(mav0 / "cam1" / "sensor.yaml"),
           "--report-every", "0", *extra]
    node = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    ready = json.loads(node.stdout.readline())
    if "ready" not in ready:
        sys.exit(f"error: the node's first line is not 'ready': {ready}")
    print(f"node {ready['ready']['zid']} listening on {', '.join(ready['ready']['locators'])}, "
          f"entities {ready['ready']['labels']}")
    return node


def stop_node(node):
    node.send_signal(signal.SIGINT)
    out, _ = node.communicate(timeout=60)
    if node.returncode != 0:
        sys.exit(f"error: the node exited with {node.returncode}")
    return json.loads(out.strip().splitlines()[-1])["summary"]


def check(args):
    pairs = euroc_bag.frames(Path(args.data))
    truth = {int(f["frame"].split(".")[0]): f for f in json.loads((Path(args.data) / "board_truth.json").read_text())["frames"]}
    port = free_port()
    node = start_node(args, port)
    peer = Peer(f"tcp/127.0.0.1:{port}")
    failures = []
    try:
        tokens = peer.wait_for_node(args.timeout)
        print(f"peer: the node's liveliness tokens: {len(tokens)}")
        failures += check_tokens(tokens)
        for t, lp, rp in pairs:
            peer.send_pair(t, lp, rp)
            if not peer.wait_for(t, args.timeout):
                failures.append(f"no detections for the pair at {t} within {args.timeout} s")
        found = on_board = near = 0
        for t, _, _ in pairs:
            m2, m3 = peer.d2.get(t), peer.d3.get(t)
            if m2 is None or m3 is None:
                continue
            boards = [d for d in m2.detections if d.results and d.results[0].hypothesis.class_id == "board"]
            if boards:
                found += 1
            tr = truth.get(t)
            if tr and boards:
                x, y, w, h = tr["bbox"]
                c = boards[0].bbox.center.position
                on_board += x <= c.x <= x + w and y <= c.y <= y + h
            if tr and m3.detections:
                p = m3.detections[0].bbox.center.position
                tx, ty, tz = tr["centre_m"]
                dist = (tx * tx + ty * ty + tz * tz) ** 0.5
                near += ((p.x - tx) ** 2 + (p.y - ty) ** 2 + (p.z - tz) ** 2) ** 0.5 < 0.05 * dist
        n = len(pairs)
        print(f"peer: {len(peer.d2)} Detection2DArray and {len(peer.d3)} Detection3DArray for {n} pairs; "
              f"board found in {found}, its centre on the truth box in {on_board}, 3D within 5% in {near}")
        for kind in ("2d", "3d"):
            s = peer.sequences[kind]
            if s != sorted(s) or len(set(s)) != len(s):
                failures.append(f"{kind}: attachment sequence numbers do not count up: {s[:10]}...")
            if len(peer.gids[kind]) != 1:
                failures.append(f"{kind}: {len(peer.gids[kind])} publisher gids, expected 1")
        if peer.gids["2d"] == peer.gids["3d"]:
            failures.append("the two publishers share one gid")
        if found < n * 9 // 10 or on_board < n * 9 // 10 or near < n * 8 // 10:
            failures.append(f"too few good frames: found {found}, on the box {on_board}, near {near} of {n}")
        failures += peer.problems[:5]

        # Bad input: counted, skipped, and the node goes on.
        t, lp, rp = pairs[-1]
        bad_t = t + 10**9
        peer.put("/cam0/image_raw", b"\x00\x01\x00\x00" + b"\xff" * 40)
        img = euroc_bag.raw(lp, bad_t, "cam0", encoding="yuv422")
        peer.put("/cam0/image_raw", ENCODE_IMAGE(img))
        peer.put("/cam0/image_raw", ENCODE_IMAGE(euroc_bag.raw(lp, bad_t + 1, "cam0")))
        peer.put("/cam1/image_raw", ENCODE_IMAGE(euroc_bag.raw(rp, bad_t + 1, "cam1", crop=8)))
        after = bad_t + 2 * 10**9
        peer.send_pair(after, lp, rp)
        if not peer.wait_for(after, args.timeout):
            failures.append("the node did not answer a good pair after the bad input")
    finally:
        peer.close()
        summary = stop_node(node)
    print("node summary:", json.dumps({k: v for k, v in summary.items() if k != "fleet"}))
    for field in ("malformed_cdr", "unknown_encoding", "size_mismatch"):
        if summary[field] != 1:
            failures.append(f"node summary: {field} = {summary[field]}, expected 1")
    if summary["processed"] < len(pairs) + 1 or summary["dropped"] != 0:
        failures.append(f"node summary: {summary['processed']} processed, {summary['dropped']} dropped in lockstep")
    for f in failures:
        print("FAIL:", f)
    sys.exit(1 if failures else 0)


def load(args):
    pairs = euroc_bag.frames(Path(args.data))
    # Encoded once; each send rewrites the stamp in place (the header's first 8 bytes after the
    # 4-byte encapsulation header), so the peer keeps its rate.
    encoded = [(bytearray(ENCODE_IMAGE(euroc_bag.raw(lp, t, "cam0"))), bytearray(ENCODE_IMAGE(euroc_bag.raw(rp, t, "cam1"))))
               for t, lp, rp in pairs]
    port = free_port()
    node = start_node(args, port)
    peer = Peer(f"tcp/127.0.0.1:{port}")
    rss = []
    try:
        peer.wait_for_node(args.timeout)
        period = 1.0 / args.rate
        total = int(args.rate * args.seconds)
        start = time.perf_counter()
        t_ns = pairs[0][0]
        for i in range(total):
            left, right = encoded[i % len(encoded)]
            t_ns += int(period * 1e9)
            for m in (left, right):
                struct.pack_into("<iI", m, 4, t_ns // 10**9, t_ns % 10**9)
            peer.put("/cam0/image_raw", bytes(left))
            peer.put("/cam1/image_raw", bytes(right))
            if i % args.rate == 0:
                with open(f"/proc/{node.pid}/status") as f:
                    rss += [int(l.split()[1]) for l in f if l.startswith("VmRSS")]
            delay = start + (i + 1) * period - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        sent_s = time.perf_counter() - start
        time.sleep(2.0)
        answered = len(peer.d2)
    finally:
        peer.close()
        summary = stop_node(node)
    print(json.dumps({
        "rate_hz": args.rate, "seconds": args.seconds, "pairs_sent": total, "send_seconds": round(sent_s, 2),
        "node": {k: summary[k] for k in ("left_images", "right_images", "pairs", "processed", "dropped",
                                         "unpaired", "published", "max_waiting", "size_mismatch", "failed")},
        "arrays_received": answered,
        "rss_kib_first_last_max": [rss[0], rss[-1], max(rss)] if rss else None,
    }))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    for name in ("check", "load"):
        c = sub.add_parser(name)
        c.add_argument("--bin", required=True)
        c.add_argument("--data", required=True)
        c.add_argument("--kb", required=True)
        c.add_argument("--timeout", type=float, default=30.0)
        if name == "load":
            c.add_argument("--rate", type=int, default=20)
            c.add_argument("--seconds", type=float, default=60.0)
    args = p.parse_args()
    check(args) if args.command == "check" else load(args)


if __name__ == "__main__":
    main()
