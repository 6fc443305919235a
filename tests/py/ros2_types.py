"""The ROS 2 messages the bridge speaks, as Eclipse Cyclone DDS's Python
binding declares them (by their DDS names, as rmw_cyclonedds does); its
`serialize()` / `deserialize()` are plain CDR with the encapsulation header,
which rmw_zenoh carries too. Shared by the DDS and the Zenoh peers."""

import time
from dataclasses import dataclass

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint32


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


def stamp():
    t = time.time()
    return Time(sec=int(t), nanosec=int((t % 1.0) * 1e9))


def robot_messages():
    """What the peers' robot publishes each 50 ms: a 1081-beam LaserScan over
    +-2.35 rad (the first 100 beams see nothing, the rest a wall 2 m away)
    and a still Odometry, stamped now."""
    t = stamp()
    laser = LaserScan(
        header=Header(stamp=t, frame_id="laser"),
        angle_min=-2.35,
        angle_max=2.35,
        angle_increment=4.7 / 1080.0,
        time_increment=0.0,
        scan_time=0.05,
        range_min=0.01,
        range_max=10.0,
        ranges=[0.0] * 100 + [2.0] * 981,
        intensities=[],
    )
    zero = Vector3(0.0, 0.0, 0.0)
    odom = Odometry(
        header=Header(stamp=t, frame_id="odom"),
        child_frame_id="base_link",
        pose=PoseWithCovariance(
            pose=Pose(position=Point(0.0, 0.0, 0.0), orientation=Quaternion(0.0, 0.0, 0.0, 1.0)),
            covariance=[0.0] * 36,
        ),
        twist=TwistWithCovariance(twist=Twist(zero, zero), covariance=[0.0] * 36),
    )
    return laser, odom
