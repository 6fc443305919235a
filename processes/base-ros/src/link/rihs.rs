//! ROS 2 type hashes (REP 2016, `RIHS01_…`) of the messages a pico node
//! speaks, computed from their field descriptions as
//! `rosidl_generator_type_description` computes them: the SHA-256 of the
//! type description (the type, then every type it refers to, sorted by
//! name; no default values) written as Python's `json.dumps` writes it with
//! `", "` and `": "` between items. rmw_zenoh puts the hash in every key
//! expression and liveliness token, and two endpoints match only when it
//! agrees. Humble's rmw_zenoh predates type hashes and writes
//! `TypeHashNotSupported` instead ([`Distro::Humble`]).

use super::Kind;
use crate::profile::Distro;
use serde::Serialize;
use sha2::{Digest, Sha256};

/// `type_description_interfaces/msg/FieldType` ids of the field types these
/// messages use; a sequence is the base id + 144, an array + 48.
mod id {
    pub const NESTED: u8 = 1;
    pub const INT32: u8 = 6;
    pub const UINT32: u8 = 7;
    pub const FLOAT: u8 = 10;
    pub const DOUBLE: u8 = 11;
    pub const STRING: u8 = 17;
    pub const ARRAY: u8 = 48;
    pub const SEQUENCE: u8 = 144;
}

/// One field: name, type id, array capacity, nested type.
type Field = (&'static str, u8, u64, &'static str);

/// The definitions: every type these messages refer to, with its fields.
const TYPES: &[(&str, &[Field])] = &[
    (
        "builtin_interfaces/msg/Time",
        &[("sec", id::INT32, 0, ""), ("nanosec", id::UINT32, 0, "")],
    ),
    (
        "std_msgs/msg/Header",
        &[
            ("stamp", id::NESTED, 0, "builtin_interfaces/msg/Time"),
            ("frame_id", id::STRING, 0, ""),
        ],
    ),
    ("std_msgs/msg/String", &[("data", id::STRING, 0, "")]),
    (
        "geometry_msgs/msg/Vector3",
        &[
            ("x", id::DOUBLE, 0, ""),
            ("y", id::DOUBLE, 0, ""),
            ("z", id::DOUBLE, 0, ""),
        ],
    ),
    (
        "geometry_msgs/msg/Point",
        &[
            ("x", id::DOUBLE, 0, ""),
            ("y", id::DOUBLE, 0, ""),
            ("z", id::DOUBLE, 0, ""),
        ],
    ),
    (
        "geometry_msgs/msg/Quaternion",
        &[
            ("x", id::DOUBLE, 0, ""),
            ("y", id::DOUBLE, 0, ""),
            ("z", id::DOUBLE, 0, ""),
            ("w", id::DOUBLE, 0, ""),
        ],
    ),
    (
        "geometry_msgs/msg/Twist",
        &[
            ("linear", id::NESTED, 0, "geometry_msgs/msg/Vector3"),
            ("angular", id::NESTED, 0, "geometry_msgs/msg/Vector3"),
        ],
    ),
    (
        "geometry_msgs/msg/Pose",
        &[
            ("position", id::NESTED, 0, "geometry_msgs/msg/Point"),
            ("orientation", id::NESTED, 0, "geometry_msgs/msg/Quaternion"),
        ],
    ),
    (
        "geometry_msgs/msg/PoseWithCovariance",
        &[
            ("pose", id::NESTED, 0, "geometry_msgs/msg/Pose"),
            ("covariance", id::DOUBLE + id::ARRAY, 36, ""),
        ],
    ),
    (
        "geometry_msgs/msg/TwistWithCovariance",
        &[
            ("twist", id::NESTED, 0, "geometry_msgs/msg/Twist"),
            ("covariance", id::DOUBLE + id::ARRAY, 36, ""),
        ],
    ),
    (
        "nav_msgs/msg/Odometry",
        &[
            ("header", id::NESTED, 0, "std_msgs/msg/Header"),
            ("child_frame_id", id::STRING, 0, ""),
            (
                "pose",
                id::NESTED,
                0,
                "geometry_msgs/msg/PoseWithCovariance",
            ),
            (
                "twist",
                id::NESTED,
                0,
                "geometry_msgs/msg/TwistWithCovariance",
            ),
        ],
    ),
    (
        "sensor_msgs/msg/LaserScan",
        &[
            ("header", id::NESTED, 0, "std_msgs/msg/Header"),
            ("angle_min", id::FLOAT, 0, ""),
            ("angle_max", id::FLOAT, 0, ""),
            ("angle_increment", id::FLOAT, 0, ""),
            ("time_increment", id::FLOAT, 0, ""),
            ("scan_time", id::FLOAT, 0, ""),
            ("range_min", id::FLOAT, 0, ""),
            ("range_max", id::FLOAT, 0, ""),
            ("ranges", id::FLOAT + id::SEQUENCE, 0, ""),
            ("intensities", id::FLOAT + id::SEQUENCE, 0, ""),
        ],
    ),
];

/// The ROS 2 type of a kind of message (`geometry_msgs/msg/Twist`).
pub(crate) fn ros_type(kind: Kind) -> &'static str {
    match kind {
        Kind::Laser => "sensor_msgs/msg/LaserScan",
        Kind::Odometry => "nav_msgs/msg/Odometry",
        Kind::Twist => "geometry_msgs/msg/Twist",
        Kind::Speech => "std_msgs/msg/String",
    }
}

/// The DDS name of a ROS 2 type, as rmw_zenoh writes it in keys
/// (`geometry_msgs::msg::dds_::Twist_`).
pub(crate) fn dds_type(kind: Kind) -> String {
    let t = ros_type(kind);
    let (path, name) = t.rsplit_once('/').unwrap_or(("", t));
    format!("{}::dds_::{name}_", path.replace('/', "::"))
}

#[derive(Serialize)]
struct FieldType {
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: &'static str,
}

#[derive(Serialize)]
struct FieldJson {
    name: &'static str,
    r#type: FieldType,
}

#[derive(Serialize)]
struct TypeJson {
    type_name: &'static str,
    fields: Vec<FieldJson>,
}

#[derive(Serialize)]
struct Description {
    type_description: TypeJson,
    referenced_type_descriptions: Vec<TypeJson>,
}

fn fields_of(name: &str) -> &'static [Field] {
    TYPES
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(&[], |(_, f)| *f)
}

fn describe(name: &'static str) -> TypeJson {
    TypeJson {
        type_name: name,
        fields: fields_of(name)
            .iter()
            .map(|&(name, type_id, capacity, nested)| FieldJson {
                name,
                r#type: FieldType {
                    type_id,
                    capacity,
                    string_capacity: 0,
                    nested_type_name: nested,
                },
            })
            .collect(),
    }
}

/// Every type `name` refers to, directly or not, sorted by name.
fn referenced(name: &'static str) -> Vec<&'static str> {
    let mut found: Vec<&'static str> = Vec::new();
    let mut todo = vec![name];
    while let Some(t) = todo.pop() {
        for &(_, _, _, nested) in fields_of(t) {
            if !nested.is_empty() && !found.contains(&nested) {
                found.push(nested);
                todo.push(nested);
            }
        }
    }
    found.sort_unstable();
    found
}

/// JSON as Python's `json.dumps(separators=(", ", ": "))` writes it.
struct PythonJson;

impl serde_json::ser::Formatter for PythonJson {
    fn begin_array_value<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if first { Ok(()) } else { w.write_all(b", ") }
    }

    fn begin_object_key<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if first { Ok(()) } else { w.write_all(b", ") }
    }

    fn begin_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }
}

/// The text the hash is taken of.
fn hashed_text(ros_type: &'static str) -> String {
    let d = Description {
        type_description: describe(ros_type),
        referenced_type_descriptions: referenced(ros_type).into_iter().map(describe).collect(),
    };
    let mut out = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut out, PythonJson);
    // Plain structs of strings and numbers always serialize.
    if d.serialize(&mut ser).is_err() {
        return String::new();
    }
    String::from_utf8(out).unwrap_or_default()
}

/// The type hash of `kind` as `distro`'s rmw_zenoh writes it.
pub(crate) fn type_hash(kind: Kind, distro: Distro) -> String {
    if distro == Distro::Humble {
        return "TypeHashNotSupported".to_owned();
    }
    let digest = Sha256::digest(hashed_text(ros_type(kind)).as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    format!("RIHS01_{hex}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hashes ROS 2 Jazzy publishes for these types (`ros2 topic info
    /// --verbose`, `share/<package>/msg/<Type>.json`).
    #[test]
    fn the_hashes_are_jazzy_s() {
        assert_eq!(
            type_hash(Kind::Twist, Distro::Jazzy),
            "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
        );
        assert_eq!(
            type_hash(Kind::Speech, Distro::Jazzy),
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        );
        assert_eq!(
            type_hash(Kind::Laser, Distro::Humble),
            "TypeHashNotSupported"
        );
        assert_eq!(
            type_hash(Kind::Laser, Distro::Kilted),
            "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828"
        );
        assert_eq!(
            type_hash(Kind::Odometry, Distro::Jazzy),
            "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0"
        );
    }

    #[test]
    fn the_text_is_python_s_and_lists_every_referenced_type_once_in_order() {
        let t = hashed_text("geometry_msgs/msg/Twist");
        assert!(t.starts_with(
            "{\"type_description\": {\"type_name\": \"geometry_msgs/msg/Twist\", \"fields\": [{\"name\": \"linear\", \"type\": {\"type_id\": 1, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"geometry_msgs/msg/Vector3\"}}"
        ), "{t}");
        assert_eq!(
            referenced("nav_msgs/msg/Odometry"),
            [
                "builtin_interfaces/msg/Time",
                "geometry_msgs/msg/Point",
                "geometry_msgs/msg/Pose",
                "geometry_msgs/msg/PoseWithCovariance",
                "geometry_msgs/msg/Quaternion",
                "geometry_msgs/msg/Twist",
                "geometry_msgs/msg/TwistWithCovariance",
                "geometry_msgs/msg/Vector3",
                "std_msgs/msg/Header",
            ]
        );
        assert_eq!(dds_type(Kind::Twist), "geometry_msgs::msg::dds_::Twist_");
        assert_eq!(dds_type(Kind::Laser), "sensor_msgs::msg::dds_::LaserScan_");
    }
}
