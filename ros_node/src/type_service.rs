//! The nodes' type descriptions: every message type they use with its RIHS01 hash (REP-2011,
//! computed from the field lists by `pursuit_msgs::type_description`), and the
//! `~/get_type_description` service rcl offers on every node
//! (`type_description_interfaces/srv/GetTypeDescription`), answered as rcl does: the type is
//! looked up by its hash among the types of the node's endpoints.
//!
//! The hashes cannot be announced the way rmw does, in each endpoint's USER_DATA
//! (`typehash=RIHS01_...;`): RustDDS 0.15.1 sends no USER_DATA (docs/UPSTREAM.md), so ROS 2
//! tools show the endpoints' hash as invalid, and this service, `world --print-type-hashes`
//! and [`registry`] are where they can be had.

use pursuit_msgs::type_description::{self, Registry};
use pursuit_msgs::MESSAGE_FILES;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::sync::{Arc, Mutex, OnceLock};

/// Every message type a node of this project can use: `pursuit_msgs` (from its `.msg` files)
/// and the standard types of `ros_std_msgs`.
pub fn registry() -> &'static Registry {
    static REGISTRY: OnceLock<Registry> = OnceLock::new();
    REGISTRY.get_or_init(|| {
        let mut r = Registry::pursuit_msgs();
        r.extend(&ros_std_msgs::registry());
        r
    })
}

/// `TYPE HASH` lines for every type of [`registry`], sorted by type name.
pub fn hash_lines() -> String {
    registry()
        .hashes()
        .unwrap_or_else(|e| panic!("{e}"))
        .into_iter()
        .map(|(name, hash)| format!("{name} {hash}\n"))
        .collect()
}

/// `type_description_interfaces/msg/FieldType`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldType {
    pub type_id: u8,
    pub capacity: u64,
    pub string_capacity: u64,
    pub nested_type_name: String,
}

/// `type_description_interfaces/msg/Field`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Field {
    pub name: String,
    pub r#type: FieldType,
    pub default_value: String,
}

/// `type_description_interfaces/msg/IndividualTypeDescription`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct IndividualTypeDescription {
    pub type_name: String,
    pub fields: Vec<Field>,
}

/// `type_description_interfaces/msg/TypeDescription`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TypeDescription {
    pub type_description: IndividualTypeDescription,
    pub referenced_type_descriptions: Vec<IndividualTypeDescription>,
}

/// `type_description_interfaces/msg/TypeSource`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TypeSource {
    pub type_name: String,
    pub encoding: String,
    pub raw_file_contents: String,
}

/// `type_description_interfaces/msg/KeyValue`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// The request of `type_description_interfaces/srv/GetTypeDescription`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GetTypeDescriptionRequest {
    pub type_name: String,
    pub type_hash: String,
    pub include_type_sources: bool,
}
impl ros2_client::Message for GetTypeDescriptionRequest {}

/// The response of `type_description_interfaces/srv/GetTypeDescription`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GetTypeDescriptionResponse {
    pub successful: bool,
    pub failure_reason: String,
    pub type_description: TypeDescription,
    pub type_sources: Vec<TypeSource>,
    pub extra_information: Vec<KeyValue>,
}
impl ros2_client::Message for GetTypeDescriptionResponse {}

fn individual(t: &type_description::IndividualType) -> IndividualTypeDescription {
    IndividualTypeDescription {
        type_name: t.type_name.clone(),
        fields: t
            .fields
            .iter()
            .map(|f| Field {
                name: f.name.clone(),
                r#type: FieldType {
                    type_id: f.field_type.type_id,
                    capacity: f.field_type.capacity,
                    string_capacity: f.field_type.string_capacity,
                    nested_type_name: f.field_type.nested_type_name.clone(),
                },
                default_value: f.default_value.clone(),
            })
            .collect(),
    }
}

impl From<&type_description::TypeDescription> for TypeDescription {
    fn from(d: &type_description::TypeDescription) -> Self {
        Self {
            type_description: individual(&d.type_description),
            referenced_type_descriptions: d
                .referenced_type_descriptions
                .iter()
                .map(individual)
                .collect(),
        }
    }
}

/// The `.msg` text of a `pursuit_msgs` type, as rosidl ships it as the type's source.
fn msg_source(type_name: &str) -> Option<TypeSource> {
    let name = type_name.strip_prefix("pursuit_msgs/msg/")?;
    MESSAGE_FILES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| TypeSource {
            type_name: type_name.to_string(),
            encoding: "msg".to_string(),
            raw_file_contents: text.to_string(),
        })
}

/// The message types of one node's endpoints, shared with its service.
#[derive(Debug, Clone, Default)]
pub struct UsedTypes(Arc<Mutex<BTreeSet<String>>>);

impl UsedTypes {
    pub fn insert(&self, type_name: String) {
        self.0.lock().unwrap().insert(type_name);
    }

    pub fn names(&self) -> Vec<String> {
        self.0.lock().unwrap().iter().cloned().collect()
    }

    /// The answer to one request, as rcl gives it: a hash that does not parse, or that is
    /// none of the node's types, is a failure with rcl's reason; sources are the `.msg` files
    /// of the type and the types it refers to, where the project has them (`pursuit_msgs`).
    pub fn answer(&self, request: &GetTypeDescriptionRequest) -> GetTypeDescriptionResponse {
        let fail = |why: &str| GetTypeDescriptionResponse {
            failure_reason: why.to_string(),
            ..Default::default()
        };
        let hash = &request.type_hash;
        let well_formed = hash.len() == 7 + 64
            && hash.starts_with(type_description::RIHS01_PREFIX)
            && hash[7..]
                .bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        if !well_formed {
            return fail("Failed to parse type hash");
        }
        let found = self.names().into_iter().find_map(|name| {
            let d = registry().describe(&name).ok()?;
            (d.rihs01() == *hash).then_some(d)
        });
        let Some(d) = found else {
            return fail("Type not currently in use by this node");
        };
        let type_sources = if request.include_type_sources {
            std::iter::once(&d.type_description)
                .chain(&d.referenced_type_descriptions)
                .filter_map(|t| msg_source(&t.type_name))
                .collect()
        } else {
            Vec::new()
        };
        GetTypeDescriptionResponse {
            successful: true,
            failure_reason: String::new(),
            type_description: TypeDescription::from(&d),
            type_sources,
            extra_information: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(hash: &str) -> GetTypeDescriptionRequest {
        GetTypeDescriptionRequest {
            type_name: String::new(),
            type_hash: hash.to_string(),
            include_type_sources: true,
        }
    }

    #[test]
    fn answers_by_hash_for_the_nodes_types_only() {
        let used = UsedTypes::default();
        used.insert("pursuit_msgs/msg/WorldState".into());
        let ws = registry().hash("pursuit_msgs/msg/WorldState").unwrap();
        let r = used.answer(&request(&ws));
        assert!(r.successful, "{r:?}");
        assert_eq!(
            r.type_description.type_description.type_name,
            "pursuit_msgs/msg/WorldState"
        );
        let sources: Vec<&str> = r
            .type_sources
            .iter()
            .map(|s| s.type_name.as_str())
            .collect();
        assert!(sources.contains(&"pursuit_msgs/msg/WorldState"));
        assert!(sources.contains(&"pursuit_msgs/msg/GridCell"));

        let mv = registry().hash("pursuit_msgs/msg/Move").unwrap();
        let r = used.answer(&request(&mv));
        assert_eq!(
            (r.successful, r.failure_reason.as_str()),
            (false, "Type not currently in use by this node")
        );
        let r = used.answer(&request("RIHS01_xyz"));
        assert_eq!(r.failure_reason, "Failed to parse type hash");
    }

    #[test]
    fn the_registry_covers_both_packages() {
        let lines = hash_lines();
        assert!(lines.contains("pursuit_msgs/msg/WorldState RIHS01_"));
        assert!(lines.contains("visualization_msgs/msg/MarkerArray RIHS01_"));
        assert_eq!(
            lines.lines().count(),
            MESSAGE_FILES.len() + ros_std_msgs::TYPE_NAMES.len()
        );
    }
}
