"""A Zenoh client written against the documented wire layout only (docs/deploy.md, "Wire
format"), not against the project's code: it subscribes to auvms/<name>/state, decodes the
first state it gets with `struct`, and prints it as one JSON line.

    python3 zenoh_state_client.py ENDPOINT NAME [TIMEOUT_S]

Exit codes: 0 decoded, 1 nothing arrived within the timeout, 2 bad bytes.
"""

import json
import struct
import sys
import time

import zenoh

HEADER = struct.Struct("<IIQQQ")  # protocol_version, message_size, run_id, seq, publish_time_ns
SIM_TIME = struct.Struct("<Q")  # sim_time_ns
Q = struct.Struct("<9d")  # q (measured), m and rad
FLAGS = struct.Struct("<II")  # flags, fresh_mask
FLAGS_OFFSET = 416
Q_TRUE_OFFSET = 424  # q_true, m and rad, then qd_true
STATE_SIZE = 624


def main():
    endpoint, name = sys.argv[1], sys.argv[2]
    timeout_s = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(config) as session:
        subscriber = session.declare_subscriber(f"auvms/{name}/state")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            sample = subscriber.try_recv()
            if sample is None:
                time.sleep(0.005)
                continue
            payload = sample.payload.to_bytes()
            if len(payload) != STATE_SIZE:
                print(f"state of {len(payload)} bytes, expected {STATE_SIZE}", file=sys.stderr)
                sys.exit(2)
            version, size, run_id, seq, publish_time_ns = HEADER.unpack_from(payload, 0)
            (sim_time_ns,) = SIM_TIME.unpack_from(payload, HEADER.size)
            q = Q.unpack_from(payload, HEADER.size + SIM_TIME.size)
            flags, fresh_mask = FLAGS.unpack_from(payload, FLAGS_OFFSET)
            q_true = Q.unpack_from(payload, Q_TRUE_OFFSET)
            print(
                json.dumps(
                    {
                        "key": str(sample.key_expr),
                        "protocol_version": version,
                        "message_size": size,
                        "run_id": run_id,
                        "seq": seq,
                        "publish_time_ns": publish_time_ns,
                        "sim_time_ns": sim_time_ns,
                        "q": list(q),
                        # The bits of each decoded double, so that the check is exact
                        # whatever the JSON reader's float parsing.
                        "q_bits": [struct.unpack("<Q", struct.pack("<d", v))[0] for v in q],
                        "flags": flags,
                        "fresh_mask": fresh_mask,
                        "q_true_bits": [
                            struct.unpack("<Q", struct.pack("<d", v))[0] for v in q_true
                        ],
                    }
                )
            )
            return
    print(f"no state on auvms/{name}/state within {timeout_s} s", file=sys.stderr)
    sys.exit(1)


if __name__ == "__main__":
    main()
