"""An independent rmw_zenoh peer for the bridge's tests, on Eclipse Zenoh's
Python API (nothing of pico's). It is the Zenoh router too (as `rmw_zenohd`
is), listening on tcp/127.0.0.1:7447. Messages are (de)serialized as plain
CDR by Cyclone DDS's Python types (ros2_types.py); the type hashes are
computed here from the message definitions (REP 2016) and checked against
the ones ROS 2 Jazzy publishes.

  zenoh_peer.py listen SECONDS
      Prints a JSON line for each Twist heard on the key of /pico/cmd_vel
      with Jazzy's type hash (with its receipt time and attachment), for
      each LaserScan and Odometry heard on /pico/laser and /pico/odom, for
      each distinct data key under 0/pico, and for each liveliness token
      put or deleted under @ros2_lv/0. Negative controls: subscribers of
      the command topic with the type name ROS 2 does not use, with a wrong
      type hash, and on domain 1; their counts close the output
      (`controls`), at the end or on SIGINT.
  zenoh_peer.py robot SECONDS
      A robot: announces its node, publishers and subscription by
      liveliness tokens, publishes the LaserScan and Odometry of
      ros2_types.robot_messages at 20 Hz (and, as a decoy, a 10-beam scan
      on the laser topic with a wrong type hash), and prints a JSON line
      for each Twist it hears.

  zenoh_peer.py router SECONDS
      Only the router (for scripts/ros2-figures).

Prints a `ready` line (with the type hashes) once everything is declared.
"""

import hashlib
import json
import re
import struct
import sys
import time

import zenoh
from ros2_types import LaserScan, Odometry, Twist, robot_messages

# What ROS 2 Jazzy says of these types (`ros2 topic info -v`).
JAZZY = {
    "twist": "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    "laser": "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828",
    "odom": "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
}

# The message definitions, as their .msg files write them.
MSGS = {
    "builtin_interfaces/msg/Time": "int32 sec; uint32 nanosec",
    "std_msgs/msg/Header": "builtin_interfaces/msg/Time stamp; string frame_id",
    "geometry_msgs/msg/Vector3": "float64 x; float64 y; float64 z",
    "geometry_msgs/msg/Point": "float64 x; float64 y; float64 z",
    "geometry_msgs/msg/Quaternion": "float64 x; float64 y; float64 z; float64 w",
    "geometry_msgs/msg/Twist": "geometry_msgs/msg/Vector3 linear; geometry_msgs/msg/Vector3 angular",
    "geometry_msgs/msg/Pose": "geometry_msgs/msg/Point position; geometry_msgs/msg/Quaternion orientation",
    "geometry_msgs/msg/PoseWithCovariance": "geometry_msgs/msg/Pose pose; float64[36] covariance",
    "geometry_msgs/msg/TwistWithCovariance": "geometry_msgs/msg/Twist twist; float64[36] covariance",
    "nav_msgs/msg/Odometry": "std_msgs/msg/Header header; string child_frame_id; "
    "geometry_msgs/msg/PoseWithCovariance pose; geometry_msgs/msg/TwistWithCovariance twist",
    "sensor_msgs/msg/LaserScan": "std_msgs/msg/Header header; float32 angle_min; float32 angle_max; "
    "float32 angle_increment; float32 time_increment; float32 scan_time; float32 range_min; "
    "float32 range_max; float32[] ranges; float32[] intensities",
}
# type_description_interfaces/msg/FieldType ids.
BASE = {"int32": 6, "uint32": 7, "float32": 10, "float64": 11, "string": 17}


def fields(name):
    out = []
    for decl in MSGS[name].split(";"):
        typ, field = decl.split()
        m = re.fullmatch(r"([\w/]+)(\[(\d*)\])?", typ)
        base, bracket, size = m.group(1), m.group(2), m.group(3)
        nested = "" if base in BASE else base
        tid = BASE.get(base, 1)
        capacity = 0
        if bracket is not None:
            tid, capacity = (tid + 48, int(size)) if size else (tid + 144, 0)
        out.append((field, tid, capacity, nested))
    return out


def type_hash(name):
    refs, todo = set(), [name]
    while todo:
        for _, _, _, nested in fields(todo.pop()):
            if nested and nested not in refs:
                refs.add(nested)
                todo.append(nested)

    def desc(n):
        return {
            "type_name": n,
            "fields": [
                {
                    "name": f,
                    "type": {"type_id": t, "capacity": c, "string_capacity": 0, "nested_type_name": nt},
                }
                for f, t, c, nt in fields(n)
            ],
        }

    text = json.dumps({"type_description": desc(name), "referenced_type_descriptions": [desc(r) for r in sorted(refs)]})
    return "RIHS01_" + hashlib.sha256(text.encode()).hexdigest()


HASH = {
    "twist": type_hash("geometry_msgs/msg/Twist"),
    "laser": type_hash("sensor_msgs/msg/LaserScan"),
    "odom": type_hash("nav_msgs/msg/Odometry"),
}
assert HASH == JAZZY, HASH
WRONG_HASH = "RIHS01_" + "0" * 64
DDS = {
    "twist": "geometry_msgs::msg::dds_::Twist_",
    "laser": "sensor_msgs::msg::dds_::LaserScan_",
    "odom": "nav_msgs::msg::dds_::Odometry_",
}


def key(domain, topic, what, hash_=None):
    return f"{domain}/{topic}/{DDS[what]}/{hash_ or HASH[what]}"


def say(**fields_):
    print(json.dumps(fields_), flush=True)


def router():
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:7447"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def attachment(sample):
    """rmw_zenoh's attachment: (sequence number, source time in ns, GID)."""
    a = sample.attachment
    if a is None:
        return None
    b = a.to_bytes()
    if len(b) != 33 or b[16] != 16:
        return {"len": len(b)}
    seq, ts = struct.unpack_from("<qq", b)
    return {"len": 33, "seq": seq, "ts": ts}


def twist_line(sample):
    m = Twist.deserialize(sample.payload.to_bytes())
    return dict(topic="cmd_vel", t=time.time(), vx=m.linear.x, vy=m.linear.y, wz=m.angular.z, att=attachment(sample))


def listen(s, seconds):
    subs = {
        "cmd_vel": s.declare_subscriber(key(0, "pico/cmd_vel", "twist")),
        "laser": s.declare_subscriber(key(0, "pico/laser", "laser")),
        "odom": s.declare_subscriber(key(0, "pico/odom", "odom")),
        "keys": s.declare_subscriber("0/pico/**"),
        "tokens": s.liveliness().declare_subscriber("@ros2_lv/0/**", history=True),
    }
    controls = {
        "wrong_type": s.declare_subscriber("0/pico/cmd_vel/geometry_msgs::msg::Twist/*"),
        "wrong_hash": s.declare_subscriber(key(0, "pico/cmd_vel", "twist", WRONG_HASH)),
        "other_domain": s.declare_subscriber("1/pico/cmd_vel/**"),
    }
    counts = {k: 0 for k in controls}
    keys = set()
    say(ready=True, hashes=HASH)
    end = time.time() + seconds
    try:
        while time.time() < end:
            for name, sub in subs.items():
                while (sample := sub.try_recv()) is not None:
                    k = str(sample.key_expr)
                    if name == "cmd_vel":
                        say(**twist_line(sample))
                    elif name == "laser":
                        m = LaserScan.deserialize(sample.payload.to_bytes())
                        say(topic=name, beams=len(m.ranges), sec=m.header.stamp.sec, att=attachment(sample))
                    elif name == "odom":
                        m = Odometry.deserialize(sample.payload.to_bytes())
                        say(topic=name, x=m.pose.pose.position.x, qw=m.pose.pose.orientation.w)
                    elif name == "keys":
                        if k not in keys:
                            keys.add(k)
                            say(topic="key", key=k)
                    else:
                        say(topic="token", key=k, put=sample.kind == zenoh.SampleKind.PUT)
            for name, sub in controls.items():
                while sub.try_recv() is not None:
                    counts[name] += 1
            time.sleep(0.005)
    except KeyboardInterrupt:  # SIGINT: the test has heard enough
        pass
    say(topic="controls", **counts)


def robot(s, seconds):
    zid = str(s.zid())
    node = f"@ros2_lv/0/{zid}/0"
    tokens = [
        s.liveliness().declare_token(f"{node}/0/NN/%/%/robot"),
        s.liveliness().declare_token(f"{node}/1/MP/%/%/robot/%pico%laser/{DDS['laser']}/{HASH['laser']}/2::,5:,:,:,,"),
        s.liveliness().declare_token(f"{node}/2/MP/%/%/robot/%pico%odom/{DDS['odom']}/{HASH['odom']}/2::,5:,:,:,,"),
        s.liveliness().declare_token(f"{node}/3/MS/%/%/robot/%pico%cmd_vel/{DDS['twist']}/{HASH['twist']}/::,10:,:,:,,"),
    ]
    lasers = s.declare_publisher(key(0, "pico/laser", "laser"))
    odoms = s.declare_publisher(key(0, "pico/odom", "odom"))
    decoy = s.declare_publisher(key(0, "pico/laser", "laser", WRONG_HASH))
    twists = s.declare_subscriber(key(0, "pico/cmd_vel", "twist"))
    say(ready=True, hashes=HASH)
    end = time.time() + seconds
    next_at, seq = time.time(), 0
    while time.time() < end:
        if time.time() >= next_at:
            next_at += 0.05
            seq += 1
            att = struct.pack("<qqB", seq, time.time_ns(), 16) + bytes(16)
            laser, odom = robot_messages()
            odoms.put(odom.serialize(), attachment=att)
            lasers.put(laser.serialize(), attachment=att)
            laser.ranges = [1.0] * 10
            decoy.put(laser.serialize(), attachment=att)
        while (sample := twists.try_recv()) is not None:
            say(**twist_line(sample))
        time.sleep(0.005)
    del tokens


def router_only(s, seconds):
    say(ready=True, hashes=HASH)
    time.sleep(seconds)


def main():
    mode, seconds = sys.argv[1], float(sys.argv[2])
    s = router()
    try:
        {"listen": listen, "robot": robot, "router": router_only}[mode](s, seconds)
    finally:
        s.close()


if __name__ == "__main__":
    main()
