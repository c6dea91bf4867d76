//! The standard robot topics, so RViz, Foxglove and robot tools see a leg:
//! `robot_description` (the URDF, `urdf/hopper_leg.urdf`, latched as
//! robot_state_publisher does), `joint_states` (`leg_extension`) and `tf` (`world` ->
//! `base_link` at the body's height, `base_link` -> `foot` from the extension), in the
//! node's namespace (`/joint_states`, `/tf`, ... by default).

use std::sync::Mutex;
use std::time::{Duration, Instant};

use ros2_client::builtin_interfaces::Time;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Message, Publisher, QosProfile};
use serde::{Deserialize, Serialize};

use super::endpoints::topic;
use super::ros_args::NodeIdentity;
use crate::interfaces::messages::Header;
use crate::sim::outcome::HopSample;

/// The leg's URDF, as installed in `share/hopper_actuator/urdf/`.
pub const URDF: &str = include_str!("../../urdf/hopper_leg.urdf");

/// Distance from `base_link` to the foot at zero extension (m), as in the URDF.
pub const RETRACTED_LENGTH: f64 = 0.2;

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}
impl Message for StringMsg {}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
impl Message for JointState {}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TfMessage {
    pub transforms: Vec<TransformStamped>,
}
impl Message for TfMessage {}

/// A pure translation along z.
fn lift(z: f64) -> Transform {
    Transform {
        translation: Vector3 { x: 0.0, y: 0.0, z },
        rotation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        },
    }
}

/// What the robot topics show of the leg: its extension x (m), extension rate (m/s),
/// piston force (N) and the body's height above its start (m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    pub extension: f64,
    pub velocity: f64,
    pub force: f64,
    pub height: f64,
}

impl From<&HopSample> for Pose {
    fn from(s: &HopSample) -> Self {
        Pose {
            extension: s.sample.position,
            velocity: s.sample.velocity,
            force: s.sample.force,
            height: s.height,
        }
    }
}

/// The joint state and the two transforms of one pose: the body at its height above
/// the retracted leg standing on the ground, the foot `RETRACTED_LENGTH + x` below it.
pub fn robot_messages(pose: &Pose, stamp: Time) -> (JointState, TfMessage) {
    let header = |frame: &str| Header {
        stamp,
        frame_id: frame.to_string(),
    };
    let x = pose.extension;
    let joint = JointState {
        header: header(""),
        name: vec!["leg_extension".into()],
        position: vec![x],
        velocity: vec![pose.velocity],
        effort: vec![pose.force],
    };
    let tf = TfMessage {
        transforms: vec![
            TransformStamped {
                header: header("world"),
                child_frame_id: "base_link".into(),
                transform: lift(RETRACTED_LENGTH + pose.height),
            },
            TransformStamped {
                header: header("base_link"),
                child_frame_id: "foot".into(),
                transform: lift(-(RETRACTED_LENGTH + x)),
            },
        ],
    };
    (joint, tf)
}

/// The robot topics' publishers and the joint-state decimation.
pub struct RobotTopics {
    pub description: Publisher<StringMsg>,
    joints: Publisher<JointState>,
    tf: Publisher<TfMessage>,
    /// Simulated time of the last joint state sent; a sample earlier than it starts a
    /// new run.
    last: Mutex<Option<f64>>,
    /// The last pose a run published, and when (wall clock): what
    /// [`RobotTopics::hold_between_runs`] repeats.
    held: Mutex<(Pose, Option<Instant>)>,
}

impl RobotTopics {
    pub fn new(node: &mut ros2_client::Node, identity: &NodeIdentity) -> Result<Self, String> {
        let err = |what: &str, e: &dyn std::fmt::Display| format!("cannot create {what}: {e}");
        let qos = |durability, depth| {
            QosProfile::publisher_default()
                .reliability_reliable(WhenFull::DEFAULT)
                .durability(durability)
                .history(History::KeepLast { depth })
        };
        let topic = |name: &str, pkg: &str, ty: &str, q: QosProfile| {
            topic(node, identity, name, (pkg, ty), &q)
        };
        // robot_state_publisher's QoS: latched description, tf2's keep_last(100).
        let (d, td) = topic(
            "robot_description",
            "std_msgs",
            "String",
            qos(Durability::TransientLocal, 1),
        )?;
        let (j, tj) = topic(
            "joint_states",
            "sensor_msgs",
            "JointState",
            qos(Durability::Volatile, 10),
        )?;
        let (f, tf) = topic(
            "tf",
            "tf2_msgs",
            "TFMessage",
            qos(Durability::Volatile, 100),
        )?;
        Ok(RobotTopics {
            description: node.create_publisher(&td, None).map_err(|e| err(&d, &e))?,
            joints: node.create_publisher(&tj, None).map_err(|e| err(&j, &e))?,
            tf: node.create_publisher(&tf, None).map_err(|e| err(&f, &e))?,
            last: Mutex::new(None),
            held: Mutex::new((Pose::default(), None)),
        })
    }

    /// Publishes the URDF (latched).
    pub async fn describe(&self) -> Result<(), String> {
        self.description
            .async_publish(StringMsg { data: URDF.into() })
            .await
            .map_err(|e| format!("robot_description: {e:?}"))
    }

    /// Publishes the joint state and transforms of `s` when `rate_hz` says one is due,
    /// handing them to `record` too.
    pub async fn publish(
        &self,
        s: &HopSample,
        stamp: Time,
        rate_hz: f64,
        record: impl FnOnce(&JointState, &TfMessage),
    ) -> Vec<String> {
        let t = s.sample.time;
        // Every sample, due or not: between runs the last one is held.
        *lock(&self.held) = (Pose::from(s), Some(Instant::now()));
        let due = {
            let mut last = lock(&self.last);
            let due = last.is_none_or(|l| t < l || t - l >= 1.0 / rate_hz - 1e-9);
            if due {
                *last = Some(t);
            }
            due
        };
        if !due {
            return vec![];
        }
        self.send(&Pose::from(s), stamp, record).await
    }

    async fn send(
        &self,
        pose: &Pose,
        stamp: Time,
        record: impl FnOnce(&JointState, &TfMessage),
    ) -> Vec<String> {
        let (joint, tf) = robot_messages(pose, stamp);
        record(&joint, &tf);
        let mut errors = vec![];
        if let Err(e) = self.joints.async_publish(joint).await {
            errors.push(format!("joint_states: {e:?}"));
        }
        if let Err(e) = self.tf.async_publish(tf).await {
            errors.push(format!("tf: {e:?}"));
        }
        errors
    }

    /// Between runs, so that RViz and Foxglove keep showing the leg (tf goes stale
    /// otherwise): whenever no run has published for two periods of `rate_hz()` (wall
    /// clock), the last pose (before the first run: at rest, x = 0) again, at that rate
    /// and with the stamp `stamp()`, while `idle()` says the node runs no live run (a
    /// lock-step run waiting for its controller stays silent: its time does not move).
    pub async fn hold_between_runs(
        &self,
        rate_hz: impl Fn() -> f64,
        idle: impl Fn() -> bool,
        stamp: impl Fn() -> Time,
        record: impl Fn(&JointState, &TfMessage),
        report: impl Fn(&[String]),
    ) {
        loop {
            let period = Duration::from_secs_f64(1.0 / rate_hz().clamp(1.0, 1e5));
            tokio::time::sleep(period).await;
            let (pose, at) = *lock(&self.held);
            if !idle() || at.is_some_and(|at| at.elapsed() < 2 * period) {
                continue;
            }
            let errors = self.send(&pose, stamp(), &record).await;
            if !errors.is_empty() {
                report(&errors);
            }
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    match m.lock() {
        Ok(l) => l,
        Err(p) => p.into_inner(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::outcome::Phase;

    #[test]
    fn the_urdf_has_the_leg_and_its_stroke() {
        assert!(URDF.contains(r#"<joint name="leg_extension" type="prismatic">"#));
        // cylinder.stroke's default.
        let stroke = crate::params::table::Settings::default()
            .actuator
            .cylinder
            .stroke;
        assert!(URDF.contains(&format!(r#"upper="{stroke}""#)), "{stroke}");
    }

    #[test]
    fn poses_follow_the_height_and_extension() {
        let settings = crate::params::table::Settings::default();
        let mut s = crate::scenario::live_run::LiveRun::new(&settings, 1000.0, &Default::default())
            .unwrap()
            .sample();
        s.sample.position = 0.08;
        s.sample.force = 1234.0;
        s.phase = Phase::Flight;
        s.height = 0.13;
        let (j, tf) = robot_messages(&Pose::from(&s), Time::ZERO);
        assert_eq!(j.position, vec![0.08]);
        assert_eq!(j.effort, vec![1234.0]);
        let body = tf.transforms[0].transform.translation.z;
        let foot = body + tf.transforms[1].transform.translation.z;
        // The foot 5 cm above the ground: height - extension.
        crate::accuracy::close("the foot's height", foot, 0.05, 3e-15);
    }
}
