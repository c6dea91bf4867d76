//! `hopper_node`: the hopper_actuator ROS 2 node.
//!
//! `hopper_node [--ros-args [-p name:=value] [--params-file FILE] [-r from:=to] ...]`

use std::process::ExitCode;

use hopper_actuator::node::runner::{run, NodeConfig};

const USAGE: &str = "usage: hopper_node [--ros-args [-p NAME:=VALUE] [--params-file FILE] \
[-r __ns:=/NS] [-r __node:=NAME] [-r FROM:=TO] [--log-level [NAME:=]LEVEL] ... [--]]";

fn main() -> ExitCode {
    let config = match NodeConfig::from_args(std::env::args().skip(1)) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("hopper_node: {e}");
            return ExitCode::from(2);
        }
    };
    match config.args.user_args.first().map(String::as_str) {
        None => {}
        Some("-h" | "--help") => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Some(other) => {
            eprintln!("hopper_node: unexpected argument '{other}' (ROS arguments go after --ros-args; see --help)");
            return ExitCode::from(2);
        }
    }
    match run(config) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Empty: the node has logged why already (an unfinished bag at shutdown).
            if !e.is_empty() {
                eprintln!("hopper_node: {e}");
            }
            ExitCode::from(1)
        }
    }
}
