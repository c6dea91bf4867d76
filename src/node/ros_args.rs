//! Command-line handling as rcl does it: `--ros-args ... [--]` sections with `-p`,
//! `--params-file`, `-r`, `--log-level` and friends, name expansion and remapping of
//! topic and service names, and `ROS_DOMAIN_ID`.
//!
//! ros2-client does none of this, so a node built on it has to.

use std::path::PathBuf;

use crate::params::table::{parse_params_yaml, ParamValue, Settings};

/// Severity of a log line, as rcutils numbers them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Debug = 10,
    Info = 20,
    Warn = 30,
    Error = 40,
    Fatal = 50,
}

impl Severity {
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "debug" => Ok(Severity::Debug),
            "info" => Ok(Severity::Info),
            "warn" | "warning" => Ok(Severity::Warn),
            "error" => Ok(Severity::Error),
            "fatal" => Ok(Severity::Fatal),
            _ => Err(format!(
                "unknown log level '{s}' (debug, info, warn, error or fatal)"
            )),
        }
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            Severity::Debug => "DEBUG",
            Severity::Info => "INFO",
            Severity::Warn => "WARN",
            Severity::Error => "ERROR",
            Severity::Fatal => "FATAL",
        }
    }
}

/// Which names a remap rule applies to (`rostopic://` / `rosservice://` prefixes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NameKind {
    Topic,
    Service,
}

/// One `-r [node:][rostopic://|rosservice://]from:=to` rule (not `__node` / `__ns`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only for the node of this name, if given.
    pub node: Option<String>,
    /// Only for topics or only for services, if given.
    pub kind: Option<NameKind>,
    pub from: String,
    pub to: String,
}

/// Where parameter values come from, in command-line order (later wins).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    File(PathBuf),
    Override(String, ParamValue),
}

/// Everything the ROS arguments of a command line say.
#[derive(Debug, Clone, PartialEq)]
pub struct RosArgs {
    /// `-r __node:=name`
    pub node_name: Option<String>,
    /// `-r __ns:=/namespace`
    pub namespace: Option<String>,
    pub remaps: Vec<Remap>,
    pub params: Vec<ParamSource>,
    /// `--log-level level` (all loggers) and `--log-level name:=level`.
    pub log_levels: Vec<(Option<String>, Severity)>,
    pub rosout_logs: bool,
    pub stdout_logs: bool,
    /// `-e` / `--enclave` (accepted; security is not enabled).
    pub enclave: Option<String>,
    /// Arguments outside `--ros-args` sections, for the program itself.
    pub user_args: Vec<String>,
}

impl Default for RosArgs {
    fn default() -> Self {
        RosArgs {
            node_name: None,
            namespace: None,
            remaps: Vec::new(),
            params: Vec::new(),
            log_levels: Vec::new(),
            rosout_logs: true,
            stdout_logs: true,
            enclave: None,
            user_args: Vec::new(),
        }
    }
}

/// Takes the next argument as the value of `flag`.
fn value_of(it: &mut impl Iterator<Item = String>, flag: &str) -> Result<String, String> {
    it.next()
        .ok_or_else(|| format!("{flag} needs a value after it"))
}

/// Splits `a:=b` into `("a", "b")`.
fn split_rule<'a>(rule: &'a str, flag: &str) -> Result<(&'a str, &'a str), String> {
    rule.split_once(":=")
        .ok_or_else(|| format!("{flag} '{rule}': expected NAME:=VALUE"))
}

impl RosArgs {
    /// Parses the arguments after the program name.
    pub fn parse<I, S>(args: I) -> Result<Self, String>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut it = args.into_iter().map(Into::into);
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                out.user_args.push(arg);
                continue;
            }
            match arg.as_str() {
                "--" => in_ros = false,
                "-r" | "--remap" => {
                    let rule = value_of(&mut it, &arg)?;
                    out.add_remap(&rule)?;
                }
                "-p" | "--param" => {
                    let rule = value_of(&mut it, &arg)?;
                    let (name, value) = split_rule(&rule, &arg)?;
                    if name.is_empty() {
                        return Err(format!("{arg} '{rule}': empty parameter name"));
                    }
                    let value = parse_param_value(value)
                        .map_err(|e| format!("{arg} '{rule}': {e}"))?;
                    out.params.push(ParamSource::Override(name.to_string(), value));
                }
                "--params-file" => {
                    let path = value_of(&mut it, &arg)?;
                    out.params.push(ParamSource::File(PathBuf::from(path)));
                }
                "--log-level" => {
                    let rule = value_of(&mut it, &arg)?;
                    let entry = match rule.split_once(":=") {
                        Some((name, level)) => (Some(name.to_string()), Severity::parse(level)?),
                        None => (None, Severity::parse(&rule)?),
                    };
                    out.log_levels.push(entry);
                }
                "-e" | "--enclave" => out.enclave = Some(value_of(&mut it, &arg)?),
                // Accepted for compatibility; this node logs to stderr and rosout only.
                "--log-config-file" | "--log-file-name" => {
                    value_of(&mut it, &arg)?;
                }
                "--enable-rosout-logs" => out.rosout_logs = true,
                "--disable-rosout-logs" => out.rosout_logs = false,
                "--enable-stdout-logs" => out.stdout_logs = true,
                "--disable-stdout-logs" => out.stdout_logs = false,
                "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
                other => {
                    return Err(format!(
                        "unknown ROS argument '{other}' (known: -r/--remap, -p/--param, --params-file, \
                         --log-level, -e/--enclave, --log-config-file, --log-file-name, \
                         --enable-/--disable-rosout-logs, --enable-/--disable-stdout-logs, \
                         --enable-/--disable-external-lib-logs)"
                    ))
                }
            }
        }
        Ok(out)
    }

    fn add_remap(&mut self, rule: &str) -> Result<(), String> {
        let (lhs, to) = split_rule(rule, "-r")?;
        if to.is_empty() {
            return Err(format!("-r '{rule}': empty replacement"));
        }
        // Optional `node:` prefix; a `://` belongs to a kind prefix, not a node name.
        let (node, from) = match lhs.split_once(':') {
            Some((n, rest)) if !n.is_empty() && !rest.starts_with("//") => {
                (Some(n.to_string()), rest)
            }
            _ => (None, lhs),
        };
        let (kind, from) = if let Some(f) = from.strip_prefix("rostopic://") {
            (Some(NameKind::Topic), f)
        } else if let Some(f) = from.strip_prefix("rosservice://") {
            (Some(NameKind::Service), f)
        } else {
            (None, from)
        };
        match from {
            "__node" | "__name" => {
                validate_base_name(to).map_err(|e| format!("-r '{rule}': {e}"))?;
                self.node_name = Some(to.to_string());
            }
            "__ns" => {
                validate_namespace(to).map_err(|e| format!("-r '{rule}': {e}"))?;
                self.namespace = Some(to.to_string());
            }
            "" => return Err(format!("-r '{rule}': empty name to remap")),
            _ => self.remaps.push(Remap {
                node,
                kind,
                from: from.to_string(),
                to: to.to_string(),
            }),
        }
        Ok(())
    }

    /// The node's name and namespace after `__node` / `__ns` remaps.
    pub fn identity(&self, default_name: &str, default_namespace: &str) -> NodeIdentity {
        NodeIdentity {
            name: self
                .node_name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            namespace: self
                .namespace
                .clone()
                .unwrap_or_else(|| default_namespace.to_string()),
            remaps: self.remaps.clone(),
        }
    }

    /// The least severe level enabled for the logger `logger` (`ns.name` or `name`).
    pub fn log_level_for(&self, logger: &str, base_name: &str) -> Severity {
        let mut level = Severity::Info;
        // Later rules win; a named rule beats the catch-all.
        let mut named = None;
        for (name, l) in &self.log_levels {
            match name {
                None => level = *l,
                Some(n) if n == logger || n == base_name => named = Some(*l),
                Some(_) => {}
            }
        }
        named.unwrap_or(level)
    }

    /// Default settings, then each `--params-file` and `-p` in command-line order,
    /// validated as one batch. `node_fqn` selects the sections of the parameter files.
    pub fn settings(&self, node_fqn: &str) -> Result<Settings, String> {
        let mut changes: Vec<(String, ParamValue)> = Vec::new();
        for source in &self.params {
            match source {
                ParamSource::File(path) => {
                    let text = std::fs::read_to_string(path)
                        .map_err(|e| format!("--params-file {}: {e}", path.display()))?;
                    let file = parse_params_yaml(&text, node_fqn)
                        .map_err(|e| format!("--params-file {}: {e}", path.display()))?;
                    changes.extend(file);
                }
                ParamSource::Override(name, value) => changes.push((name.clone(), value.clone())),
            }
        }
        // rclcpp's own parameter: accepted (launch files set it everywhere), not used.
        let mut kept = Vec::with_capacity(changes.len());
        for (name, value) in changes {
            if name == "use_sim_time" {
                if !matches!(value, ParamValue::Bool(_)) {
                    return Err(format!("use_sim_time expects a bool, got {value}"));
                }
                continue;
            }
            kept.push((name, value));
        }
        Settings::default()
            .with_changes(&kept)
            .map_err(|e| format!("invalid parameters: {e}"))
    }
}

/// Who the node is, and how its topic and service names resolve.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    pub name: String,
    pub namespace: String,
    pub remaps: Vec<Remap>,
}

impl NodeIdentity {
    /// `/ns/name`.
    pub fn fully_qualified_name(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }

    /// rcutils logger name: `ns.name` without the leading slash.
    pub fn logger_name(&self) -> String {
        self.fully_qualified_name()
            .trim_start_matches('/')
            .replace('/', ".")
    }

    /// Expands `~/x`, relative and absolute names to an absolute one.
    pub fn expand(&self, name: &str) -> Result<String, String> {
        let full = if name == "~" {
            self.fully_qualified_name()
        } else if let Some(rest) = name.strip_prefix("~/") {
            format!("{}/{rest}", self.fully_qualified_name())
        } else if name.starts_with('/') {
            name.to_string()
        } else if self.namespace == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", self.namespace)
        };
        validate_full_name(&full).map_err(|e| format!("name '{name}' -> '{full}': {e}"))?;
        Ok(full)
    }

    /// The absolute name of a topic or service after remapping (first matching rule).
    pub fn resolve(&self, name: &str, kind: NameKind) -> Result<String, String> {
        let expanded = self.expand(name)?;
        for rule in &self.remaps {
            if rule.node.as_deref().is_some_and(|n| n != self.name) {
                continue;
            }
            if rule.kind.is_some_and(|k| k != kind) {
                continue;
            }
            if self.expand(&rule.from)? == expanded {
                return self.expand(&rule.to);
            }
        }
        Ok(expanded)
    }
}

fn valid_token(t: &str) -> bool {
    t.chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !t.contains("__")
}

fn validate_base_name(name: &str) -> Result<(), String> {
    if name.is_empty()
        || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        || name.starts_with(|c: char| c.is_ascii_digit())
    {
        return Err(format!(
            "invalid node name '{name}': letters, digits and '_' only, not starting with a digit"
        ));
    }
    Ok(())
}

fn validate_namespace(ns: &str) -> Result<(), String> {
    if ns == "/" {
        return Ok(());
    }
    let Some(rest) = ns.strip_prefix('/') else {
        return Err(format!(
            "namespace '{ns}' must be absolute (start with '/')"
        ));
    };
    if rest.split('/').all(valid_token) {
        Ok(())
    } else {
        Err(format!(
            "invalid namespace '{ns}': '/'-separated tokens of letters, digits and '_', \
             not starting with a digit, no trailing '/'"
        ))
    }
}

fn validate_full_name(name: &str) -> Result<(), String> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err("not absolute".into());
    };
    if !rest.is_empty() && rest.split('/').all(valid_token) {
        Ok(())
    } else {
        Err("tokens must be letters, digits and '_', not starting with a digit".into())
    }
}

use crate::params::table::parse_param_value;

/// `ROS_DOMAIN_ID` as rcl reads it: unset or empty -> 0, else an integer in 0..=232.
pub fn domain_id_from(value: Option<&str>) -> Result<u16, String> {
    let Some(v) = value.map(str::trim).filter(|v| !v.is_empty()) else {
        return Ok(0);
    };
    match v.parse::<u16>() {
        Ok(id) if id <= 232 => Ok(id),
        _ => Err(format!("ROS_DOMAIN_ID '{v}' is not an integer in 0..=232")),
    }
}

/// `ROS_DOMAIN_ID` from the environment.
pub fn domain_id_from_env() -> Result<u16, String> {
    domain_id_from(std::env::var("ROS_DOMAIN_ID").ok().as_deref())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<RosArgs, String> {
        RosArgs::parse(args.iter().copied())
    }

    #[test]
    fn empty_and_user_args() {
        let a = parse(&[]).unwrap();
        assert_eq!(a, RosArgs::default());
        let a = parse(&["--help", "--ros-args", "-r", "__ns:=/x", "--", "more"]).unwrap();
        assert_eq!(a.user_args, vec!["--help", "more"]);
        assert_eq!(a.namespace.as_deref(), Some("/x"));
    }

    #[test]
    fn node_and_namespace_remaps() {
        let a = parse(&[
            "--ros-args",
            "-r",
            "__ns:=/left_leg",
            "--remap",
            "__node:=knee",
        ])
        .unwrap();
        let id = a.identity("hopper_actuator", "/");
        assert_eq!(id.fully_qualified_name(), "/left_leg/knee");
        assert_eq!(id.logger_name(), "left_leg.knee");
        assert_eq!(
            id.resolve("~/jump", NameKind::Topic).unwrap(),
            "/left_leg/knee/jump"
        );
        assert_eq!(
            id.resolve("rosout", NameKind::Topic).unwrap(),
            "/left_leg/rosout"
        );
        assert_eq!(id.resolve("/abs", NameKind::Topic).unwrap(), "/abs");

        let default = parse(&[]).unwrap().identity("hopper_actuator", "/");
        assert_eq!(default.fully_qualified_name(), "/hopper_actuator");
        assert_eq!(
            default.resolve("~/pressures", NameKind::Topic).unwrap(),
            "/hopper_actuator/pressures"
        );

        assert!(parse(&["--ros-args", "-r", "__ns:=left_leg"])
            .unwrap_err()
            .contains("absolute"));
        assert!(parse(&["--ros-args", "-r", "__ns:=/a/"]).is_err());
        assert!(parse(&["--ros-args", "-r", "__node:=9lives"]).is_err());
        assert!(parse(&["--ros-args", "-r", "__node:=a-b"]).is_err());
    }

    #[test]
    fn topic_remaps() {
        let a = parse(&[
            "--ros-args",
            "-r",
            "~/jump:=/cmd/jump",
            "-r",
            "rosservice://~/optimize_precharge:=opt",
            "-r",
            "other_node:~/pressures:=/nope",
            "-r",
            "hopper_actuator:~/flows:=flows_out",
        ])
        .unwrap();
        let id = a.identity("hopper_actuator", "/leg");
        assert_eq!(id.resolve("~/jump", NameKind::Topic).unwrap(), "/cmd/jump");
        assert_eq!(
            id.resolve("~/optimize_precharge", NameKind::Service)
                .unwrap(),
            "/leg/opt"
        );
        // A service rule does not touch a topic of the same name.
        assert_eq!(
            id.resolve("~/optimize_precharge", NameKind::Topic).unwrap(),
            "/leg/hopper_actuator/optimize_precharge"
        );
        assert_eq!(
            id.resolve("~/pressures", NameKind::Topic).unwrap(),
            "/leg/hopper_actuator/pressures"
        );
        assert_eq!(
            id.resolve("~/flows", NameKind::Topic).unwrap(),
            "/leg/flows_out"
        );
        assert!(parse(&["--ros-args", "-r", "nothing"])
            .unwrap_err()
            .contains(":="));
        assert!(parse(&["--ros-args", "-r"])
            .unwrap_err()
            .contains("needs a value"));
    }

    #[test]
    fn param_values_are_yaml_typed() {
        assert_eq!(parse_param_value("true").unwrap(), ParamValue::Bool(true));
        assert_eq!(parse_param_value("False").unwrap(), ParamValue::Bool(false));
        assert_eq!(parse_param_value("42").unwrap(), ParamValue::Integer(42));
        assert_eq!(parse_param_value("-3").unwrap(), ParamValue::Integer(-3));
        assert_eq!(
            parse_param_value("92.3e5").unwrap(),
            ParamValue::Double(92.3e5)
        );
        assert_eq!(parse_param_value("1e5").unwrap(), ParamValue::Double(1e5));
        assert_eq!(parse_param_value("0.5").unwrap(), ParamValue::Double(0.5));
        assert!(matches!(parse_param_value(".nan").unwrap(), ParamValue::Double(d) if d.is_nan()));
        assert_eq!(
            parse_param_value("abc").unwrap(),
            ParamValue::String("abc".into())
        );
        assert_eq!(
            parse_param_value("'true'").unwrap(),
            ParamValue::String("true".into())
        );
        assert_eq!(
            parse_param_value("\"12\"").unwrap(),
            ParamValue::String("12".into())
        );
        assert_eq!(
            parse_param_value("inf").unwrap(),
            ParamValue::String("inf".into())
        );
        assert!(parse_param_value("[1, 2]").is_err());
    }

    #[test]
    fn params_in_order_and_validated() {
        let a = parse(&[
            "--ros-args",
            "-p",
            "load.mass:=150",
            "--param",
            "accumulator.enabled:=false",
            "-p",
            "load.mass:=120.5",
            "-p",
            "use_sim_time:=false",
        ])
        .unwrap();
        let s = a.settings("/hopper_actuator").unwrap();
        assert_eq!(s.actuator.load.mass, 120.5);
        assert!(!s.actuator.accumulator.enabled);

        // Validated as one batch: precharge above supply only with the accumulator off.
        let ok = parse(&[
            "--ros-args",
            "-p",
            "accumulator.precharge_pressure:=250e5",
            "-p",
            "accumulator.enabled:=false",
        ])
        .unwrap();
        assert!(ok.settings("/hopper_actuator").is_ok());

        for (rule, why) in [
            ("load.mass:=-1.0", "out of range"),
            ("load.mass:=heavy", "expects a double"),
            ("no.such:=1", "unknown parameter"),
            (
                "accumulator.precharge_pressure:=250e5",
                "below supply_pressure",
            ),
            ("use_sim_time:=1", "use_sim_time"),
        ] {
            let err = parse(&["--ros-args", "-p", rule])
                .unwrap()
                .settings("/hopper_actuator")
                .unwrap_err();
            assert!(err.contains(why), "{rule}: {err}");
        }
        assert!(parse(&["--ros-args", "-p", "load.mass"])
            .unwrap_err()
            .contains(":="));
    }

    #[test]
    fn params_file_for_the_resolved_node() {
        let dir = std::env::temp_dir().join(format!("hopper_ros_args_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("p.yaml");
        std::fs::write(
            &file,
            "/**:\n  ros__parameters:\n    load.mass: 100.0\n\
             /left_leg/hopper_actuator:\n  ros__parameters:\n    load:\n      viscous_friction: 500.0\n",
        )
        .unwrap();
        let f = file.to_str().unwrap();
        let a = parse(&["--ros-args", "--params-file", f, "-p", "load.mass:=110.0"]).unwrap();
        let s = a.settings("/left_leg/hopper_actuator").unwrap();
        assert_eq!(s.actuator.load.mass, 110.0); // -p after the file wins
        assert_eq!(s.actuator.load.viscous_friction, 500.0);
        let s = a.settings("/hopper_actuator").unwrap();
        assert_eq!(s.actuator.load.viscous_friction, 1000.0); // other node's section
                                                              // -p before the file: the file wins.
        let a = parse(&["--ros-args", "-p", "load.mass:=110.0", "--params-file", f]).unwrap();
        assert_eq!(
            a.settings("/hopper_actuator").unwrap().actuator.load.mass,
            100.0
        );

        let missing = parse(&["--ros-args", "--params-file", "/no/such/file.yaml"]).unwrap();
        assert!(missing
            .settings("/hopper_actuator")
            .unwrap_err()
            .contains("/no/such/file.yaml"));
        std::fs::write(
            &file,
            "hopper_actuator:\n  ros__parameters:\n    load.mass: -5.0\n",
        )
        .unwrap();
        let bad = parse(&["--ros-args", "--params-file", f]).unwrap();
        assert!(bad
            .settings("/hopper_actuator")
            .unwrap_err()
            .contains("load.mass"));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn log_levels_and_flags() {
        let a = parse(&[
            "--ros-args",
            "--log-level",
            "warn",
            "--log-level",
            "hopper_actuator:=debug",
            "--disable-rosout-logs",
            "--enable-external-lib-logs",
            "-e",
            "/enclave",
            "--log-file-name",
            "x",
        ])
        .unwrap();
        assert_eq!(
            a.log_level_for("hopper_actuator", "hopper_actuator"),
            Severity::Debug
        );
        assert_eq!(a.log_level_for("other", "other"), Severity::Warn);
        assert!(!a.rosout_logs);
        assert_eq!(a.enclave.as_deref(), Some("/enclave"));
        assert_eq!(parse(&[]).unwrap().log_level_for("x", "x"), Severity::Info);
        assert!(parse(&["--ros-args", "--log-level", "loud"])
            .unwrap_err()
            .contains("loud"));
        let err = parse(&["--ros-args", "--frobnicate"]).unwrap_err();
        assert!(err.contains("unknown ROS argument '--frobnicate'"), "{err}");
    }

    #[test]
    fn domain_id() {
        assert_eq!(domain_id_from(None).unwrap(), 0);
        assert_eq!(domain_id_from(Some("")).unwrap(), 0);
        assert_eq!(domain_id_from(Some("42")).unwrap(), 42);
        assert_eq!(domain_id_from(Some("232")).unwrap(), 232);
        assert!(domain_id_from(Some("233")).is_err());
        assert!(domain_id_from(Some("-1")).is_err());
        assert!(domain_id_from(Some("abc")).is_err());
    }
}
