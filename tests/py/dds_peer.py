"""An independent ROS 2 peer for the bridge's tests, on Eclipse Cyclone DDS
(the `cyclonedds` Python binding; nothing of pico's), with the ROS 2
message types declared by their DDS names as rmw_cyclonedds declares them.

  dds_peer.py listen SECONDS
      Prints a JSON line for each sample heard on rt/pico/cmd_vel (the
      default QoS: reliable, keep last 10; with its receipt time),
      rt/pico/laser and rt/pico/odom (best effort, which matches either
      kind of writer), and each node announced on ros_discovery_info (what
      `ros2 node list` reads) with its readers and writers. Negative
      controls, in a second participant: a reader of the command topic
      without the `rt/` prefix and one with the type name ROS 2 does not
      use; their counts close the output (`controls`), at the end or on
      SIGINT.
  dds_peer.py robot SECONDS
      A robot with ROS 2's sensor-data QoS (best effort, keep last 5): it
      publishes a 1081-beam LaserScan over +-2.35 rad (the first 100 beams
      see nothing, the rest a wall 2 m away) and a still Odometry at 20 Hz,
      and prints a JSON line for each Twist it hears on rt/pico/cmd_vel.

Prints `ready` once its readers and writers exist.
"""

import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, sequence, uint8
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader, InvalidSample
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from ros2_types import LaserScan, Odometry, Twist, Vector3, robot_messages


# Jazzy's ros_discovery_info (a Gid is 16 bytes since Iron).
@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: array[uint8, 16]


@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: str
    node_name: str
    reader_gid_seq: sequence[Gid]
    writer_gid_seq: sequence[Gid]


@dataclass
class ParticipantEntitiesInfo(
    IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
):
    gid: Gid
    node_entities_info_seq: sequence[NodeEntitiesInfo]


DEFAULT = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(10),
)
SENSOR = Qos(
    Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5)
)
DISCOVERY = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1),
)


def say(**fields):
    print(json.dumps(fields), flush=True)


@dataclass
class WrongTwist(IdlStruct, typename="geometry_msgs::msg::Twist"):
    linear: Vector3
    angular: Vector3


def listen(dp, seconds):
    other = DomainParticipant(0)
    controls = {
        "no_prefix": DataReader(other, Topic(other, "pico/cmd_vel", Twist, qos=DEFAULT), qos=DEFAULT),
        "wrong_type": DataReader(
            other, Topic(other, "rt/pico/cmd_vel", WrongTwist, qos=DEFAULT), qos=DEFAULT
        ),
    }
    counts = {k: 0 for k in controls}
    readers = {
        "cmd_vel": DataReader(dp, Topic(dp, "rt/pico/cmd_vel", Twist, qos=DEFAULT), qos=DEFAULT),
        "laser": DataReader(dp, Topic(dp, "rt/pico/laser", LaserScan, qos=SENSOR), qos=SENSOR),
        "odom": DataReader(dp, Topic(dp, "rt/pico/odom", Odometry, qos=SENSOR), qos=SENSOR),
        "nodes": DataReader(
            dp,
            Topic(dp, "ros_discovery_info", ParticipantEntitiesInfo, qos=DISCOVERY),
            qos=DISCOVERY,
        ),
    }
    say(ready=True)
    end = time.time() + seconds
    try:
        listen_until(end, readers, controls, counts)
    except KeyboardInterrupt:  # SIGINT: the test has heard enough
        pass
    say(topic="controls", **counts)


def listen_until(end, readers, controls, counts):
    while time.time() < end:
        for name, r in readers.items():
            for s in r.take(64):
                if isinstance(s, InvalidSample):  # a writer gone
                    continue
                if name == "cmd_vel":
                    say(topic=name, t=time.time(), vx=s.linear.x, vy=s.linear.y, wz=s.angular.z)
                elif name == "laser":
                    say(
                        topic=name,
                        beams=len(s.ranges),
                        angle_min=s.angle_min,
                        frame=s.header.frame_id,
                        sec=s.header.stamp.sec,
                    )
                elif name == "odom":
                    q = s.pose.pose.orientation
                    say(topic=name, x=s.pose.pose.position.x, y=s.pose.pose.position.y, qz=q.z, qw=q.w)
                else:
                    for n in s.node_entities_info_seq:
                        say(
                            topic=name,
                            node=n.node_namespace.rstrip("/") + "/" + n.node_name,
                            readers=len(n.reader_gid_seq),
                            writers=len(n.writer_gid_seq),
                        )
        for name, r in controls.items():
            counts[name] += len(r.take(64))
        time.sleep(0.01)


def robot(dp, seconds):
    lasers = DataWriter(dp, Topic(dp, "rt/pico/laser", LaserScan, qos=SENSOR), qos=SENSOR)
    odoms = DataWriter(dp, Topic(dp, "rt/pico/odom", Odometry, qos=SENSOR), qos=SENSOR)
    twists = DataReader(dp, Topic(dp, "rt/pico/cmd_vel", Twist, qos=DEFAULT), qos=DEFAULT)
    say(ready=True)
    end = time.time() + seconds
    next_at = time.time()
    while time.time() < end:
        if time.time() >= next_at:
            next_at += 0.05
            laser, odom = robot_messages()
            odoms.write(odom)
            lasers.write(laser)
        for s in twists.take(64):
            if isinstance(s, InvalidSample):
                continue
            say(topic="cmd_vel", vx=s.linear.x, vy=s.linear.y, wz=s.angular.z)
        time.sleep(0.005)


def main():
    mode, seconds = sys.argv[1], float(sys.argv[2])
    dp = DomainParticipant(0)
    {"listen": listen, "robot": robot}[mode](dp, seconds)


if __name__ == "__main__":
    main()
