//! The ROS 2 environment variables that decide where a node's DDS traffic goes. ros2-client
//! reads none of them (it always joins domain 0 on every interface), so a node that ignored
//! them would silently talk to the wrong peers or leave the machine.

use std::net::{IpAddr, Ipv4Addr};

/// Largest domain id ROS 2 allows (the RTPS port formula overflows above it on Linux).
pub const MAX_DOMAIN_ID: u16 = 232;

/// A variable with a value the nodes cannot use. One line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("environment variable {name}={value:?}: {why}")]
pub struct EnvError {
    pub name: &'static str,
    pub value: String,
    pub why: String,
}

/// Where this process's DDS participant lives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DdsEnv {
    pub domain_id: u16,
    /// Restrict discovery and data to loopback.
    pub localhost_only: bool,
    /// Things worth a warning once logging is up (unsupported variables that are set).
    pub notes: Vec<String>,
    /// The enclave of a secured participant (`crate::security`), `None` for an unsecured one.
    pub security: Option<crate::security::Enclave>,
}

impl DdsEnv {
    /// Reads the process environment.
    pub fn from_env() -> Result<Self, EnvError> {
        Self::from_lookup(|name| std::env::var(name).ok())
    }

    /// Reads through `get` (tests pass a map).
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<Self, EnvError> {
        let mut notes = Vec::new();
        let domain_id = match get("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) if v.trim().is_empty() => 0,
            Some(v) => match v.trim().parse::<u16>() {
                Ok(id) if id <= MAX_DOMAIN_ID => id,
                _ => {
                    return Err(EnvError {
                        name: "ROS_DOMAIN_ID",
                        value: v,
                        why: format!("must be an integer in 0..={MAX_DOMAIN_ID}"),
                    })
                }
            },
        };
        // ROS_LOCALHOST_ONLY (Humble and older) means "1" or nothing; ROS_AUTOMATIC_DISCOVERY_RANGE
        // (Iron and newer) names the range.
        let mut localhost_only = get("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1");
        if let Some(v) = get("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            match v.trim().to_ascii_uppercase().as_str() {
                "" | "SUBNET" | "SYSTEM_DEFAULT" => {}
                "LOCALHOST" => localhost_only = true,
                "OFF" => {
                    localhost_only = true;
                    notes.push(
                        "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF is treated as LOCALHOST: \
                         RustDDS cannot turn discovery off"
                            .into(),
                    );
                }
                _ => {
                    return Err(EnvError {
                        name: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                        value: v,
                        why: "must be SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT".into(),
                    })
                }
            }
        }
        if get("ROS_STATIC_PEERS").is_some_and(|v| !v.trim().is_empty()) {
            notes.push("ROS_STATIC_PEERS is set but not supported; it is ignored".into());
        }
        Ok(Self {
            domain_id,
            localhost_only,
            notes,
            security: None,
        })
    }

    /// The interfaces the participant may use, `None` for all.
    pub fn only_networks(&self) -> Option<Vec<IpAddr>> {
        self.localhost_only
            .then(|| vec![IpAddr::V4(Ipv4Addr::LOCALHOST)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(vars: &[(&str, &str)]) -> Result<DdsEnv, EnvError> {
        let map: HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        DdsEnv::from_lookup(|k| map.get(k).cloned())
    }

    #[test]
    fn defaults_to_domain_0_on_every_interface() {
        let e = env(&[]).unwrap();
        assert_eq!(e.domain_id, 0);
        assert!(!e.localhost_only);
        assert_eq!(e.only_networks(), None);
    }

    #[test]
    fn domain_id_range_is_checked() {
        assert_eq!(env(&[("ROS_DOMAIN_ID", "42")]).unwrap().domain_id, 42);
        assert_eq!(env(&[("ROS_DOMAIN_ID", " 232 ")]).unwrap().domain_id, 232);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
        for bad in ["233", "-1", "abc", "1.5", "70000"] {
            let e = env(&[("ROS_DOMAIN_ID", bad)]).unwrap_err();
            assert_eq!(e.name, "ROS_DOMAIN_ID");
            assert!(e.to_string().contains("0..=232"), "{e}");
        }
    }

    #[test]
    fn localhost_only_from_either_variable() {
        assert!(env(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap().localhost_only);
        assert!(!env(&[("ROS_LOCALHOST_ONLY", "0")]).unwrap().localhost_only);
        let e = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost")]).unwrap();
        assert!(e.localhost_only);
        assert_eq!(
            e.only_networks(),
            Some(vec![IpAddr::V4(Ipv4Addr::LOCALHOST)])
        );
        assert!(
            !env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")])
                .unwrap()
                .localhost_only
        );
        let off = env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]).unwrap();
        assert!(off.localhost_only);
        assert_eq!(off.notes.len(), 1);
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "everywhere")]).is_err());
    }
}
