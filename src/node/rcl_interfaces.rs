//! `rcl_interfaces` messages and services used by the parameter services, as serde structs
//! field for field in the kilted/jazzy `.msg`/`.srv` order (CDR is positional).
//!
//! ros2-client 0.12.1 has wire-compatible versions (`ros2_client::rcl_interfaces`,
//! `ros2_client::parameters::raw`), but with other field names, no `PartialEq`/`Default`
//! and no `SetParametersAtomically` request; these are exact and comparable in tests.

use ros2_client::builtin_interfaces::Time;
use ros2_client::Message;
use serde::{Deserialize, Serialize};

/// Package of these types.
pub const PACKAGE: &str = "rcl_interfaces";

/// `rcl_interfaces/msg/ParameterType` constants.
pub struct ParameterType;

impl ParameterType {
    pub const PARAMETER_NOT_SET: u8 = 0;
    pub const PARAMETER_BOOL: u8 = 1;
    pub const PARAMETER_INTEGER: u8 = 2;
    pub const PARAMETER_DOUBLE: u8 = 3;
    pub const PARAMETER_STRING: u8 = 4;
    pub const PARAMETER_BYTE_ARRAY: u8 = 5;
    pub const PARAMETER_BOOL_ARRAY: u8 = 6;
    pub const PARAMETER_INTEGER_ARRAY: u8 = 7;
    pub const PARAMETER_DOUBLE_ARRAY: u8 = 8;
    pub const PARAMETER_STRING_ARRAY: u8 = 9;

    /// The name rclcpp's `to_string(ParameterType)` gives, used in its reasons.
    pub fn name(t: u8) -> &'static str {
        match t {
            Self::PARAMETER_NOT_SET => "not set",
            Self::PARAMETER_BOOL => "bool",
            Self::PARAMETER_INTEGER => "integer",
            Self::PARAMETER_DOUBLE => "double",
            Self::PARAMETER_STRING => "string",
            Self::PARAMETER_BYTE_ARRAY => "byte_array",
            Self::PARAMETER_BOOL_ARRAY => "bool_array",
            Self::PARAMETER_INTEGER_ARRAY => "integer_array",
            Self::PARAMETER_DOUBLE_ARRAY => "double_array",
            Self::PARAMETER_STRING_ARRAY => "string_array",
            _ => "unknown type",
        }
    }
}

/// `rcl_interfaces/msg/ParameterValue`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ParameterValue {
    #[serde(rename = "type")]
    pub r#type: u8,
    pub bool_value: bool,
    pub integer_value: i64,
    pub double_value: f64,
    pub string_value: String,
    pub byte_array_value: Vec<u8>,
    pub bool_array_value: Vec<bool>,
    pub integer_array_value: Vec<i64>,
    pub double_array_value: Vec<f64>,
    pub string_array_value: Vec<String>,
}
impl Message for ParameterValue {}

impl ParameterValue {
    pub fn bool(v: bool) -> Self {
        ParameterValue {
            r#type: ParameterType::PARAMETER_BOOL,
            bool_value: v,
            ..Default::default()
        }
    }
    pub fn integer(v: i64) -> Self {
        ParameterValue {
            r#type: ParameterType::PARAMETER_INTEGER,
            integer_value: v,
            ..Default::default()
        }
    }
    pub fn double(v: f64) -> Self {
        ParameterValue {
            r#type: ParameterType::PARAMETER_DOUBLE,
            double_value: v,
            ..Default::default()
        }
    }
    pub fn string(v: &str) -> Self {
        ParameterValue {
            r#type: ParameterType::PARAMETER_STRING,
            string_value: v.to_string(),
            ..Default::default()
        }
    }
}

/// `rcl_interfaces/msg/Parameter`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Parameter {
    pub name: String,
    pub value: ParameterValue,
}
impl Message for Parameter {}

/// `rcl_interfaces/msg/FloatingPointRange`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FloatingPointRange {
    pub from_value: f64,
    pub to_value: f64,
    pub step: f64,
}

/// `rcl_interfaces/msg/IntegerRange`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct IntegerRange {
    pub from_value: i64,
    pub to_value: i64,
    pub step: u64,
}

/// `rcl_interfaces/msg/ParameterDescriptor`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ParameterDescriptor {
    pub name: String,
    #[serde(rename = "type")]
    pub r#type: u8,
    pub description: String,
    pub additional_constraints: String,
    pub read_only: bool,
    pub dynamic_typing: bool,
    /// At most one element.
    pub floating_point_range: Vec<FloatingPointRange>,
    /// At most one element.
    pub integer_range: Vec<IntegerRange>,
}
impl Message for ParameterDescriptor {}

/// `rcl_interfaces/msg/SetParametersResult`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SetParametersResult {
    pub successful: bool,
    pub reason: String,
}
impl Message for SetParametersResult {}

impl SetParametersResult {
    pub fn ok() -> Self {
        SetParametersResult {
            successful: true,
            reason: String::new(),
        }
    }
    pub fn refused(reason: impl Into<String>) -> Self {
        SetParametersResult {
            successful: false,
            reason: reason.into(),
        }
    }
}

/// `rcl_interfaces/msg/ListParametersResult`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ListParametersResult {
    pub names: Vec<String>,
    pub prefixes: Vec<String>,
}
impl Message for ListParametersResult {}

/// `rcl_interfaces/msg/ParameterEvent`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterEvent {
    pub stamp: Time,
    /// Fully qualified node name.
    pub node: String,
    pub new_parameters: Vec<Parameter>,
    pub changed_parameters: Vec<Parameter>,
    pub deleted_parameters: Vec<Parameter>,
}
impl Message for ParameterEvent {}

/// `rcl_interfaces/srv/ListParameters` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ListParametersRequest {
    pub prefixes: Vec<String>,
    /// `DEPTH_RECURSIVE` (0) lists all levels.
    pub depth: u64,
}
impl Message for ListParametersRequest {}

impl ListParametersRequest {
    pub const DEPTH_RECURSIVE: u64 = 0;
}

/// `rcl_interfaces/srv/ListParameters` response.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ListParametersResponse {
    pub result: ListParametersResult,
}
impl Message for ListParametersResponse {}

/// `rcl_interfaces/srv/DescribeParameters` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DescribeParametersRequest {
    pub names: Vec<String>,
}
impl Message for DescribeParametersRequest {}

/// `rcl_interfaces/srv/DescribeParameters` response.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DescribeParametersResponse {
    pub descriptors: Vec<ParameterDescriptor>,
}
impl Message for DescribeParametersResponse {}

/// `rcl_interfaces/srv/GetParameters` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GetParametersRequest {
    pub names: Vec<String>,
}
impl Message for GetParametersRequest {}

/// `rcl_interfaces/srv/GetParameters` response.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GetParametersResponse {
    pub values: Vec<ParameterValue>,
}
impl Message for GetParametersResponse {}

/// `rcl_interfaces/srv/GetParameterTypes` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GetParameterTypesRequest {
    pub names: Vec<String>,
}
impl Message for GetParameterTypesRequest {}

/// `rcl_interfaces/srv/GetParameterTypes` response.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GetParameterTypesResponse {
    pub types: Vec<u8>,
}
impl Message for GetParameterTypesResponse {}

/// `rcl_interfaces/srv/SetParameters` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SetParametersRequest {
    pub parameters: Vec<Parameter>,
}
impl Message for SetParametersRequest {}

/// `rcl_interfaces/srv/SetParameters` response: one result per parameter, in order.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SetParametersResponse {
    pub results: Vec<SetParametersResult>,
}
impl Message for SetParametersResponse {}

/// `rcl_interfaces/srv/SetParametersAtomically` request.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SetParametersAtomicallyRequest {
    pub parameters: Vec<Parameter>,
}
impl Message for SetParametersAtomicallyRequest {}

/// `rcl_interfaces/srv/SetParametersAtomically` response: one result for all.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SetParametersAtomicallyResponse {
    pub result: SetParametersResult,
}
impl Message for SetParametersAtomicallyResponse {}
