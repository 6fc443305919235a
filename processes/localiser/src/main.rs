//! `pico-localiser`: publishes PICO's pose (see the crate docs).
use clap::Parser;
use std::process::ExitCode;

/// Where PICO is.
#[derive(Debug, clap::Parser)]
#[command(name = "pico-localiser", version)]
struct Cli {
    #[command(flatten)]
    node: pico_harness::NodeArgs,
    /// The variant.
    #[arg(long, value_enum, default_value = "odometry")]
    variant: Variant,
    /// Hot-swap generation stamped on every pose.
    #[arg(long, default_value_t = 1)]
    generation: u32,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Variant {
    /// Dead reckoning in the odometry frame.
    Odometry,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    pico_harness::logging::init();
    let result = match cli.variant {
        Variant::Odometry => pico_localiser::io::run_odometry(&cli.node, cli.generation),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            ExitCode::FAILURE
        }
    }
}
