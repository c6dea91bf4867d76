//! The state the node publishes, of a jump or a live run: `~/pressures`, `~/flows`,
//! `~/piston_state` (each sample), the robot topics (src/node/robot.rs) and each hop's
//! `~/jump_result`, every message recorded before it is published.

use std::sync::Arc;

use ros2_client::{Publisher, QosProfile};

use super::common::Common;
use super::endpoints::{result_qos, state_qos, topic};
use super::robot::RobotTopics;
use super::ros_args::NodeIdentity;
use crate::interfaces::messages::*;
use crate::sim::outcome::HopSample;

/// The state and result publishers, and the robot topics.
pub struct StateTopics {
    common: Arc<Common>,
    pressures: Publisher<Pressures>,
    flows: Publisher<Flows>,
    piston: Publisher<PistonState>,
    result: Publisher<JumpResult>,
    /// robot_description, joint_states, tf (src/node/robot.rs).
    robot: RobotTopics,
}

/// A publisher on `name`, of `hopper_actuator/msg/ty`.
fn publisher<M: serde::Serialize>(
    node: &mut ros2_client::Node,
    identity: &NodeIdentity,
    name: &str,
    ty: &str,
    qos: &QosProfile,
) -> Result<Publisher<M>, String> {
    let (_, t) = topic(node, identity, name, (PACKAGE, ty), qos)?;
    node.create_publisher(&t, None)
        .map_err(|e| format!("cannot create {name}: {e}"))
}

impl StateTopics {
    /// Creates the endpoints on `node`.
    pub fn new(node: &mut ros2_client::Node, common: Arc<Common>) -> Result<Self, String> {
        let identity = common.identity();
        let sq = state_qos();
        let pressures = publisher(node, identity, "~/pressures", "Pressures", &sq)?;
        let flows = publisher(node, identity, "~/flows", "Flows", &sq)?;
        let piston = publisher(node, identity, "~/piston_state", "PistonState", &sq)?;
        let result = publisher(node, identity, "~/jump_result", "JumpResult", &result_qos())?;
        let robot = RobotTopics::new(node, identity)?;
        Ok(StateTopics {
            common,
            pressures,
            flows,
            piston,
            result,
            robot,
        })
    }

    /// The three state messages of one sample, recorded and published, and the robot
    /// topics when due; what was not sent.
    pub async fn publish_sample(
        &self,
        s: &HopSample,
        jump_id: u32,
        header: &Header,
    ) -> Vec<String> {
        let log = self.common.log();
        let (p, f, x) = state_messages(s, jump_id, header);
        log.notes(log.recorder().state(&p, &f, &x));
        let results = [
            self.pressures
                .async_publish(p)
                .await
                .err()
                .map(|e| format!("pressures: {e:?}")),
            self.flows
                .async_publish(f)
                .await
                .err()
                .map(|e| format!("flows: {e:?}")),
            self.piston
                .async_publish(x)
                .await
                .err()
                .map(|e| format!("piston_state: {e:?}")),
        ];
        let mut errors: Vec<String> = results.into_iter().flatten().collect();
        let rate = self.common.snapshot().node.joint_state_rate_hz;
        let record = |j: &_, t: &_| log.notes(log.recorder().robot(j, t, false));
        errors.extend(self.robot.publish(s, header.stamp, rate, record).await);
        errors
    }

    /// A JumpResult, recorded and flushed to the bag first (src/node/recording.rs), then
    /// published.
    pub async fn publish_result(&self, r: JumpResult) {
        let log = self.common.log();
        log.notes(log.recorder().result(&r));
        if let Err(e) = self.result.async_publish(r).await {
            log.error(&format!("cannot publish on ~/jump_result: {e:?}"));
        }
    }

    /// Publishes the URDF (latched).
    pub async fn describe_robot(&self) {
        if let Err(e) = self.robot.describe().await {
            self.common
                .log()
                .error(&format!("cannot publish the URDF: {e}"));
        }
    }

    /// Between runs (no live run either), the last pose on the robot topics
    /// ([`RobotTopics::hold_between_runs`]).
    pub async fn hold_robot_between_runs(&self) {
        let common = &self.common;
        let log = common.log();
        self.robot
            .hold_between_runs(
                || common.snapshot().node.joint_state_rate_hz,
                || !common.is_live(),
                || common.header().stamp,
                |j, t| log.notes(log.recorder().robot(j, t, true)),
                |errors| log.warn(&format!("cannot publish: {}", errors.join("; "))),
            )
            .await
    }
}
