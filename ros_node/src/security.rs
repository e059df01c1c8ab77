//! DDS Security from ROS 2's variables (as rcl reads them): `ROS_SECURITY_ENABLE=true` turns it
//! on, `ROS_SECURITY_KEYSTORE` is the keystore, the enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE`,
//! else `--ros-args --enclave NAME`, else `/`, and its files are in
//! `KEYSTORE/enclaves/NAME/` under SROS2's names (`identity_ca.cert.pem`, `cert.pem`,
//! `key.pem`, `permissions_ca.cert.pem`, `governance.p7s`, `permissions.p7s`).
//! `ROS_SECURITY_STRATEGY=Enforce` makes a missing or incomplete enclave an error; otherwise
//! (rcl's "Permissive") the process says so and runs without security. A process has one DDS
//! participant, hence one enclave, whatever number of nodes it hosts.

use crate::env::EnvError;
use std::path::{Path, PathBuf};

/// The files an enclave must hold (SROS2's names, which RustDDS reads).
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// Whether this build can secure a participant (the `security` cargo feature).
pub const COMPILED: bool = cfg!(feature = "security");

/// The enclave a secured participant uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Enclave {
    /// Its name, `/pursuit/world`.
    pub name: String,
    /// `KEYSTORE/enclaves/pursuit/world`.
    pub dir: PathBuf,
}

/// What the security variables ask for: an enclave or none, and what is worth a warning.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SecurityEnv {
    pub enclave: Option<Enclave>,
    pub notes: Vec<String>,
}

fn err(name: &'static str, value: &str, why: impl Into<String>) -> EnvError {
    EnvError {
        name,
        value: value.to_string(),
        why: why.into(),
    }
}

impl SecurityEnv {
    /// Reads the variables through `get`; `enclave_arg` is `--ros-args --enclave`'s value;
    /// `compiled` whether this build has the security plugins.
    pub fn from_lookup(
        get: impl Fn(&str) -> Option<String>,
        enclave_arg: Option<&str>,
        compiled: bool,
    ) -> Result<Self, EnvError> {
        let mut notes = Vec::new();
        let enable = get("ROS_SECURITY_ENABLE").unwrap_or_default();
        let strategy = get("ROS_SECURITY_STRATEGY").unwrap_or_default();
        let enforce = match strategy.trim() {
            "Enforce" => true,
            "" | "Permissive" => false,
            _ => {
                return Err(err(
                    "ROS_SECURITY_STRATEGY",
                    &strategy,
                    "must be Enforce or Permissive",
                ))
            }
        };
        if enable.trim() != "true" {
            if let Some(e) = enclave_arg {
                notes.push(format!(
                    "--enclave {e} is not used: ROS_SECURITY_ENABLE is not `true`, so this \
                     process runs without DDS security"
                ));
            }
            return Ok(Self {
                enclave: None,
                notes,
            });
        }
        // Permissive: what cannot be secured runs unsecured, with a warning.
        let give_up = |e: EnvError, mut notes: Vec<String>| {
            if enforce {
                Err(e)
            } else {
                notes.push(format!(
                    "{e}; running WITHOUT DDS security (ROS_SECURITY_STRATEGY is not Enforce)"
                ));
                Ok(Self {
                    enclave: None,
                    notes,
                })
            }
        };
        if !compiled {
            return give_up(
                err(
                    "ROS_SECURITY_ENABLE",
                    &enable,
                    "this binary was built without the `security` feature",
                ),
                notes,
            );
        }
        let keystore = get("ROS_SECURITY_KEYSTORE").unwrap_or_default();
        if keystore.trim().is_empty() {
            return give_up(
                err(
                    "ROS_SECURITY_KEYSTORE",
                    &keystore,
                    "security is enabled but no keystore is given",
                ),
                notes,
            );
        }
        let (name, source) = match get("ROS_SECURITY_ENCLAVE_OVERRIDE") {
            Some(o) if !o.trim().is_empty() => (o, "ROS_SECURITY_ENCLAVE_OVERRIDE"),
            _ => (enclave_arg.unwrap_or("/").to_string(), "--enclave"),
        };
        let name = name.trim().to_string();
        if !name.starts_with('/')
            || name
                .split('/')
                .any(|part| part == ".." || part == "." || part.contains('\\'))
        {
            return Err(err(
                source,
                &name,
                "an enclave is an absolute name like /pursuit/world, without . or ..",
            ));
        }
        let dir = Path::new(keystore.trim())
            .join("enclaves")
            .join(name.trim_start_matches('/'));
        let missing: Vec<&str> = ENCLAVE_FILES
            .iter()
            .copied()
            .filter(|f| !dir.join(f).is_file())
            .collect();
        if !missing.is_empty() {
            return give_up(
                err(
                    "ROS_SECURITY_KEYSTORE",
                    &keystore,
                    format!(
                        "enclave {name}: {} lacks {}",
                        dir.display(),
                        missing.join(", ")
                    ),
                ),
                notes,
            );
        }
        Ok(Self {
            enclave: Some(Enclave { name, dir }),
            notes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn sec(vars: &[(&str, &str)], arg: Option<&str>) -> Result<SecurityEnv, EnvError> {
        let map: HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        SecurityEnv::from_lookup(|k| map.get(k).cloned(), arg, true)
    }

    fn enclave_dir(root: &Path, name: &str) -> PathBuf {
        let dir = root.join("enclaves").join(name);
        std::fs::create_dir_all(&dir).unwrap();
        for f in ENCLAVE_FILES {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        dir
    }

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ros_node_sec_{tag}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn off_unless_enable_is_true() {
        assert_eq!(sec(&[], None).unwrap().enclave, None);
        let s = sec(&[("ROS_SECURITY_ENABLE", "1")], Some("/pursuit/world")).unwrap();
        assert_eq!(s.enclave, None);
        assert_eq!(s.notes.len(), 1, "an unused --enclave is worth a warning");
    }

    #[test]
    fn the_enclave_comes_from_the_override_then_the_argument() {
        let root = scratch("names");
        let world = enclave_dir(&root, "pursuit/world");
        let other = enclave_dir(&root, "pursuit/other");
        let ks = root.to_str().unwrap();
        let base = [
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_STRATEGY", "Enforce"),
            ("ROS_SECURITY_KEYSTORE", ks),
        ];
        let s = sec(&base, Some("/pursuit/world")).unwrap();
        assert_eq!(s.enclave.as_ref().unwrap().dir, world);
        assert_eq!(s.enclave.unwrap().name, "/pursuit/world");
        let mut with = base.to_vec();
        with.push(("ROS_SECURITY_ENCLAVE_OVERRIDE", "/pursuit/other"));
        assert_eq!(
            sec(&with, Some("/pursuit/world"))
                .unwrap()
                .enclave
                .unwrap()
                .dir,
            other
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn enforce_refuses_what_permissive_runs_unsecured() {
        let root = scratch("enforce");
        let ks = root.to_str().unwrap();
        std::fs::create_dir_all(root.join("enclaves/pursuit/half")).unwrap();
        std::fs::write(root.join("enclaves/pursuit/half/cert.pem"), "x").unwrap();
        for (keystore, enclave) in [
            ("", "/pursuit/world"),
            (ks, "/pursuit/none"),
            (ks, "/pursuit/half"),
        ] {
            let vars = |strategy| {
                vec![
                    ("ROS_SECURITY_ENABLE", "true"),
                    ("ROS_SECURITY_STRATEGY", strategy),
                    ("ROS_SECURITY_KEYSTORE", keystore),
                ]
            };
            let e = sec(&vars("Enforce"), Some(enclave)).unwrap_err();
            assert!(!e.to_string().contains('\n'), "{e}");
            let p = sec(&vars("Permissive"), Some(enclave)).unwrap();
            assert_eq!(p.enclave, None);
            assert!(p.notes[0].contains("WITHOUT DDS security"), "{:?}", p.notes);
        }
        let half = sec(
            &[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_STRATEGY", "Enforce"),
                ("ROS_SECURITY_KEYSTORE", ks),
            ],
            Some("/pursuit/half"),
        )
        .unwrap_err();
        assert!(
            half.to_string().contains("lacks identity_ca.cert.pem"),
            "{half}"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn bad_names_and_strategies_are_one_line_errors() {
        for name in ["pursuit/world", "/pursuit/../x", "/./a"] {
            let e = sec(
                &[
                    ("ROS_SECURITY_ENABLE", "true"),
                    ("ROS_SECURITY_KEYSTORE", "/tmp"),
                ],
                Some(name),
            )
            .unwrap_err();
            assert!(e.to_string().contains("absolute name"), "{e}");
        }
        let e = sec(&[("ROS_SECURITY_STRATEGY", "Strict")], None).unwrap_err();
        assert_eq!(e.name, "ROS_SECURITY_STRATEGY");
    }

    #[test]
    fn a_build_without_the_feature_says_so() {
        let get = |k: &str| match k {
            "ROS_SECURITY_ENABLE" => Some("true".to_string()),
            "ROS_SECURITY_STRATEGY" => Some("Enforce".to_string()),
            _ => None,
        };
        let e = SecurityEnv::from_lookup(get, None, false).unwrap_err();
        assert!(
            e.to_string().contains("without the `security` feature"),
            "{e}"
        );
    }
}
