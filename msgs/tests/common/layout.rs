//! The CDR (XCDR1, as ROS 2 uses it) layout of a message computed from its `.msg` spec and a
//! JSON view of its value, independently of serde and of rosidl: which body bytes carry data
//! and which are alignment padding.
//!
//! Two uses: it checks that cdr-encoding lays the generated structs out as the `.msg` files
//! say, and it tells the rclpy comparison which bytes to ignore, because rmw_fastrtps leaves
//! padding bytes uninitialised (they are not zero, and not meaningful).

use std::collections::BTreeMap;

use pursuit_msgs::idl::MsgSpec;
use serde_json::Value;

/// Per body byte (after the 4-byte encapsulation header): `true` for data, `false` for padding.
pub type Mask = Vec<bool>;

/// Size (= alignment) of a fixed-size primitive; `None` for strings and nested messages.
fn primitive_size(ros_type: &str) -> Option<usize> {
    Some(match ros_type {
        "bool" | "byte" | "char" | "uint8" | "int8" => 1,
        "int16" | "uint16" => 2,
        "int32" | "uint32" | "float32" => 4,
        "int64" | "uint64" | "float64" => 8,
        _ => return None,
    })
}

struct Walker<'a> {
    specs: &'a BTreeMap<String, MsgSpec>,
    mask: Mask,
}

impl Walker<'_> {
    /// Alignment is relative to the start of the body, where the header ends.
    fn data(&mut self, size: usize) {
        while !self.mask.len().is_multiple_of(size) {
            self.mask.push(false);
        }
        self.mask.extend(std::iter::repeat_n(true, size));
    }

    fn message(&mut self, name: &str, value: &Value) -> Result<(), String> {
        let spec = self
            .specs
            .get(name)
            .ok_or_else(|| format!("unknown message type {name}"))?;
        let object = value
            .as_object()
            .ok_or_else(|| format!("{name}: expected an object"))?;
        if object.len() != spec.fields.len() {
            return Err(format!(
                "{name}: {} keys for {} fields",
                object.len(),
                spec.fields.len()
            ));
        }
        for field in &spec.fields {
            let v = object
                .get(&field.name)
                .ok_or_else(|| format!("{name}: no value for field {}", field.name))?;
            if field.is_array {
                let items = v
                    .as_array()
                    .ok_or_else(|| format!("{name}.{}: expected an array", field.name))?;
                self.data(4); // sequence length
                for item in items {
                    self.single(&field.ros_type, item)
                        .map_err(|e| format!("{name}.{}[]: {e}", field.name))?;
                }
            } else {
                self.single(&field.ros_type, v)
                    .map_err(|e| format!("{name}.{}: {e}", field.name))?;
            }
        }
        Ok(())
    }

    fn single(&mut self, ros_type: &str, value: &Value) -> Result<(), String> {
        if let Some(size) = primitive_size(ros_type) {
            self.data(size);
            Ok(())
        } else if ros_type == "string" {
            let s = value.as_str().ok_or("expected a string")?;
            self.data(4); // length, counting the terminating NUL
            self.mask.extend(std::iter::repeat_n(true, s.len() + 1));
            Ok(())
        } else {
            self.message(ros_type, value)
        }
    }
}

/// The layout of message `name` holding `value` (the value as serde_json sees it).
pub fn layout(
    specs: &BTreeMap<String, MsgSpec>,
    name: &str,
    value: &Value,
) -> Result<Mask, String> {
    let mut w = Walker {
        specs,
        mask: Vec::new(),
    };
    w.message(name, value)?;
    Ok(w.mask)
}
