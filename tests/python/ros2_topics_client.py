"""A ROS 2 subscriber written from rmw_zenoh's documented wire alone, with peers nobody here
wrote: the Python `eclipse-zenoh` package subscribes on the exact rmw_zenoh data keys, built
from the type hashes the Python `rosbags` package computes from its own bundled Jazzy message
definitions, and `rosbags` deserialises every payload. It checks each sample's attachment
(sequence number, source timestamp, 0x10, 16-byte GID) and the liveliness tokens' format, then
prints what it saw as one JSON line.

    python3 ros2_topics_client.py ENDPOINT DOMAIN_ID NAMESPACE SAMPLES [TIMEOUT_S]

Exit codes: 0 all topics received and checked, 1 something missing within the timeout,
2 a check failed (the message says which).
"""

import json
import struct
import sys
import time

import zenoh
from rosbags.typesys import Stores, get_typestore

TOPICS = {
    "joint_states": "sensor_msgs/msg/JointState",
    "odom": "nav_msgs/msg/Odometry",
    "wrench": "geometry_msgs/msg/WrenchStamped",
    "status": "diagnostic_msgs/msg/DiagnosticArray",
}


def fail(message):
    print(message, file=sys.stderr)
    sys.exit(2)


def dds_name(ros_name):
    pkg, kind, name = ros_name.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def check_attachment(topic, sample, seen):
    if sample.attachment is None:
        fail(f"{topic}: a sample without an attachment")
    raw = sample.attachment.to_bytes()
    if len(raw) != 33 or raw[16] != 0x10:
        fail(f"{topic}: attachment {raw.hex()} is not i64 seq, i64 stamp, 0x10, 16-byte gid")
    seq, stamp_ns = struct.unpack_from("<qq", raw, 0)
    gid = raw[17:].hex()
    if seen and seq <= seen[-1]["seq"]:
        fail(f"{topic}: sequence number {seq} after {seen[-1]['seq']}")
    if abs(stamp_ns - time.time_ns()) > 60e9:
        fail(f"{topic}: source timestamp {stamp_ns} ns is not the time now")
    if seen and gid != seen[-1]["gid"]:
        fail(f"{topic}: the GID changed from {seen[-1]['gid']} to {gid}")
    return {"seq": seq, "stamp_ns": stamp_ns, "gid": gid}


def decoded(typestore, ros_name, payload):
    if payload[:4] != b"\x00\x01\x00\x00":
        fail(f"{ros_name}: encapsulation {payload[:4].hex()}, expected 00010000")
    msg = typestore.deserialize_cdr(payload, ros_name)
    stamp = {"sec": msg.header.stamp.sec, "nanosec": msg.header.stamp.nanosec}
    out = {"frame_id": msg.header.frame_id, "stamp": stamp}
    if ros_name.endswith("JointState"):
        out.update(
            name=list(msg.name),
            position=[float(v) for v in msg.position],
            velocity=[float(v) for v in msg.velocity],
            effort=[float(v) for v in msg.effort],
        )
    elif ros_name.endswith("Odometry"):
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        t = msg.twist.twist
        out.update(
            child_frame_id=msg.child_frame_id,
            position=[p.x, p.y, p.z],
            orientation=[o.x, o.y, o.z, o.w],
            linear=[t.linear.x, t.linear.y, t.linear.z],
            angular=[t.angular.x, t.angular.y, t.angular.z],
        )
    elif ros_name.endswith("WrenchStamped"):
        f, tq = msg.wrench.force, msg.wrench.torque
        out.update(force=[f.x, f.y, f.z], torque=[tq.x, tq.y, tq.z])
    else:
        s = msg.status[0]
        out.update(
            level=int(s.level),
            name=s.name,
            message=s.message,
            hardware_id=s.hardware_id,
            values={kv.key: kv.value for kv in s.values},
        )
    return out


def check_qos(token, qos):
    parts = qos.split(":")
    sizes = [1, 1, 2, 2, 2, 3]
    if len(parts) != 6 or [len(p.split(",")) for p in parts] != sizes:
        fail(f"token {token}: QoS {qos!r} is not rel:dur:hist,depth:dl,dl:ls,ls:lv,lease,lease")
    for field in ",".join(parts).split(","):
        if field and not field.isdigit():
            fail(f"token {token}: QoS {qos!r} has a non-number {field!r}")


def tokens(session, domain, typestore):
    found = []
    for reply in session.liveliness().get(f"@ros2_lv/{domain}/**"):
        key = str(reply.ok.key_expr)
        parts = key.split("/")
        if any(not p for p in parts) or parts[0] != "@ros2_lv" or parts[1] != domain:
            fail(f"token {key}: not @ros2_lv/{domain}/... with non-empty parts")
        entity = parts[5]
        token = {
            "key": key,
            "zid": parts[2],
            "node_id": parts[3],
            "entity_id": parts[4],
            "entity": entity,
            "enclave": parts[6].replace("%", "/"),
            "namespace": parts[7].replace("%", "/"),
            "node": parts[8],
        }
        if entity == "NN":
            if len(parts) != 9:
                fail(f"node token {key}: {len(parts)} parts, expected 9")
        elif entity == "MP":
            if len(parts) != 13:
                fail(f"publisher token {key}: {len(parts)} parts, expected 13")
            topic, type_name, type_hash = parts[9].replace("%", "/"), parts[10], parts[11]
            ros_name = TOPICS.get(topic.rsplit("/", 1)[-1])
            if ros_name is None or type_name != dds_name(ros_name):
                fail(f"publisher token {key}: type {type_name} on {topic}")
            if type_hash != typestore.hash_rihs01(ros_name):
                fail(f"publisher token {key}: hash {type_hash} is not rosbags' hash")
            check_qos(key, parts[12])
            token.update(topic=topic, type=type_name, hash=type_hash, qos=parts[12])
        else:
            fail(f"token {key}: entity {entity}, expected NN or MP")
        found.append(token)
    return found


def main():
    endpoint, domain, namespace = sys.argv[1], sys.argv[2], sys.argv[3]
    wanted = int(sys.argv[4])
    timeout_s = float(sys.argv[5]) if len(sys.argv) > 5 else 30.0
    typestore = get_typestore(Stores.ROS2_JAZZY)
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    result = {"hashes": {}, "topics": {}}
    with zenoh.open(config) as session:
        subscribers = {}
        for topic, ros_name in TOPICS.items():
            type_hash = typestore.hash_rihs01(ros_name)
            result["hashes"][ros_name] = type_hash
            key = f"{domain}/{namespace.strip('/')}/{topic}/{dds_name(ros_name)}/{type_hash}"
            subscribers[topic] = (key, session.declare_subscriber(key))
            result["topics"][topic] = {"key": key, "samples": []}
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            pending = 0
            for topic, (key, subscriber) in subscribers.items():
                seen = result["topics"][topic]["samples"]
                while len(seen) < wanted:
                    sample = subscriber.try_recv()
                    if sample is None:
                        break
                    if str(sample.key_expr) != key:
                        fail(f"{topic}: sample on {sample.key_expr}, subscribed to {key}")
                    entry = check_attachment(topic, sample, seen)
                    entry["message"] = decoded(typestore, TOPICS[topic], sample.payload.to_bytes())
                    seen.append(entry)
                pending += wanted - len(seen)
            if pending == 0:
                break
            time.sleep(0.005)
        result["tokens"] = tokens(session, domain, typestore)
    print(json.dumps(result))
    missing = [t for t, v in result["topics"].items() if len(v["samples"]) < wanted]
    if missing:
        print(f"nothing, or too little, on {missing} within {timeout_s} s", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
