//! What the node's parts share to create their endpoints: the QoS profiles, name
//! resolution ([`ros_name`]) and std_srvs/srv/Trigger servers. Depends on no part.

use std::time::Duration;

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{MessageTypeName, Name, QosProfile, Server, ServiceMapping, ServiceTypeName};
use rustdds::Topic;

use super::ros_args::{NameKind, NodeIdentity};
use crate::interfaces::messages::{TriggerRequest, TriggerResponse};

use crate::interfaces::messages::STATE_DEPTH;

/// State topics: reliable, volatile, keep_last(STATE_DEPTH). A full send window waits
/// up to 1 s for acknowledgements before a sample is reported as not sent.
pub fn state_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_secs(1)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: STATE_DEPTH })
}

/// `~/jump_result`: reliable, transient_local, keep_last(1): late joiners get the last.
pub fn result_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_secs(1)))
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// `~/jump` subscription: reliable, volatile, keep_last(10).
pub fn command_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Services: as rclcpp's default (reliable, volatile, keep_last(10)).
pub fn service_qos() -> QosProfile {
    command_qos()
}

/// `name` resolved for this node (expanded, remapped), and as a ros2-client name.
pub fn ros_name(
    identity: &NodeIdentity,
    name: &str,
    kind: NameKind,
) -> Result<(String, Name), String> {
    let full = identity.resolve(name, kind)?;
    let n = Name::parse(&full).map_err(|e| format!("name '{full}': {e}"))?;
    Ok((full, n))
}

/// The topic `name` (resolved for this node) of type `package/msg/ty`, with its
/// resolved name.
pub fn topic(
    node: &ros2_client::Node,
    identity: &NodeIdentity,
    name: &str,
    (package, ty): (&str, &str),
    qos: &QosProfile,
) -> Result<(String, Topic), String> {
    let (full, n) = ros_name(identity, name, NameKind::Topic)?;
    let t = node
        .create_topic(&n, MessageTypeName::new(package, ty), qos)
        .map_err(|e| format!("cannot create {full}: {e}"))?;
    Ok((full, t))
}

/// A std_srvs/srv/Trigger server on `name` (`~/stop`, `~/reset`).
pub fn trigger_server(
    node: &mut ros2_client::Node,
    identity: &NodeIdentity,
    name: &str,
) -> Result<Server<TriggerRequest, TriggerResponse>, String> {
    let (full, n) = ros_name(identity, name, NameKind::Service)?;
    node.create_server(
        ServiceMapping::Enhanced,
        &n,
        &ServiceTypeName::new("std_srvs", "Trigger"),
        service_qos(),
        service_qos(),
    )
    .map_err(|e| format!("cannot create {full}: {e}"))
}
