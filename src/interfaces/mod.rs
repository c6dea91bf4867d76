//! The package's interfaces (`msg/`, `srv/`, `action/`) as plain serde types, shared by
//! the node (`crate::node`), which publishes and serves them, and the recorder
//! (`crate::record`), which writes and reads them in bags; no ROS node code here.

pub mod messages;
