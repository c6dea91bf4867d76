//! The ROS 2 adapter: the `hopper_actuator` node over the physics core.
//!
//! - [`ros_args`]: `--ros-args` parsing, name resolution and remapping, `ROS_DOMAIN_ID`.
//! - [`dds_health`]: RustDDS's log lines on stderr; exit when a DDS thread has died.
//! - the package's messages and service as serde structs are in [`crate::interfaces::messages`], shared with the recorder.
//! - [`runner`]: the node itself: builds its parts and runs their loops.
//! - [`endpoints`], [`common`]: what the parts share (QoS, names, Trigger servers; the
//!   identity, logger, settings and the queue rule's run state).
//! - [`state`]: the state topics and `~/jump_result`, which jumps and live runs publish on.
//! - [`jumps`]: `~/jump`, `~/optimize_precharge` and the jump loop.
//! - [`action`]: the `~/hop` action and `~/stop`.
//! - [`diagnostics`]: the `/diagnostics` status.
//! - [`robot`]: robot_description, joint_states and tf.
//! - [`live_bridge`]: control.source external: the leg run live under `~/valve_command`.
//! - [`parameters`]: the rcl_interfaces parameter services.
//! - [`recording`]: the node's own rosbag2 recorder (`record.path`).
//! - [`reply`]: service replies that wait for the client's reply reader.
//! - [`memory`]: the heap's freed memory handed back to the OS every 30 s.
//! - [`throttle`]: a per-second budget for log lines that come in bursts.
//! - [`type_hash`]: RIHS01 type hashes in the endpoints' USER_DATA.

pub mod action;
pub mod common;
pub mod dds_health;
pub mod diagnostics;
pub mod endpoints;
pub mod jumps;
pub mod live_bridge;
pub mod memory;
pub mod parameters;
pub mod rcl_interfaces;
pub mod recording;
pub mod reply;
pub mod robot;
pub mod ros_args;
pub mod runner;
pub mod state;
pub mod throttle;
pub mod type_hash;
