//! RIHS01 type hashes in every endpoint's USER_DATA, as rmw_fastrtps announces them
//! (`typehash=RIHS01_<64 hex>;`, rmw_dds_common's user-data encoding), so `ros2 topic
//! info -v` and rclpy's `get_publishers_info_by_topic()` show the type hash instead of
//! INVALID.
//!
//! The hashes come from [`crate::record::schemas::type_hash`] (the recorder's, equal to
//! rosidl's). The vendored RustDDS announces the bytes registered for a DDS type name
//! with every local reader and writer of that type (`DomainParticipant::
//! set_type_user_data`, vendor/rustdds/PATCHED.md), so this needs no change where the
//! endpoints are created. A service's request endpoints carry the hash of its
//! `_Request` type and its reply endpoints that of `_Response`, as rmw_fastrtps does
//! (checked with rclpy's `get_*_info_by_topic("rq/...Request", no_mangle=True)`).

use std::time::Duration;

use rustdds::{DomainParticipant, DomainParticipantBuilder};

use crate::record::schemas::{
    type_hash, UnknownType, ACTIONS, ACTION_PARTS, DEFINITIONS, SERVICES,
};

/// The ROS types behind a ROS type's DDS types, with their DDS type names:
/// `pkg/msg/T` -> (`pkg/msg/T`, `pkg::msg::dds_::T_`); `pkg/srv/S` -> its request and
/// response parts (`pkg/srv/S_Request`, `pkg::srv::dds_::S_Request_`), ...
pub fn dds_types(ros_type: &str) -> Vec<(String, String)> {
    let mut parts = ros_type.split('/');
    let (Some(pkg), Some(kind), Some(name), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Vec::new();
    };
    let names: Vec<String> = match kind {
        "srv" => vec![format!("{name}_Request"), format!("{name}_Response")],
        // The action's endpoint types (and the parts they nest): `pkg::action::dds_::
        // T_SendGoal_Request_`, ... as rmw_fastrtps names them.
        "action" => ACTION_PARTS.iter().map(|p| format!("{name}{p}")).collect(),
        _ => vec![name.to_string()],
    };
    names
        .into_iter()
        .map(|n| {
            (
                format!("{pkg}/{kind}/{n}"),
                format!("{pkg}::{kind}::dds_::{n}_"),
            )
        })
        .collect()
}

/// USER_DATA for a type hash (`typehash=RIHS01_...;`).
pub fn user_data(hash: &str) -> Vec<u8> {
    format!("typehash={hash};").into_bytes()
}

/// (DDS type name, USER_DATA) of every message and service type the node knows.
pub fn all_user_data() -> Result<Vec<(String, Vec<u8>)>, UnknownType> {
    let mut out = Vec::new();
    for (ros_type, _) in DEFINITIONS.iter().chain(SERVICES).chain(ACTIONS) {
        for (part, dds) in dds_types(ros_type) {
            out.push((dds, user_data(&type_hash(&part)?)));
        }
    }
    Ok(out)
}

/// The environment variable that sets the participant lease the node announces, in
/// seconds (default 50 s): a peer that hears nothing from the node for this long
/// forgets it until it is heard again.
pub const LEASE_ENV: &str = "HOPPER_DDS_LEASE_DURATION";

/// The participant lease from [`LEASE_ENV`]'s value: seconds, finite, 0.1 s to one day.
pub fn parse_lease(value: &str) -> Result<Duration, String> {
    let s: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("{LEASE_ENV}={value:?}: not a number of seconds"))?;
    if !(0.1..=86_400.0).contains(&s) {
        return Err(format!(
            "{LEASE_ENV}={value:?}: the lease must be 0.1 s to 86400 s"
        ));
    }
    Ok(Duration::from_secs_f64(s))
}

/// A DDS participant on `domain_id` whose endpoints announce their type hashes, with
/// the lease of [`LEASE_ENV`] if set.
pub fn participant(domain_id: u16) -> Result<DomainParticipant, String> {
    let mut builder = DomainParticipantBuilder::new(domain_id);
    if let Ok(value) = std::env::var(LEASE_ENV) {
        builder = builder.lease_duration(parse_lease(&value)?);
    }
    let dp = builder
        .build()
        .map_err(|e| format!("cannot create the DDS participant: {e}"))?;
    for (dds, data) in all_user_data().map_err(|e| format!("type hash: {e}"))? {
        dp.set_type_user_data(&dds, data);
    }
    Ok(dp)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lease_from_the_environment_is_checked() {
        assert_eq!(parse_lease("2.5"), Ok(Duration::from_millis(2500)));
        assert_eq!(parse_lease(" 50 "), Ok(Duration::from_secs(50)));
        for bad in ["", "abc", "0", "0.05", "-3", "1e9", "NaN", "inf"] {
            let e = parse_lease(bad).unwrap_err();
            assert!(e.starts_with(LEASE_ENV), "{bad:?}: {e}");
        }
    }

    #[test]
    fn dds_names_follow_rmw_fastrtps() {
        let pair = |a: &str, b: &str| (a.to_string(), b.to_string());
        assert_eq!(
            dds_types("hopper_actuator/msg/Pressures"),
            [pair(
                "hopper_actuator/msg/Pressures",
                "hopper_actuator::msg::dds_::Pressures_"
            )]
        );
        assert_eq!(
            dds_types("rcl_interfaces/srv/GetParameters"),
            [
                pair(
                    "rcl_interfaces/srv/GetParameters_Request",
                    "rcl_interfaces::srv::dds_::GetParameters_Request_"
                ),
                pair(
                    "rcl_interfaces/srv/GetParameters_Response",
                    "rcl_interfaces::srv::dds_::GetParameters_Response_"
                )
            ]
        );
        assert!(dds_types("Pressures").is_empty());
        let hop = dds_types("hopper_actuator/action/Hop");
        assert!(hop.contains(&pair(
            "hopper_actuator/action/Hop_SendGoal_Request",
            "hopper_actuator::action::dds_::Hop_SendGoal_Request_"
        )));
        assert!(hop.contains(&pair(
            "hopper_actuator/action/Hop_FeedbackMessage",
            "hopper_actuator::action::dds_::Hop_FeedbackMessage_"
        )));
    }

    #[test]
    fn every_endpoint_type_has_a_hash() {
        let all = all_user_data().unwrap();
        let get = |n: &str| {
            all.iter()
                .find(|(d, _)| d == n)
                .map(|(_, u)| String::from_utf8(u.clone()).unwrap())
                .unwrap_or_else(|| panic!("{n} missing"))
        };
        // rosidl's hashes of rcl_interfaces/srv/GetParameters_Request and _Response.
        assert_eq!(
            get("rcl_interfaces::srv::dds_::GetParameters_Request_"),
            "typehash=RIHS01_135a9e1c3d7cebef792f6687d7ddf99949b21a0bd9a320d863a9110a3f5cf4d6;"
        );
        assert_eq!(
            get("rcl_interfaces::srv::dds_::GetParameters_Response_"),
            "typehash=RIHS01_9fa773b46e39cc5d02db6224d8fd520bb9caeeffc2b27c96c1e59431baba9f2a;"
        );
        // rosidl's hashes of the action's goal request and feedback (install/.../Hop.json).
        assert_eq!(
            get("hopper_actuator::action::dds_::Hop_SendGoal_Request_"),
            "typehash=RIHS01_a9531263421433cfeee3b5d10821baed20743460b5c8a139a6df6cd465a06572;"
        );
        assert_eq!(
            get("hopper_actuator::action::dds_::Hop_FeedbackMessage_"),
            "typehash=RIHS01_fc6dd6dceb3eab4abe8157e2e2ca4fecc8b589be1257b8f466437e127cc9dd9e;"
        );
        for n in [
            "hopper_actuator::msg::dds_::JumpCommand_",
            "hopper_actuator::msg::dds_::JumpResult_",
            "hopper_actuator::srv::dds_::OptimizePrecharge_Request_",
            "rcl_interfaces::msg::dds_::ParameterEvent_",
            "rcl_interfaces::msg::dds_::Log_",
            "rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_",
            "rcl_interfaces::srv::dds_::SetParametersAtomically_Response_",
            "action_msgs::srv::dds_::CancelGoal_Request_",
            "action_msgs::msg::dds_::GoalStatusArray_",
            "diagnostic_msgs::msg::dds_::DiagnosticArray_",
        ] {
            let u = get(n);
            assert!(u.starts_with("typehash=RIHS01_") && u.ends_with(';'), "{u}");
            assert_eq!(u.len(), "typehash=RIHS01_".len() + 64 + 1);
        }
    }
}
