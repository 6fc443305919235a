//! The ROS 2 shapes of the messages a pico node speaks, as plain CDR sees
//! them. ROS 2 kept every field of these messages but one: its
//! `std_msgs/Header` has no `seq`, and its stamp is `builtin_interfaces/Time`
//! (`int32 sec`, `uint32 nanosec`). The messages without a header
//! (`geometry_msgs/Twist`, `std_msgs/String`) and everything below the
//! header are the same types on both, so they are shared with ROS 1; the
//! conversions here only add or drop the `seq`.

use crate::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs};
use roslibrust::codegen::integral_types::Time as Ros1Time;
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

/// ROS 2's `std_msgs/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When.
    pub stamp: Time,
    /// The frame.
    pub frame_id: String,
}

/// ROS 2's `sensor_msgs/LaserScan`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)] // the fields are the message definition's
pub struct LaserScan {
    pub header: Header,
    pub angle_min: f32,
    pub angle_max: f32,
    pub angle_increment: f32,
    pub time_increment: f32,
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
    pub ranges: Vec<f32>,
    pub intensities: Vec<f32>,
}

/// ROS 2's `nav_msgs/Odometry`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)] // the fields are the message definition's
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: geometry_msgs::PoseWithCovariance,
    pub twist: geometry_msgs::TwistWithCovariance,
}

/// ROS 2's `std_msgs/String` (the same as ROS 1's).
pub type Speech = std_msgs::String;
/// ROS 2's `geometry_msgs/Twist` (the same as ROS 1's).
pub type Twist = geometry_msgs::Twist;

impl From<&std_msgs::Header> for Header {
    fn from(h: &std_msgs::Header) -> Self {
        Self {
            // A ROS 1 stamp's nanoseconds are within a second by definition.
            stamp: Time {
                sec: h.stamp.secs,
                nanosec: u32::try_from(h.stamp.nsecs).unwrap_or(0),
            },
            frame_id: h.frame_id.clone(),
        }
    }
}

impl Header {
    /// The ROS 1 header of the same stamp and frame, numbered `seq`. A
    /// stamp whose nanoseconds are a second or more (no valid stamp) becomes
    /// the zero stamp of a sender that left it unset: the bridge times such
    /// a message by its arrival.
    pub fn to_ros1(&self, seq: u32) -> std_msgs::Header {
        let stamp = match i32::try_from(self.stamp.nanosec) {
            Ok(nsecs) if nsecs < 1_000_000_000 => Ros1Time {
                secs: self.stamp.sec,
                nsecs,
            },
            _ => Ros1Time::default(),
        };
        std_msgs::Header {
            seq,
            stamp,
            frame_id: self.frame_id.clone(),
        }
    }
}

impl From<&sensor_msgs::LaserScan> for LaserScan {
    fn from(m: &sensor_msgs::LaserScan) -> Self {
        Self {
            header: (&m.header).into(),
            angle_min: m.angle_min,
            angle_max: m.angle_max,
            angle_increment: m.angle_increment,
            time_increment: m.time_increment,
            scan_time: m.scan_time,
            range_min: m.range_min,
            range_max: m.range_max,
            ranges: m.ranges.clone(),
            intensities: m.intensities.clone(),
        }
    }
}

impl LaserScan {
    /// The ROS 1 message, numbered `seq`.
    pub fn into_ros1(self, seq: u32) -> sensor_msgs::LaserScan {
        sensor_msgs::LaserScan {
            header: self.header.to_ros1(seq),
            angle_min: self.angle_min,
            angle_max: self.angle_max,
            angle_increment: self.angle_increment,
            time_increment: self.time_increment,
            scan_time: self.scan_time,
            range_min: self.range_min,
            range_max: self.range_max,
            ranges: self.ranges,
            intensities: self.intensities,
        }
    }
}

impl From<&nav_msgs::Odometry> for Odometry {
    fn from(m: &nav_msgs::Odometry) -> Self {
        Self {
            header: (&m.header).into(),
            child_frame_id: m.child_frame_id.clone(),
            pose: m.pose.clone(),
            twist: m.twist.clone(),
        }
    }
}

impl Odometry {
    /// The ROS 1 message, numbered `seq`.
    pub fn into_ros1(self, seq: u32) -> nav_msgs::Odometry {
        nav_msgs::Odometry {
            header: self.header.to_ros1(seq),
            child_frame_id: self.child_frame_id,
            pose: self.pose,
            twist: self.twist,
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn a_scan_and_odometry_keep_every_field_but_the_seq_there_and_back() {
        let mut l = sensor_msgs::LaserScan {
            angle_min: -2.0,
            angle_max: 2.0,
            angle_increment: 0.004,
            range_max: 10.0,
            ranges: vec![1.0, 2.5, f32::INFINITY],
            ..Default::default()
        };
        l.header.seq = 7;
        l.header.stamp = Ros1Time {
            secs: 1_700_000_000,
            nsecs: 999_999_999,
        };
        l.header.frame_id = "laser".into();
        let back = LaserScan::from(&l).into_ros1(7);
        assert_eq!(back, l);
        let mut o = nav_msgs::Odometry::default();
        o.header.stamp.secs = 3;
        o.pose.pose.position.x = 1.5;
        o.pose.covariance[35] = 0.25;
        o.child_frame_id = "base_link".into();
        assert_eq!(Odometry::from(&o).into_ros1(0), o);
    }

    #[test]
    fn a_stamp_with_a_second_or_more_of_nanoseconds_is_an_unset_stamp() {
        for nanosec in [1_000_000_000, u32::MAX] {
            let h = Header {
                stamp: Time { sec: 5, nanosec },
                frame_id: String::new(),
            };
            assert_eq!(crate::convert::stamp_ns(&h.to_ros1(0).stamp), None);
        }
        let h = Header {
            stamp: Time {
                sec: 5,
                nanosec: 999_999_999,
            },
            frame_id: String::new(),
        };
        assert_eq!(
            crate::convert::stamp_ns(&h.to_ros1(0).stamp),
            Some(5_999_999_999)
        );
    }
}
