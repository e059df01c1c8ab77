//! The six `rcl_interfaces` parameter services of a node (`get_parameters`,
//! `get_parameter_types`, `set_parameters`, `set_parameters_atomically`, `list_parameters`,
//! `describe_parameters`), served here rather than by ros2-client's spinner: ros2-client
//! 0.12.1 describes every parameter as "(description missing, not implemented)" and
//! `read_only: false` and declares parameters without a descriptor (docs/UPSTREAM.md), while
//! these nodes describe each parameter and declare them all read-only.
//!
//! The answers follow rclcpp: values and types by name (an unknown name has no value, type
//! NOT_SET), every set refused with a reason naming the parameter, listing by prefixes and
//! depth, descriptions only when every requested name is declared.

use crate::params::ParamTable;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::ParameterValue;

/// One node's parameters, as the services answer about them.
#[derive(Debug, Clone)]
pub struct ParamAnswers {
    table: ParamTable,
}

fn ptype(v: &ParameterValue) -> u8 {
    ParameterValue::to_parameter_type_raw(v)
}

impl ParamAnswers {
    pub fn new(table: ParamTable) -> Self {
        Self { table }
    }

    pub fn get(&self, r: &GetParametersRequest) -> GetParametersResponse {
        GetParametersResponse {
            values: r
                .names
                .iter()
                .map(|n| {
                    raw::ParameterValue::from(
                        self.table.get(n).cloned().unwrap_or(ParameterValue::NotSet),
                    )
                })
                .collect(),
        }
    }

    pub fn types(&self, r: &GetParameterTypesRequest) -> GetParameterTypesResponse {
        GetParameterTypesResponse {
            values: r
                .names
                .iter()
                .map(|n| self.table.get(n).map_or(raw::ParameterType::NOT_SET, ptype))
                .collect(),
        }
    }

    /// Why `p` cannot be set (always: the declared ones are read-only).
    fn refusal(&self, p: &raw::Parameter) -> raw::SetParametersResult {
        let name = &p.name;
        let reason = if self.table.read_only(name) {
            format!(
                "parameter '{name}' cannot be set because it is read-only: it is fixed for the \
                 episode; restart the node with --ros-args -p {name}:=VALUE"
            )
        } else {
            format!("parameter '{name}' cannot be set because it was not declared")
        };
        raw::SetParametersResult {
            successful: false,
            reason,
        }
    }

    pub fn set(&self, r: &SetParametersRequest) -> SetParametersResponse {
        SetParametersResponse {
            results: r.parameter.iter().map(|p| self.refusal(p)).collect(),
        }
    }

    pub fn set_atomically(&self, r: &SetParametersRequest) -> SetParametersAtomicallyResponse {
        let result = match r.parameter.first() {
            Some(p) => self.refusal(p),
            None => raw::SetParametersResult {
                successful: true,
                reason: String::new(),
            },
        };
        SetParametersAtomicallyResponse { result }
    }

    /// rclcpp's listing: with no prefixes, the names with fewer than `depth` dots (0: all);
    /// else the names equal to a prefix or under `prefix.` within `depth` more levels. The
    /// prefixes returned are the listed names' namespaces (up to their last dot).
    pub fn list(&self, r: &ListParametersRequest) -> ListParametersResponse {
        let dots = |s: &str| s.matches('.').count() as u64;
        let within = |s: &str| r.depth == 0 || dots(s) < r.depth;
        let mut result = ListParametersResult {
            names: Vec::new(),
            prefixes: Vec::new(),
        };
        for (name, _) in self.table.entries() {
            let listed = if r.prefixes.is_empty() {
                within(name)
            } else {
                r.prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|rest| rest.strip_prefix('.'))
                            .is_some_and(within)
                })
            };
            if !listed {
                continue;
            }
            result.names.push(name.clone());
            if let Some((prefix, _)) = name.rsplit_once('.') {
                if !result.prefixes.iter().any(|p| p == prefix) {
                    result.prefixes.push(prefix.to_string());
                }
            }
        }
        ListParametersResponse { result }
    }

    pub fn describe(&self, r: &DescribeParametersRequest) -> DescribeParametersResponse {
        if r.names.iter().any(|n| !self.table.contains(n)) {
            return DescribeParametersResponse { values: Vec::new() };
        }
        let values = r
            .names
            .iter()
            .map(|n| raw::ParameterDescriptor {
                name: n.clone(),
                r#type: self.table.get(n).map_or(raw::ParameterType::NOT_SET, ptype),
                description: self.table.description(n).to_string(),
                additional_constraints: String::new(),
                read_only: self.table.read_only(n),
                dynamic_typing: false,
                floating_point_range: Vec::new(),
                integer_range: Vec::new(),
            })
            .collect();
        DescribeParametersResponse { values }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answers() -> ParamAnswers {
        let mut t = ParamTable::new();
        t.int("seed", 3)
            .string("case", "AGR")
            .int("world.width", 30)
            .int("pursuer.qlearning.max_sweeps", 5)
            .describe("seed", "The seed.")
            .describe("world.width", "Width.");
        ParamAnswers::new(t)
    }

    #[test]
    fn describes_with_descriptions_and_read_only() {
        let a = answers();
        let d = a.describe(&DescribeParametersRequest {
            names: vec!["seed".into(), "case".into()],
        });
        assert_eq!(d.values.len(), 2);
        assert_eq!(d.values[0].description, "The seed.");
        assert_eq!(d.values[0].r#type, raw::ParameterType::INTEGER);
        assert!(d.values[0].read_only && d.values[1].read_only);
        assert_eq!(d.values[1].r#type, raw::ParameterType::STRING);
        let unknown = a.describe(&DescribeParametersRequest {
            names: vec!["seed".into(), "nope".into()],
        });
        assert!(unknown.values.is_empty());
    }

    #[test]
    fn sets_are_refused_with_the_reason() {
        let a = answers();
        let r = a.set(&SetParametersRequest {
            parameter: vec![
                raw::Parameter {
                    name: "seed".into(),
                    value: ParameterValue::Integer(4).into(),
                },
                raw::Parameter {
                    name: "nope".into(),
                    value: ParameterValue::Integer(4).into(),
                },
            ],
        });
        assert!(r.results.iter().all(|r| !r.successful));
        assert!(r.results[0].reason.contains("read-only") && r.results[0].reason.contains("fixed"));
        assert!(r.results[1].reason.contains("not declared"));
    }

    #[test]
    fn gets_values_and_types() {
        let a = answers();
        let g = a.get(&GetParametersRequest {
            names: vec!["case".into(), "nope".into()],
        });
        assert_eq!(
            g.values
                .into_iter()
                .map(ParameterValue::from)
                .collect::<Vec<_>>(),
            [ParameterValue::String("AGR".into()), ParameterValue::NotSet]
        );
        let t = a.types(&GetParameterTypesRequest {
            names: vec!["world.width".into(), "nope".into()],
        });
        assert_eq!(
            t.values,
            [raw::ParameterType::INTEGER, raw::ParameterType::NOT_SET]
        );
    }

    #[test]
    fn lists_like_rclcpp() {
        let a = answers();
        let all = a.list(&ListParametersRequest {
            prefixes: vec![],
            depth: 0,
        });
        assert_eq!(all.result.names.len(), 4);
        assert_eq!(all.result.prefixes, ["world", "pursuer.qlearning"]);
        let top = a.list(&ListParametersRequest {
            prefixes: vec![],
            depth: 1,
        });
        assert_eq!(top.result.names, ["seed", "case"]);
        let under = a.list(&ListParametersRequest {
            prefixes: vec!["pursuer".into()],
            depth: 0,
        });
        assert_eq!(under.result.names, ["pursuer.qlearning.max_sweeps"]);
        let shallow = a.list(&ListParametersRequest {
            prefixes: vec!["pursuer".into()],
            depth: 1,
        });
        assert!(shallow.result.names.is_empty());
    }
}
