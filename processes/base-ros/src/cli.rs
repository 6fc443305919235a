//! The command line both binaries share: the harness options, the robot's
//! profile and where its ROS is (a ROS 1 master, or a ROS 2 domain); and
//! how they exit.

use crate::RunError;
use crate::link::{Endpoint, ZenohEndpoint};
use crate::profile::{self, Middleware, Profile};
use pico_harness::NodeArgs;
use std::path::PathBuf;
use std::process::ExitCode;

/// `pico-base-ros` / `pico-ros-robot` options.
#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    /// Harness options.
    #[command(flatten)]
    pub node: NodeArgs,
    /// The robot's profile (`config/robots/<name>.toml`).
    #[arg(long)]
    pub robot: PathBuf,
    /// The ROS master of a ROS 1 robot (default: `ROS_MASTER_URI`, else
    /// the profile's).
    #[arg(long, env = "ROS_MASTER_URI")]
    pub master: Option<String>,
    /// The ROS 2 domain of a ROS 2 robot (default: `ROS_DOMAIN_ID`, else
    /// the profile's `domain-id`).
    #[arg(long, env = "ROS_DOMAIN_ID")]
    pub domain: Option<String>,
}

impl RobotArgs {
    /// The profile and where its ROS is, by the profile's middleware; an
    /// error names the file, the key or the option. (The option of the
    /// other middleware is ignored: both variables may be set on a machine
    /// that runs both.)
    pub fn resolve(&self) -> Result<(Profile, Endpoint), String> {
        let p = Profile::load(&self.robot).map_err(|e| e.to_string())?;
        let endpoint = match p.middleware {
            Middleware::Ros1 => Endpoint::Ros1 {
                master: match &self.master {
                    Some(m) if !m.is_empty() => {
                        profile::check_master(m)
                            .map_err(|e| format!("--master (or ROS_MASTER_URI) {e}"))?;
                        m.clone()
                    }
                    _ => p.master_uri.clone(),
                },
            },
            Middleware::Ros2Dds if !crate::link::DDS => {
                return Err(format!(
                    "{}: middleware = \"ros2-dds\", but this pico-base-ros was built without ROS 2 over DDS: build it with the default features",
                    self.robot.display()
                ));
            }
            Middleware::Ros2Dds => Endpoint::Ros2Dds {
                domain: self.domain(&p)?,
            },
            Middleware::Ros2Zenoh if !crate::link::ZENOH => {
                return Err(format!(
                    "{}: middleware = \"ros2-zenoh\", but this pico-base-ros was built without rmw_zenoh: build it with `cargo build --release -p pico-base-ros --features zenoh`",
                    self.robot.display()
                ));
            }
            Middleware::Ros2Zenoh => Endpoint::Ros2Zenoh(ZenohEndpoint {
                domain: self.domain(&p)?,
                router: p.zenoh_router.clone(),
                distro: p.distro,
            }),
        };
        Ok((p, endpoint))
    }

    /// The ROS 2 domain: `--domain` (or `ROS_DOMAIN_ID`) when given, else
    /// the profile's.
    fn domain(&self, p: &Profile) -> Result<u16, String> {
        match self.domain.as_deref().map(str::trim) {
            Some(d) if !d.is_empty() => d
                .parse::<u16>()
                .ok()
                .filter(|&d| profile::check_domain(d).is_ok())
                .ok_or_else(|| {
                    format!(
                        "--domain (or ROS_DOMAIN_ID) is {d:?}: expected a ROS 2 domain id, 0 to {}",
                        profile::MAX_DOMAIN
                    )
                }),
            _ => Ok(p.domain_id),
        }
    }
}

/// A binary's `main`: logging, the profile and master resolved (exit 2
/// naming what is wrong), then `run`; exit 0 when it stopped as asked or
/// only checked its input, 2 for bad input, 1 otherwise.
pub fn main<T>(
    args: &RobotArgs,
    run: impl FnOnce(&NodeArgs, Profile, Endpoint) -> Result<T, RunError>,
) -> ExitCode {
    // RustDDS warns of every datagram over 1500 bytes (each scan is 4 kB).
    pico_harness::logging::init_quieting(&[("rustdds", "error")]);
    let (profile, endpoint) = match args.resolve() {
        Ok(v) => v,
        Err(e) => return bad_input(&e),
    };
    match run(&args.node, profile, endpoint) {
        Ok(_) | Err(RunError::Harness(pico_harness::HarnessError::Checked)) => ExitCode::SUCCESS,
        Err(e @ RunError::Lockstep) => bad_input(&e.to_string()),
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}

fn bad_input(message: &str) -> ExitCode {
    tracing::error!("{message}");
    ExitCode::from(2)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        args: RobotArgs,
    }

    fn resolve(profile: &str, extra: &[&str]) -> Result<(Profile, Endpoint), String> {
        let robot = format!(
            "{}/../../config/robots/{profile}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let mut argv = vec!["x", "--robot", &robot];
        argv.extend_from_slice(extra);
        Cli::try_parse_from(argv).unwrap().args.resolve()
    }

    #[test]
    fn the_profile_s_middleware_picks_the_option_that_counts() {
        let (_, e) = resolve(
            "pico",
            &["--master", "http://10.0.0.2:11311", "--domain", "7"],
        )
        .unwrap();
        assert_eq!(
            e,
            Endpoint::Ros1 {
                master: "http://10.0.0.2:11311".into()
            }
        );
        let (_, e) = resolve(
            "pico-ros2",
            &["--master", "http://10.0.0.2:11311", "--domain", "7"],
        )
        .unwrap();
        assert_eq!(e, Endpoint::Ros2Dds { domain: 7 });
        let (_, e) = resolve("pico-ros2", &["--domain="]).unwrap();
        assert_eq!(
            e,
            Endpoint::Ros2Dds { domain: 0 },
            "an empty ROS_DOMAIN_ID is unset"
        );
        for bad in ["--domain=233", "--domain=-1", "--domain=zero"] {
            let e = resolve("pico-ros2", &[bad]).unwrap_err();
            assert!(e.contains("ROS_DOMAIN_ID") && e.contains("0 to 232"), "{e}");
        }
    }
}
