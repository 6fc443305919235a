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
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader, InvalidSample
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose
    covariance: array[float64, 36]


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist
    covariance: array[float64, 36]


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header
    child_frame_id: str
    pose: PoseWithCovariance
    twist: TwistWithCovariance


@dataclass
class LaserScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: Header
    angle_min: float32
    angle_max: float32
    angle_increment: float32
    time_increment: float32
    scan_time: float32
    range_min: float32
    range_max: float32
    ranges: sequence[float32]
    intensities: sequence[float32]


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


def stamp():
    t = time.time()
    return Time(sec=int(t), nanosec=int((t % 1.0) * 1e9))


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
    ranges = [0.0] * 100 + [2.0] * 981
    say(ready=True)
    end = time.time() + seconds
    next_at = time.time()
    while time.time() < end:
        if time.time() >= next_at:
            next_at += 0.05
            t = stamp()
            odoms.write(
                Odometry(
                    header=Header(stamp=t, frame_id="odom"),
                    child_frame_id="base_link",
                    pose=PoseWithCovariance(
                        pose=Pose(position=Point(0.0, 0.0, 0.0), orientation=Quaternion(0.0, 0.0, 0.0, 1.0)),
                        covariance=[0.0] * 36,
                    ),
                    twist=TwistWithCovariance(
                        twist=Twist(Vector3(0.0, 0.0, 0.0), Vector3(0.0, 0.0, 0.0)), covariance=[0.0] * 36
                    ),
                )
            )
            lasers.write(
                LaserScan(
                    header=Header(stamp=t, frame_id="laser"),
                    angle_min=-2.35,
                    angle_max=2.35,
                    angle_increment=4.7 / 1080.0,
                    time_increment=0.0,
                    scan_time=0.05,
                    range_min=0.01,
                    range_max=10.0,
                    ranges=ranges,
                    intensities=[],
                )
            )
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
