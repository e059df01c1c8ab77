//! ROS 2 type descriptions and their RIHS01 type hashes (REP-2011), computed from the field
//! lists as rosidl does (`rosidl_generator_type_description`): each type becomes an
//! `IndividualTypeDescription` (its full name and fields, each with a `FieldType` of
//! `type_interfaces/msg/FieldType`'s ids), a type's full description adds every type it refers
//! to, directly or not, sorted by name, and the hash is the SHA-256 of that description as
//! compact JSON (Python's `json.dumps` with `, ` and `: ` separators, default values left
//! out), written `RIHS01_<64 hex digits>`.
//!
//! Nothing here is written per type: [`Registry::pursuit_msgs`] parses the package's own
//! `msg/*.msg` files, and a package of hand-written types (`ros_std_msgs`) adds its
//! [`RosMessage`] implementations with [`Registry::add_message`]. Checked against rosidl's
//! own output in `tests/type_hash_rosidl.rs`.

use crate::{idl, RosMessage, MESSAGE_FILES, PACKAGE};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;

/// The prefix of a REP-2011 hash string, version 1.
pub const RIHS01_PREFIX: &str = "RIHS01_";

/// `type_description_interfaces/msg/FieldType`: what one field holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldType {
    /// The `FIELD_TYPE_*` id: a base id, plus 48 for a fixed array, 96 for a bounded and
    /// 144 for an unbounded sequence.
    pub type_id: u8,
    /// A fixed array's size or a bounded sequence's bound, else 0.
    pub capacity: u64,
    /// A bounded string's bound, else 0.
    pub string_capacity: u64,
    /// `pkg/msg/Type` of a nested type, else empty.
    pub nested_type_name: String,
}

/// `type_description_interfaces/msg/Field`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDescription {
    pub name: String,
    pub field_type: FieldType,
    /// The default as rosidl writes it (`1.0`), or empty. Not part of the hash.
    pub default_value: String,
}

/// `type_description_interfaces/msg/IndividualTypeDescription`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IndividualType {
    /// `pkg/msg/Type`.
    pub type_name: String,
    pub fields: Vec<FieldDescription>,
}

/// `type_description_interfaces/msg/TypeDescription`: a type and every type it refers to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TypeDescription {
    pub type_description: IndividualType,
    /// Sorted by type name.
    pub referenced_type_descriptions: Vec<IndividualType>,
}

const NESTED: u8 = 1;
const ARRAY: u8 = 48;
const BOUNDED_SEQUENCE: u8 = 96;
const UNBOUNDED_SEQUENCE: u8 = 144;

/// The `FIELD_TYPE_*` id of a `.msg` primitive, after rosidl's `.msg` to IDL mapping
/// (`byte` is an octet, `char` a uint8, `float32` a float).
fn primitive_id(ros_type: &str) -> Option<u8> {
    Some(match ros_type {
        "int8" => 2,
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

fn number(text: &str, what: &str) -> Result<u64, String> {
    text.trim()
        .parse()
        .map_err(|_| format!("`{what}`: bad bound `{text}`"))
}

/// The field type of a `.msg` type as written (`uint8`, `string<=10`, `GridCell[]`,
/// `geometry_msgs/Point[<=3]`, `float64[9]`), a nested type without a package being of
/// `package`.
pub fn field_type(package: &str, written: &str) -> Result<FieldType, String> {
    let (base, offset, capacity) = match written.split_once('[') {
        None => (written, 0, 0),
        Some((base, rest)) => {
            let inner = rest
                .strip_suffix(']')
                .ok_or_else(|| format!("`{written}`: unclosed array"))?;
            if inner.is_empty() {
                (base, UNBOUNDED_SEQUENCE, 0)
            } else if let Some(bound) = inner.strip_prefix("<=") {
                (base, BOUNDED_SEQUENCE, number(bound, written)?)
            } else {
                (base, ARRAY, number(inner, written)?)
            }
        }
    };
    let (base, string_capacity) = match base.split_once("<=") {
        Some((s, bound)) if s == "string" || s == "wstring" => (s, number(bound, written)?),
        Some(_) => return Err(format!("`{written}`: only strings have a bound")),
        None => (base, 0),
    };
    let (id, nested_type_name) = match primitive_id(base) {
        Some(id) if string_capacity > 0 => (id + 4, String::new()), // BOUNDED_(W)STRING
        Some(id) => (id, String::new()),
        None => (NESTED, nested_name(package, base)?),
    };
    Ok(FieldType {
        type_id: id + offset,
        capacity,
        string_capacity,
        nested_type_name,
    })
}

/// `pkg/msg/Type` of a nested type written `Type`, `pkg/Type` or `pkg/msg/Type`.
fn nested_name(package: &str, written: &str) -> Result<String, String> {
    let ok = |s: &str| {
        !s.is_empty()
            && s.starts_with(|c: char| c.is_ascii_alphabetic())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    let parts: Vec<&str> = written.split('/').collect();
    match parts.as_slice() {
        [t] if ok(t) => Ok(format!("{package}/msg/{t}")),
        [p, t] if ok(p) && ok(t) => Ok(format!("{p}/msg/{t}")),
        [p, "msg", t] if ok(p) && ok(t) => Ok(format!("{p}/msg/{t}")),
        _ => Err(format!("`{written}` is not a type name")),
    }
}

impl IndividualType {
    /// A type of `package` named `name` with `fields` as `(name, written type)` and the given
    /// defaults `(field, value)`.
    pub fn new(
        package: &str,
        name: &str,
        fields: &[(&str, &str)],
        defaults: &[(&str, &str)],
    ) -> Result<Self, String> {
        let type_name = format!("{package}/msg/{name}");
        let fields = fields
            .iter()
            .map(|(field, written)| {
                Ok(FieldDescription {
                    name: field.to_string(),
                    field_type: field_type(package, written)
                        .map_err(|e| format!("{type_name}.{field}: {e}"))?,
                    default_value: defaults
                        .iter()
                        .find(|(f, _)| f == field)
                        .map(|(_, v)| v.to_string())
                        .unwrap_or_default(),
                })
            })
            .collect::<Result<_, String>>()?;
        Ok(Self { type_name, fields })
    }

    /// The description of a [`RosMessage`] type on its own.
    pub fn of<M: RosMessage>() -> Self {
        Self::new(M::PACKAGE, M::TYPE_NAME, M::FIELDS, M::DEFAULTS)
            .unwrap_or_else(|e| panic!("{}: {e}", M::ros_type_name()))
    }

    fn nested(&self) -> impl Iterator<Item = &str> {
        self.fields
            .iter()
            .map(|f| f.field_type.nested_type_name.as_str())
            .filter(|n| !n.is_empty())
    }

    fn json(&self, with_defaults: bool, out: &mut String) {
        out.push_str("{\"type_name\": ");
        json_string(&self.type_name, out);
        out.push_str(", \"fields\": [");
        for (i, f) in self.fields.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            out.push_str("{\"name\": ");
            json_string(&f.name, out);
            let t = &f.field_type;
            let _ = write!(
                out,
                ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \
                 \"nested_type_name\": ",
                t.type_id, t.capacity, t.string_capacity
            );
            json_string(&t.nested_type_name, out);
            out.push('}');
            if with_defaults {
                out.push_str(", \"default_value\": ");
                json_string(&f.default_value, out);
            }
            out.push('}');
        }
        out.push_str("]}");
    }
}

/// A JSON string as Python's `json.dumps(ensure_ascii=True)` writes it.
fn json_string(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{8}' => out.push_str("\\b"),
            '\u{c}' => out.push_str("\\f"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => {
                let mut units = [0u16; 2];
                for u in c.encode_utf16(&mut units) {
                    let _ = write!(out, "\\u{u:04x}");
                }
            }
        }
    }
    out.push('"');
}

impl TypeDescription {
    /// The description as rosidl hashes it: default values left out, compact JSON.
    pub fn hashable_json(&self) -> String {
        self.json(false)
    }

    /// The description as rosidl writes it in `type_description_msg` (with default values),
    /// in the same compact form.
    pub fn json(&self, with_defaults: bool) -> String {
        let mut out = String::from("{\"type_description\": ");
        self.type_description.json(with_defaults, &mut out);
        out.push_str(", \"referenced_type_descriptions\": [");
        for (i, t) in self.referenced_type_descriptions.iter().enumerate() {
            if i > 0 {
                out.push_str(", ");
            }
            t.json(with_defaults, &mut out);
        }
        out.push_str("]}");
        out
    }

    /// `RIHS01_<sha256 of the hashable JSON>`.
    pub fn rihs01(&self) -> String {
        let digest = Sha256::digest(self.hashable_json().as_bytes());
        let mut s = String::from(RIHS01_PREFIX);
        for b in digest {
            let _ = write!(s, "{b:02x}");
        }
        s
    }
}

/// Individual descriptions by type name, from which full descriptions and hashes follow.
#[derive(Debug, Clone, Default)]
pub struct Registry {
    types: BTreeMap<String, IndividualType>,
}

impl Registry {
    pub fn new() -> Self {
        Self::default()
    }

    /// Every message of `pursuit_msgs`, from its `.msg` files, and the standard types they
    /// contain.
    pub fn pursuit_msgs() -> Self {
        let mut r = Self::new();
        for (name, text) in MESSAGE_FILES {
            let spec = idl::parse(name, text).unwrap_or_else(|e| panic!("msg/{name}.msg: {e}"));
            let fields: Vec<(String, String)> = spec
                .fields
                .iter()
                .map(|f| {
                    let array = if f.is_array { "[]" } else { "" };
                    (f.name.clone(), format!("{}{array}", f.ros_type))
                })
                .collect();
            let fields: Vec<(&str, &str)> = fields
                .iter()
                .map(|(n, t)| (n.as_str(), t.as_str()))
                .collect();
            r.add(
                IndividualType::new(PACKAGE, name, &fields, &[])
                    .unwrap_or_else(|e| panic!("msg/{name}.msg: {e}")),
            );
        }
        // The standard types the messages contain (`WorldState`'s header).
        r.add_message::<crate::std_msgs::Header>()
            .add_message::<crate::builtin_interfaces::Time>();
        r
    }

    pub fn add(&mut self, t: IndividualType) -> &mut Self {
        self.types.insert(t.type_name.clone(), t);
        self
    }

    pub fn add_message<M: RosMessage>(&mut self) -> &mut Self {
        self.add(IndividualType::of::<M>())
    }

    /// Adds every type of `other`.
    pub fn extend(&mut self, other: &Registry) -> &mut Self {
        for t in other.types.values() {
            self.add(t.clone());
        }
        self
    }

    /// The type names known, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.types.keys().map(String::as_str)
    }

    pub fn get(&self, type_name: &str) -> Option<&IndividualType> {
        self.types.get(type_name)
    }

    /// The full description of `type_name` (`pkg/msg/Type`): the type and, sorted by name,
    /// every type it refers to. An error names a type that is not known.
    pub fn describe(&self, type_name: &str) -> Result<TypeDescription, String> {
        let top = self
            .get(type_name)
            .ok_or_else(|| format!("unknown type {type_name}"))?;
        let mut seen = BTreeSet::new();
        let mut queue: Vec<&str> = top.nested().collect();
        while let Some(name) = queue.pop() {
            if seen.insert(name.to_string()) {
                let t = self
                    .get(name)
                    .ok_or_else(|| format!("{type_name} refers to unknown type {name}"))?;
                queue.extend(t.nested());
            }
        }
        Ok(TypeDescription {
            type_description: top.clone(),
            referenced_type_descriptions: seen.iter().map(|n| self.types[n].clone()).collect(),
        })
    }

    /// The RIHS01 hash of `type_name`.
    pub fn hash(&self, type_name: &str) -> Result<String, String> {
        Ok(self.describe(type_name)?.rihs01())
    }

    /// Every known type with its hash, sorted by name.
    pub fn hashes(&self) -> Result<Vec<(String, String)>, String> {
        self.names()
            .map(|n| Ok((n.to_string(), self.hash(n)?)))
            .collect()
    }
}

/// The RIHS01 hash of a `pursuit_msgs` type, by its `.msg` file.
pub fn pursuit_hash<M: RosMessage>() -> String {
    Registry::pursuit_msgs()
        .hash(&M::ros_type_name())
        .unwrap_or_else(|e| panic!("{e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ft(id: u8, cap: u64, scap: u64, nested: &str) -> FieldType {
        FieldType {
            type_id: id,
            capacity: cap,
            string_capacity: scap,
            nested_type_name: nested.into(),
        }
    }

    #[test]
    fn field_types_follow_rosidl_ids() {
        let f = |w| field_type("pkg", w).unwrap();
        assert_eq!(f("uint64"), ft(9, 0, 0, ""));
        assert_eq!(f("char"), ft(3, 0, 0, ""));
        assert_eq!(f("byte"), ft(16, 0, 0, ""));
        assert_eq!(f("bool"), ft(15, 0, 0, ""));
        assert_eq!(f("float32"), ft(10, 0, 0, ""));
        assert_eq!(f("string"), ft(17, 0, 0, ""));
        assert_eq!(f("string<=255"), ft(21, 0, 255, ""));
        assert_eq!(f("wstring<=3"), ft(22, 0, 3, ""));
        assert_eq!(f("uint8[]"), ft(147, 0, 0, ""));
        assert_eq!(f("float64[9]"), ft(59, 9, 0, ""));
        assert_eq!(f("int32[<=4]"), ft(102, 4, 0, ""));
        assert_eq!(f("string<=8[<=2]"), ft(117, 2, 8, ""));
        assert_eq!(f("GridCell"), ft(1, 0, 0, "pkg/msg/GridCell"));
        assert_eq!(f("GridCell[]"), ft(145, 0, 0, "pkg/msg/GridCell"));
        assert_eq!(
            f("geometry_msgs/Point[3]"),
            ft(49, 3, 0, "geometry_msgs/msg/Point")
        );
        assert!(field_type("pkg", "int32<=3").is_err());
        assert!(field_type("pkg", "a/b/c/d").is_err());
        assert!(field_type("pkg", "uint8[x]").is_err());
    }

    #[test]
    fn json_is_pythons_compact_form() {
        let t =
            IndividualType::new("p", "A", &[("x", "int32"), ("b", "B[]")], &[("x", "3")]).unwrap();
        let b = IndividualType::new("p", "B", &[("s", "string")], &[]).unwrap();
        let mut r = Registry::new();
        r.add(t).add(b);
        let d = r.describe("p/msg/A").unwrap();
        assert_eq!(
            d.hashable_json(),
            "{\"type_description\": {\"type_name\": \"p/msg/A\", \"fields\": [{\"name\": \"x\", \
             \"type\": {\"type_id\": 6, \"capacity\": 0, \"string_capacity\": 0, \
             \"nested_type_name\": \"\"}}, {\"name\": \"b\", \"type\": {\"type_id\": 145, \
             \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"p/msg/B\"}}]}, \
             \"referenced_type_descriptions\": [{\"type_name\": \"p/msg/B\", \"fields\": \
             [{\"name\": \"s\", \"type\": {\"type_id\": 17, \"capacity\": 0, \
             \"string_capacity\": 0, \"nested_type_name\": \"\"}}]}]}"
        );
        assert!(d.json(true).contains("\"default_value\": \"3\""));
        let mut s = String::new();
        json_string("é\"\n", &mut s);
        assert_eq!(s, "\"\\u00e9\\\"\\n\"");
        assert!(r.describe("p/msg/C").is_err());
    }

    #[test]
    fn references_are_transitive_sorted_and_once() {
        let r = Registry::pursuit_msgs();
        let d = r.describe("pursuit_msgs/msg/WorldState").unwrap();
        let names: Vec<&str> = d
            .referenced_type_descriptions
            .iter()
            .map(|t| t.type_name.as_str())
            .collect();
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(names, sorted);
        assert!(names.contains(&"pursuit_msgs/msg/GridCell"));
        let h = r.hash("pursuit_msgs/msg/WorldState").unwrap();
        assert!(h.starts_with(RIHS01_PREFIX) && h.len() == 7 + 64, "{h}");
    }

    #[test]
    fn every_message_file_has_a_hash() {
        let r = Registry::pursuit_msgs();
        // And the header and its time.
        assert_eq!(r.names().count(), MESSAGE_FILES.len() + 2);
        for (name, hash) in r.hashes().unwrap() {
            assert!(hash.starts_with(RIHS01_PREFIX), "{name}");
        }
    }
}
