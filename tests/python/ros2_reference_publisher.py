"""A ROS 2 publisher written from rmw_zenoh's documented wire alone, with peers nobody here
wrote: the Python `eclipse-zenoh` package publishes on the exact rmw_zenoh data keys, built from
the type hashes the Python `rosbags` package computes from its own bundled Jazzy definitions,
and `rosbags` serialises every message. It waits for the node's subscriber tokens, publishes a
hull reference (geometry_msgs/PoseStamped in `odom`) and an arm reference
(sensor_msgs/JointState) with rmw_zenoh's 33-byte attachment for a while, then malformed
samples, then nothing; it prints what it did as one JSON line.

    python3 ros2_reference_publisher.py ENDPOINT DOMAIN_ID NAMESPACE PLAN_JSON

PLAN_JSON: {"hull_enu": [x, y, z], "yaw_enu": rad, "joints": [j1, j2, j3], "good_s": s,
"out_of_box_enu": [x, y, z]}.

Exit codes: 0 published, 1 the subscriber tokens did not appear, 2 bad arguments.
"""

import json
import math
import struct
import sys
import time

import zenoh
from rosbags.typesys import Stores, get_typestore

HULL = ("hull_reference", "geometry_msgs/msg/PoseStamped")
ARM = ("arm_reference", "sensor_msgs/msg/JointState")
RATE_HZ = 50.0


def dds_name(ros_name):
    pkg, kind, name = ros_name.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def subscriber_tokens(session, domain, deadline):
    """The node's MS tokens, once both reference topics have one."""
    while time.monotonic() < deadline:
        found = []
        for reply in session.liveliness().get(f"@ros2_lv/{domain}/**"):
            parts = str(reply.ok.key_expr).split("/")
            if len(parts) == 13 and parts[5] == "MS":
                found.append({
                    "topic": parts[9].replace("%", "/"),
                    "type": parts[10],
                    "hash": parts[11],
                    "qos": parts[12],
                })
        if {t["topic"].rsplit("/", 1)[-1] for t in found} >= {HULL[0], ARM[0]}:
            return found
        time.sleep(0.1)
    return None


class Publisher:
    def __init__(self, session, key):
        self.publisher = session.declare_publisher(key)
        self.gid = bytes(range(0xB0, 0xC0))
        self.seq = 0

    def attachment(self):
        self.seq += 1
        return struct.pack("<qqB", self.seq, time.time_ns(), 0x10) + self.gid

    def put(self, payload, with_attachment=True):
        if with_attachment:
            self.publisher.put(payload, attachment=self.attachment())
        else:
            self.publisher.put(payload)


def main():
    endpoint, domain, namespace = sys.argv[1], sys.argv[2], sys.argv[3]
    plan = json.loads(sys.argv[4])
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    Time = t["builtin_interfaces/msg/Time"]
    Header = t["std_msgs/msg/Header"]

    def stamp():
        now = time.time_ns()
        return Time(sec=now // 1_000_000_000, nanosec=now % 1_000_000_000)

    def pose(position, yaw, frame_id="odom"):
        p = t["geometry_msgs/msg/Point"](x=position[0], y=position[1], z=position[2])
        q = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        message = t[HULL[1]](
            header=Header(stamp=stamp(), frame_id=frame_id),
            pose=t["geometry_msgs/msg/Pose"](position=p, orientation=q),
        )
        return bytes(store.serialize_cdr(message, HULL[1]))

    def joints(positions):
        import numpy as np
        message = t[ARM[1]](
            header=Header(stamp=stamp(), frame_id=""),
            name=["arm_joint_1", "arm_joint_2", "arm_joint_3"],
            position=np.array(positions, dtype=np.float64),
            velocity=np.array([], dtype=np.float64),
            effort=np.array([], dtype=np.float64),
        )
        return bytes(store.serialize_cdr(message, ARM[1]))

    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    result = {"hashes": {}, "keys": {}}
    with zenoh.open(config) as session:
        tokens = subscriber_tokens(session, domain, time.monotonic() + 15.0)
        if tokens is None:
            print("no MS tokens for the reference topics within 15 s", file=sys.stderr)
            sys.exit(1)
        result["tokens"] = tokens
        publishers = {}
        for topic, ros_name in (HULL, ARM):
            type_hash = store.hash_rihs01(ros_name)
            key = f"{domain}/{namespace.strip('/')}/{topic}/{dds_name(ros_name)}/{type_hash}"
            result["hashes"][ros_name] = type_hash
            result["keys"][topic] = key
            publishers[topic] = Publisher(session, key)
        hull, arm = publishers[HULL[0]], publishers[ARM[0]]
        time.sleep(0.3)  # the declarations reach the node's session
        good = 0
        end = time.monotonic() + plan["good_s"]
        while time.monotonic() < end:
            hull.put(pose(plan["hull_enu"], plan["yaw_enu"]))
            arm.put(joints(plan["joints"]))
            good += 1
            time.sleep(1.0 / RATE_HZ)
        # Malformed: no attachment, not CDR, another frame, a NaN; then one beyond the box,
        # which the node passes and the controller refuses.
        hull.put(pose([0.0, 0.0, 0.0], 0.0), with_attachment=False)
        hull.put(b"\x00\x01\x00\x00\x01\x02")
        hull.put(pose([1.0, 1.0, 1.0], 0.0, frame_id="map"))
        hull.put(pose([float("nan"), 0.0, 0.0], 0.0))
        time.sleep(0.05)
        hull.put(pose(plan["out_of_box_enu"], plan["yaw_enu"]))
        time.sleep(0.2)
        result["good"] = good
        result["malformed"] = 4
        result["out_of_box"] = 1
    print(json.dumps(result))


if __name__ == "__main__":
    main()
