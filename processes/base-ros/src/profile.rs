//! Robot profiles (`config/robots/*.toml`): how one robot speaks ROS — its
//! topic names, where its master is, how fast it may be driven and where its
//! laser sits. Every key is documented in `config/README.md`.

use pico_harness::config::{self, ConfigError, range, within};
use serde::Deserialize;
use std::path::Path;
use std::time::Duration;

/// One robot's ROS interface and limits.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Profile {
    /// The robot's name (shown in logs).
    pub name: String,
    /// The middleware the robot's ROS speaks.
    #[serde(default)]
    pub middleware: Middleware,
    /// The ROS 2 domain when `--domain` (or `ROS_DOMAIN_ID`) does not say
    /// otherwise (ROS 2 only).
    #[serde(default)]
    pub domain_id: u16,
    /// The Zenoh router of an rmw_zenoh robot (ROS 2 over Zenoh only).
    #[serde(default = "default_router")]
    pub zenoh_router: String,
    /// The robot's ROS 2 distribution, where the wire differs (rmw_zenoh:
    /// Humble has no type hashes).
    #[serde(default)]
    pub distro: Distro,
    /// The ROS master's URI when neither `--master` nor `ROS_MASTER_URI`
    /// says otherwise.
    #[serde(default = "default_master")]
    pub master_uri: String,
    /// The bridge's ROS node name.
    #[serde(default = "default_node")]
    pub node: String,
    /// Topic names.
    pub topics: Topics,
    /// Speed caps: every command is clamped to these.
    pub caps: Caps,
    /// Where the laser sits on the base.
    #[serde(default)]
    pub laser: Mount,
    /// Watchdog times.
    #[serde(default)]
    pub safety: Safety,
}

/// The middleware a robot's ROS speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Middleware {
    /// ROS 1 (a master, TCPROS).
    #[default]
    Ros1,
    /// ROS 2 over DDS, as its default middlewares (rmw_cyclonedds,
    /// rmw_fastrtps) speak it.
    Ros2Dds,
    /// ROS 2 over rmw_zenoh (a Zenoh router, `rmw_zenohd`); needs
    /// pico-base-ros built with the `zenoh` feature.
    Ros2Zenoh,
}

/// The ROS 2 distribution, where it changes what goes on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Distro {
    /// Humble: no type hashes.
    Humble,
    /// Jazzy.
    #[default]
    Jazzy,
    /// Kilted (these messages' type hashes are Jazzy's).
    Kilted,
}

/// The robot's topics.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Topics {
    /// `sensor_msgs/LaserScan` from the robot.
    pub laser: String,
    /// `nav_msgs/Odometry` from the robot.
    pub odometry: String,
    /// `geometry_msgs/Twist` to the robot.
    pub command: String,
    /// `std_msgs/String` the robot speaks; empty for a robot without a voice.
    #[serde(default)]
    pub speech: String,
}

/// Speed caps of the base.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Caps {
    /// Forward speed, m/s (either way).
    pub vx_mps: f64,
    /// Sideways speed, m/s (0 for a base that cannot drive sideways).
    pub vy_mps: f64,
    /// Turn rate, rad/s.
    pub wz_radps: f64,
}

/// The laser's pose on the base: its centre and the direction of its zero
/// beam, in the base's frame (x ahead, y left).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Mount {
    /// Ahead of the base's centre, m.
    #[serde(default)]
    pub x_m: f64,
    /// Left of the base's centre, m.
    #[serde(default)]
    pub y_m: f64,
    /// Turned counter-clockwise, rad.
    #[serde(default)]
    pub yaw_rad: f64,
}

/// The bridge's watchdogs.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub struct Safety {
    /// No command from drive for this long: the robot is sent zero velocity.
    #[serde(default = "default_timeout")]
    pub command_timeout_ms: u64,
    /// After the ROS master comes back, zero velocity for this long before
    /// drive's commands are passed on again.
    #[serde(default = "default_resume")]
    pub resume_after_ms: u64,
}

impl Default for Safety {
    fn default() -> Self {
        Self {
            command_timeout_ms: default_timeout(),
            resume_after_ms: default_resume(),
        }
    }
}

impl Safety {
    /// [`Safety::command_timeout_ms`] as a duration.
    pub fn command_timeout(&self) -> Duration {
        Duration::from_millis(self.command_timeout_ms)
    }

    /// [`Safety::resume_after_ms`] as a duration.
    pub fn resume_after(&self) -> Duration {
        Duration::from_millis(self.resume_after_ms)
    }
}

fn default_master() -> String {
    "http://localhost:11311".to_owned()
}
fn default_router() -> String {
    "tcp/localhost:7447".to_owned()
}
fn default_node() -> String {
    "pico_base".to_owned()
}
fn default_timeout() -> u64 {
    200
}
fn default_resume() -> u64 {
    1000
}

impl config::Bounded for Profile {
    fn ranges() -> Vec<config::Range> {
        let mut r = vec![range("domain-id", 0.0, f64::from(MAX_DOMAIN))];
        r.extend(within(
            "caps",
            vec![
                range("vx-mps", 0.0, 5.0),
                range("vy-mps", 0.0, 5.0),
                range("wz-radps", 0.0, 10.0),
            ],
        ));
        r.extend(within(
            "laser",
            vec![
                range("x-m", -2.0, 2.0),
                range("y-m", -2.0, 2.0),
                range("yaw-rad", -3.2, 3.2),
            ],
        ));
        r.extend(within(
            "safety",
            vec![
                range("command-timeout-ms", 20.0, 2000.0),
                range("resume-after-ms", 0.0, 60_000.0),
            ],
        ));
        r
    }
}

impl Profile {
    /// Reads `path`: strict keys, every number in range, topic names and
    /// the master URI well formed.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let p: Profile = config::load(path)?;
        p.check(path)?;
        Ok(p)
    }

    fn check(&self, path: &Path) -> Result<(), ConfigError> {
        let bad = |key: &str, message: String| ConfigError::Invalid {
            path: path.to_owned(),
            key: key.to_owned(),
            message,
        };
        let topics = [
            ("topics.laser", &self.topics.laser, false),
            ("topics.odometry", &self.topics.odometry, false),
            ("topics.command", &self.topics.command, false),
            ("topics.speech", &self.topics.speech, true),
        ];
        for (key, name, may_be_empty) in topics {
            if !(is_ros_name(name) || may_be_empty && name.is_empty()) {
                return Err(bad(
                    key,
                    format!(
                        "is {name:?}: expected a ROS name (letters, digits, `_` and `/`, not starting with a digit)"
                    ),
                ));
            }
        }
        if !is_ros_name(&self.node) || self.node.contains('/') {
            return Err(bad(
                "node",
                format!(
                    "is {:?}: expected a ROS node name (letters, digits, `_`)",
                    self.node
                ),
            ));
        }
        check_router(&self.zenoh_router).map_err(|m| bad("zenoh-router", m))?;
        check_master(&self.master_uri).map_err(|m| bad("master-uri", m))
    }
}

/// The largest ROS 2 domain id: DDS maps a domain to UDP ports, and above
/// 232 the ports run past 65535.
pub const MAX_DOMAIN: u16 = 232;

/// Whether `domain` can be a ROS 2 domain id.
pub fn check_domain(domain: u16) -> Result<(), String> {
    if domain <= MAX_DOMAIN {
        Ok(())
    } else {
        Err(format!(
            "is {domain}: expected a ROS 2 domain id, 0 to {MAX_DOMAIN}"
        ))
    }
}

/// Whether `locator` can be a Zenoh router's: `tcp/HOST:PORT` (the bridge
/// speaks Zenoh over TCP).
pub fn check_router(locator: &str) -> Result<(), String> {
    let ok = locator
        .strip_prefix("tcp/")
        .and_then(|hp| hp.rsplit_once(':'))
        .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok_and(|p| p > 0));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "is {locator:?}: expected a Zenoh router's locator, tcp/HOST:PORT (rmw_zenohd listens on tcp/localhost:7447)"
        ))
    }
}

/// Whether `uri` can be a ROS master's address: `http://HOST:PORT`.
pub fn check_master(uri: &str) -> Result<(), String> {
    let rest = uri.strip_prefix("http://").ok_or_else(|| {
        format!("is {uri:?}: expected http://HOST:PORT (a ROS master speaks XML-RPC over http)")
    })?;
    let host_port = rest.trim_end_matches('/');
    match host_port.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok_and(|p| p > 0) => {
            Ok(())
        }
        _ => Err(format!("is {uri:?}: expected http://HOST:PORT")),
    }
}

/// A graph resource name as ROS 1 allows it: `[/~]?[A-Za-z][A-Za-z0-9_/]*`.
fn is_ros_name(name: &str) -> bool {
    let body = name.strip_prefix('/').unwrap_or(name);
    let mut chars = body.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/')
        && !body.contains("//")
        && !body.ends_with('/')
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn parse(text: &str) -> Result<Profile, ConfigError> {
        let path = Path::new("robot.toml");
        let p: Profile = config::parse_bounded(path, text)?;
        p.check(path)?;
        Ok(p)
    }

    const PICO: &str = r#"
name = "pico"
[topics]
laser = "/pico/laser"
odometry = "/pico/odom"
command = "/pico/cmd_vel"
speech = "/pico/speak"
[caps]
vx-mps = 0.5
vy-mps = 0.5
wz-radps = 1.2
"#;

    #[test]
    fn a_profile_takes_defaults_for_what_it_leaves_out() {
        let p = parse(PICO).unwrap();
        assert_eq!(p.master_uri, "http://localhost:11311");
        assert_eq!(p.safety.command_timeout(), Duration::from_millis(200));
        assert_eq!(p.laser, Mount::default());
    }

    #[test]
    fn bad_profiles_name_the_key() {
        let cases = [
            (PICO.replace("/pico/odom", "pico odom"), "topics.odometry"),
            (PICO.replace("/pico/laser", "/9laser"), "topics.laser"),
            (PICO.replace("wz-radps = 1.2", "wz-radps = -1"), "wz-radps"),
            (
                format!("{PICO}master-uri = \"localhost:11311\"\n")
                    .replace("[topics]", "x = 1\n[topics]"),
                "x",
            ),
            (
                PICO.replace(
                    "name = \"pico\"",
                    "name = \"pico\"\nmaster-uri = \"ftp://a:1\"",
                ),
                "master-uri",
            ),
            (PICO.replace("[caps]", "[caps]\nspeed = 1"), "speed"),
            (format!("domain-id = 233\n{PICO}"), "domain-id"),
            (format!("middleware = \"ros3\"\n{PICO}"), "middleware"),
        ];
        for (text, key) in cases {
            let e = parse(&text).expect_err(key).to_string();
            assert!(e.contains(key), "{key}: {e}");
            assert!(e.contains("robot.toml"), "{e}");
        }
    }

    #[test]
    fn a_robot_without_a_voice_has_no_speech_topic() {
        let p = parse(&PICO.replace("speech = \"/pico/speak\"\n", "")).unwrap();
        assert!(p.topics.speech.is_empty());
    }

    #[test]
    fn every_number_has_a_documented_range_and_the_project_profiles_load() {
        use pico_harness::config::Bounded;
        let gaps = pico_harness::config::undocumented(&Profile::ranges());
        assert!(gaps.is_empty(), "{gaps:#?}");
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
        let ros2 = Middleware::Ros2Dds;
        for (file, name, middleware) in [
            ("pico", "pico", Middleware::Ros1),
            ("hero", "hero", Middleware::Ros1),
            ("rosbot", "rosbot", Middleware::Ros1),
            ("pico-ros2", "pico", ros2),
            ("rosbot2", "rosbot2", ros2),
            ("turtlebot4", "turtlebot4", ros2),
            ("pico-ros2-zenoh", "pico", Middleware::Ros2Zenoh),
        ] {
            let p = Profile::load(&dir.join("robots").join(format!("{file}.toml"))).unwrap();
            assert_eq!((p.name.as_str(), p.middleware), (name, middleware));
        }
    }

    #[test]
    fn zenoh_routers() {
        for ok in ["tcp/localhost:7447", "tcp/10.0.0.2:7447", "tcp/[::1]:7447"] {
            assert!(check_router(ok).is_ok(), "{ok}");
        }
        for bad in [
            "localhost:7447",
            "udp/localhost:7447",
            "tcp/:7447",
            "tcp/localhost:0",
            "tcp/localhost",
        ] {
            assert!(check_router(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn master_uris() {
        assert!(check_master("http://localhost:11311").is_ok());
        assert!(check_master("http://10.0.0.2:11311/").is_ok());
        assert!(check_master("http://host").is_err());
        assert!(check_master("http://:11311").is_err());
        assert!(check_master("localhost:11311").is_err());
    }
}
