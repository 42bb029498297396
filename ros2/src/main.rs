//! `auvms-ros2`: publishes a deployment's arm joints, hull odometry, commanded wrench and
//! controller status as ROS 2 topics over rmw_zenoh's wire, with no ROS 2 installed.
//!
//! ```text
//! ros2 run rmw_zenoh_cpp rmw_zenohd                      # the router, tcp/localhost:7447
//! auvms-ros2 --prefix auvms --connect tcp/127.0.0.1:7447 # this node
//! RMW_IMPLEMENTATION=rmw_zenoh_cpp ros2 topic echo /auvms/joint_states
//! ```
//!
//! Exit codes: 0 after SIGTERM / SIGINT, 2 for bad arguments or a failure (the message names
//! it).

use std::process::ExitCode;

use anyhow::Context;
use auvms_ros2::names::NodeName;
use auvms_ros2::Ros2Config;
use auvms_runtime::shutdown;
use clap::Parser;

#[derive(Parser)]
#[command(
    name = "auvms-ros2",
    version,
    about = "Publish an AUVMS deployment as ROS 2 topics (rmw_zenoh's wire)"
)]
struct Cli {
    /// iceoryx2 service prefix of the deployment on this host.
    #[arg(long, default_value = ipc_types::service::DEFAULT_PREFIX)]
    prefix: String,
    /// ROS domain id (0 to 232); default: $ROS_DOMAIN_ID, else 0.
    #[arg(long)]
    domain_id: Option<u32>,
    /// The node's namespace; its topics are <NAMESPACE>/joint_states and so on.
    #[arg(long, default_value = "/auvms")]
    namespace: String,
    /// The node's name.
    #[arg(long, default_value = "auvms_ros2")]
    node_name: String,
    /// Messages per topic per second (decimated from the 1 kHz loop), in (0, 1000].
    #[arg(long, default_value_t = 50.0)]
    rate_hz: f64,
    /// Also subscribe to <NAMESPACE>/hull_reference (geometry_msgs/PoseStamped in odom, ENU)
    /// and <NAMESPACE>/arm_reference (sensor_msgs/JointState) and forward them to a
    /// controller running reference_source = external.
    #[arg(long)]
    references: bool,
    /// Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7448 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Zenoh endpoint to connect to (repeatable); default: rmw_zenoh's router,
    /// tcp/127.0.0.1:7447, when no --listen is given either.
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
}

fn main() -> ExitCode {
    // clap exits 2 on bad arguments, 0 after --help and --version.
    let cli = Cli::parse();
    auvms_runtime::logging::init("AUVMS_LOG", "info,zenoh=warn,zenoh_transport=warn");
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("auvms-ros2: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    shutdown::install_handler().context("installing the SIGTERM handler")?;
    let connect = if cli.connect.is_empty() && cli.listen.is_empty() {
        vec!["tcp/127.0.0.1:7447".to_owned()]
    } else {
        cli.connect
    };
    let domain_id = match cli.domain_id {
        Some(id) => id,
        None => match std::env::var("ROS_DOMAIN_ID") {
            Ok(text) if !text.is_empty() => text.trim().parse().with_context(|| {
                format!("ROS_DOMAIN_ID={text:?}: expected a domain id, 0 to 232")
            })?,
            _ => 0,
        },
    };
    let config = Ros2Config {
        prefix: cli.prefix,
        node: NodeName::new(domain_id, &cli.namespace, &cli.node_name)?,
        listen: cli.listen,
        connect,
        rate_hz: cli.rate_hz,
        references: cli.references,
    };
    auvms_ros2::run(&config, shutdown::flag())?;
    Ok(())
}
