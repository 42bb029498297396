//! `auvms-ros2`: publishes a deployment's arm joints, hull odometry, commanded wrench and
//! controller status as ROS 2 topics over rmw_zenoh's wire, with no ROS 2 installed.
//!
//! ```text
//! ros2 run rmw_zenoh_cpp rmw_zenohd                      # the router, tcp/localhost:7447
//! auvms-ros2 --prefix auvms --connect tcp/127.0.0.1:7447 # this node
//! RMW_IMPLEMENTATION=rmw_zenoh_cpp ros2 topic echo /auvms/joint_states
//! ```
//!
//! `auvms-ros2 plant` serves a ROS 2 robot (its `odom` and `joint_states`, commands as
//! `cmd_wrench` and `cmd_joint_effort`) to the controller as an ordinary plant over iceoryx2;
//! `auvms-ros2 robot` serves the simulator as such a robot (docs/ros2.md, "A ROS 2 plant"):
//!
//! ```text
//! auvms-ros2 robot --scenario task1 --listen tcp/127.0.0.1:7450
//! auvms-ros2 plant --prefix auvms --scenario task1 --connect tcp/127.0.0.1:7450
//! auvms-controller --prefix auvms --scenario task1 --reference-source own_scenario
//! ```
//!
//! Exit codes: 0 after SIGTERM / SIGINT (the plant: after its run), 2 for bad arguments or a
//! failure (the message names it).

use std::process::ExitCode;

use anyhow::Context;
use auvms_ros2::names::NodeName;
use auvms_ros2::Ros2Config;
use auvms_runtime::shutdown;
use clap::{Parser, Subcommand};

mod hil_cli;

/// Small blocks freed on the plant's serving loop thread are reused there, so its steady state
/// makes no heap allocation (iceoryx2 boxes a sample state per loan), as in `auvms-plant`.
#[global_allocator]
static ALLOCATOR: auvms_runtime::alloc::RecyclingAllocator =
    auvms_runtime::alloc::RecyclingAllocator::system();

#[derive(Parser)]
#[command(
    name = "auvms-ros2",
    version,
    about = "Publish an AUVMS deployment as ROS 2 topics (rmw_zenoh's wire); serve a ROS 2 \
             robot as a plant, or the simulator as a ROS 2 robot",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    topics: TopicsArgs,
}

#[derive(Subcommand)]
enum Command {
    /// Serve a ROS 2 robot (odom, joint_states in; cmd_wrench, cmd_joint_effort out) to the
    /// controller as a plant over iceoryx2.
    Plant(hil_cli::PlantArgs),
    /// Serve the simulator as a ROS 2 robot: odom and joint_states out at 1 kHz, cmd_wrench
    /// and cmd_joint_effort applied.
    Robot(hil_cli::RobotArgs),
}

#[derive(clap::Args)]
struct TopicsArgs {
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
    let result = match cli.command {
        None => run(cli.topics),
        Some(Command::Plant(args)) => hil_cli::plant(args),
        Some(Command::Robot(args)) => hil_cli::robot(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("auvms-ros2: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// The endpoints to connect to: rmw_zenoh's router when neither side is given.
pub(crate) fn endpoints(listen: &[String], connect: Vec<String>) -> Vec<String> {
    if connect.is_empty() && listen.is_empty() {
        vec!["tcp/127.0.0.1:7447".to_owned()]
    } else {
        connect
    }
}

/// `--domain-id`, else `$ROS_DOMAIN_ID`, else 0.
pub(crate) fn domain_id(given: Option<u32>) -> anyhow::Result<u32> {
    Ok(match given {
        Some(id) => id,
        None => match std::env::var("ROS_DOMAIN_ID") {
            Ok(text) if !text.is_empty() => text.trim().parse().with_context(|| {
                format!("ROS_DOMAIN_ID={text:?}: expected a domain id, 0 to 232")
            })?,
            _ => 0,
        },
    })
}

fn run(cli: TopicsArgs) -> anyhow::Result<()> {
    shutdown::install_handler().context("installing the SIGTERM handler")?;
    let connect = endpoints(&cli.listen, cli.connect);
    let domain_id = domain_id(cli.domain_id)?;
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
