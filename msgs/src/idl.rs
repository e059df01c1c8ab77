//! A parser for the subset of the ROS 2 `.msg` language this package uses (primitive fields,
//! unbounded arrays, nested messages of this package and the standard ones it defines
//! (`std_msgs/Header`), integer constants, `#` comments), and the
//! Rust code it stands for. Shared by `build.rs` (code generation) and the drift tests.

/// One field of a message, in declaration order (which is also the CDR wire order).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    pub name: String,
    /// The ROS type as written, without the array suffix: `uint64`, `GridCell`.
    pub ros_type: String,
    pub is_array: bool,
    pub doc: String,
}

/// A constant such as `uint8 ROLE_PURSUER=0`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Constant {
    pub name: String,
    pub ros_type: String,
    pub value: String,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MsgSpec {
    pub name: String,
    pub doc: String,
    pub fields: Vec<Field>,
    pub constants: Vec<Constant>,
}

/// The Rust type a ROS primitive maps to, or `None` for a nested message type.
pub fn rust_primitive(ros_type: &str) -> Option<&'static str> {
    Some(match ros_type {
        "bool" => "bool",
        "byte" | "uint8" | "char" => "u8",
        "int8" => "i8",
        "int16" => "i16",
        "uint16" => "u16",
        "int32" => "i32",
        "uint32" => "u32",
        "int64" => "i64",
        "uint64" => "u64",
        "float32" => "f32",
        "float64" => "f64",
        "string" => "String",
        _ => return None,
    })
}

fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// A nested type: `Type` of this package, or `pkg/Type` of another one whose Rust type this
/// crate defines (`std_msgs/Header`: see [`rust_nested`]).
fn is_type_name(s: &str) -> bool {
    match s.split_once('/') {
        Some((pkg, ty)) => is_identifier(pkg) && is_identifier(ty),
        None => is_identifier(s),
    }
}

/// The Rust path of a nested type: a type of this package by its name, `pkg/Type` as
/// `crate::pkg::Type` (the standard types this package uses live in modules named after their
/// packages).
pub fn rust_nested(ros_type: &str) -> String {
    match ros_type.split_once('/') {
        Some((pkg, ty)) => format!("crate::{pkg}::{ty}"),
        None => ros_type.to_string(),
    }
}

/// Parses one `.msg` file. Errors name the line.
pub fn parse(name: &str, text: &str) -> Result<MsgSpec, String> {
    let mut spec = MsgSpec {
        name: name.to_string(),
        doc: String::new(),
        fields: Vec::new(),
        constants: Vec::new(),
    };
    let mut pending_doc = String::new();
    let mut seen_decl = false;
    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let line = raw.trim();
        if let Some(comment) = line.strip_prefix('#') {
            pending_doc.push_str(comment.trim());
            pending_doc.push('\n');
            continue;
        }
        if line.is_empty() {
            if !seen_decl && spec.doc.is_empty() {
                spec.doc = std::mem::take(&mut pending_doc);
            }
            continue;
        }
        let code = line.split('#').next().unwrap_or("").trim();
        let (ty, rest) = code
            .split_once(char::is_whitespace)
            .ok_or_else(|| format!("line {line_no}: expected `type name`"))?;
        let rest = rest.trim();
        if !seen_decl && spec.doc.is_empty() && spec.fields.is_empty() && spec.constants.is_empty()
        {
            // A comment block directly above the first declaration documents the message.
            spec.doc = std::mem::take(&mut pending_doc);
        }
        seen_decl = true;
        if let Some((cname, value)) = rest.split_once('=') {
            let cname = cname.trim();
            if !is_identifier(cname) || rust_primitive(ty).is_none() {
                return Err(format!("line {line_no}: bad constant `{code}`"));
            }
            spec.constants.push(Constant {
                name: cname.to_string(),
                ros_type: ty.to_string(),
                value: value.trim().to_string(),
            });
        } else {
            if !is_identifier(rest) {
                return Err(format!("line {line_no}: bad field name `{rest}`"));
            }
            let (base, is_array) = match ty.strip_suffix("[]") {
                Some(b) => (b, true),
                None => (ty, false),
            };
            if base.contains('[') || base.contains('<') {
                return Err(format!(
                    "line {line_no}: only unbounded arrays are supported"
                ));
            }
            if rust_primitive(base).is_none() && !is_type_name(base) {
                return Err(format!("line {line_no}: unsupported type `{base}`"));
            }
            spec.fields.push(Field {
                name: rest.to_string(),
                ros_type: base.to_string(),
                is_array,
                doc: std::mem::take(&mut pending_doc),
            });
        }
    }
    Ok(spec)
}

fn doc_lines(doc: &str, indent: &str) -> String {
    doc.lines()
        .map(|l| format!("{indent}/// {l}\n").replace("/// \n", "///\n"))
        .collect()
}

/// The Rust source for one message: a serde struct whose field order is the `.msg` order (the
/// CDR layout), its constants, and its ROS type name.
pub fn rust_source(spec: &MsgSpec) -> String {
    let mut s = String::new();
    s.push_str(&doc_lines(&spec.doc, ""));
    s.push_str(&format!(
        "///\n/// ROS 2 type `pursuit_msgs/msg/{}`, generated from `msg/{}.msg`.\n",
        spec.name, spec.name
    ));
    // Messages made of integers only (GridCell) are plain values: Copy, Eq and Hash.
    let plain = spec.fields.iter().all(|f| {
        !f.is_array
            && rust_primitive(&f.ros_type).is_some_and(|t| t.starts_with('i') || t.starts_with('u'))
    });
    let extra = if plain { "Copy, Eq, Hash, " } else { "" };
    s.push_str(&format!(
        "#[derive(Debug, Clone, {extra}PartialEq, Default, serde::Serialize, serde::Deserialize)]\n"
    ));
    // Generated values of every type for the fuzz tests (`--features arbitrary`).
    s.push_str("#[cfg_attr(feature = \"arbitrary\", derive(arbitrary::Arbitrary))]\n");
    s.push_str(&format!("pub struct {} {{\n", spec.name));
    for f in &spec.fields {
        s.push_str(&doc_lines(&f.doc, "    "));
        let base = rust_primitive(&f.ros_type)
            .map(str::to_string)
            .unwrap_or_else(|| rust_nested(&f.ros_type));
        let ty = if f.is_array {
            format!("Vec<{base}>")
        } else {
            base
        };
        s.push_str(&format!("    pub {}: {},\n", f.name, ty));
    }
    s.push_str("}\n\n");
    s.push_str(&format!("impl {} {{\n", spec.name));
    for c in &spec.constants {
        s.push_str(&format!(
            "    pub const {}: {} = {};\n",
            c.name,
            rust_primitive(&c.ros_type).unwrap(),
            c.value
        ));
    }
    s.push_str("}\n\n");
    s.push_str(&format!(
        "impl crate::RosMessage for {} {{\n    const TYPE_NAME: &'static str = \"{}\";\n    const FIELDS: &'static [(&'static str, &'static str)] = &[{}];\n}}\n\n",
        spec.name,
        spec.name,
        spec.fields
            .iter()
            .map(|f| format!("(\"{}\", \"{}{}\")", f.name, f.ros_type, if f.is_array { "[]" } else { "" }))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    s
}
