//! What a bag of the pursuit carries besides the topics: the `pursuit_scenario` metadata
//! record, the scenario facts no message holds (its name and obstacles) with those the
//! messages do hold (grid size, agent counts, case, seed) so a replay can check that the
//! record describes the states it replays. A trace header (docs/TRACE.md) needs both.

use std::collections::BTreeMap;

/// The record's name in the MCAP file.
pub const SCENARIO_RECORD: &str = "pursuit_scenario";

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioRecord {
    pub name: String,
    pub case: String,
    pub seed: u64,
    pub width: u32,
    pub height: u32,
    pub pursuers: u32,
    pub evaders: u32,
    /// The grid's obstacle cells in cell order, as the trace header lists them.
    pub obstacles: Vec<[i32; 2]>,
}

impl ScenarioRecord {
    /// The record's entries (MCAP metadata maps strings to strings).
    pub fn entries(&self) -> BTreeMap<String, String> {
        let obstacles: Vec<String> = self
            .obstacles
            .iter()
            .map(|[x, y]| format!("[{x},{y}]"))
            .collect();
        BTreeMap::from([
            ("name".to_string(), self.name.clone()),
            ("case".to_string(), self.case.clone()),
            ("seed".to_string(), self.seed.to_string()),
            ("width".to_string(), self.width.to_string()),
            ("height".to_string(), self.height.to_string()),
            ("pursuers".to_string(), self.pursuers.to_string()),
            ("evaders".to_string(), self.evaders.to_string()),
            (
                "obstacles".to_string(),
                format!("[{}]", obstacles.join(",")),
            ),
        ])
    }

    /// Reads the record back; the error names the entry that is missing or malformed.
    pub fn from_entries(e: &BTreeMap<String, String>) -> Result<ScenarioRecord, String> {
        let get = |k: &str| {
            e.get(k)
                .ok_or_else(|| format!("the {SCENARIO_RECORD} record has no `{k}`"))
        };
        fn num<T: std::str::FromStr>(k: &str, v: &str) -> Result<T, String> {
            v.parse()
                .map_err(|_| format!("the {SCENARIO_RECORD} record's `{k}` is not a number: {v:?}"))
        }
        let obstacles_text = get("obstacles")?;
        let obstacles = parse_cells(obstacles_text).ok_or_else(|| {
            format!("the {SCENARIO_RECORD} record's `obstacles` is not a list of [x,y] cells")
        })?;
        Ok(ScenarioRecord {
            name: get("name")?.clone(),
            case: get("case")?.clone(),
            seed: num("seed", get("seed")?)?,
            width: num("width", get("width")?)?,
            height: num("height", get("height")?)?,
            pursuers: num("pursuers", get("pursuers")?)?,
            evaders: num("evaders", get("evaders")?)?,
            obstacles,
        })
    }
}

/// `[[x,y],...]` (whitespace allowed) as cells.
fn parse_cells(text: &str) -> Option<Vec<[i32; 2]>> {
    let compact: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    let inner = compact.strip_prefix('[')?.strip_suffix(']')?;
    if inner.is_empty() {
        return Some(Vec::new());
    }
    let inner = inner.strip_prefix('[')?.strip_suffix(']')?;
    inner
        .split("],[")
        .map(|pair| {
            let (x, y) = pair.split_once(',')?;
            Some([x.parse().ok()?, y.parse().ok()?])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let r = ScenarioRecord {
            name: "small".into(),
            case: "SOFM+AGRMF".into(),
            seed: 3,
            width: 20,
            height: 20,
            pursuers: 8,
            evaders: 2,
            obstacles: vec![[1, 2], [-3, 4]],
        };
        assert_eq!(ScenarioRecord::from_entries(&r.entries()).unwrap(), r);
        let none = ScenarioRecord {
            obstacles: vec![],
            ..r.clone()
        };
        assert_eq!(ScenarioRecord::from_entries(&none.entries()).unwrap(), none);
    }

    #[test]
    fn bad_records_say_what_is_wrong() {
        let mut e = ScenarioRecord {
            name: "x".into(),
            case: "AGR".into(),
            seed: 1,
            width: 2,
            height: 2,
            pursuers: 1,
            evaders: 1,
            obstacles: vec![],
        }
        .entries();
        e.insert("width".into(), "wide".into());
        assert!(ScenarioRecord::from_entries(&e)
            .unwrap_err()
            .contains("`width`"));
        e.insert("width".into(), "2".into());
        e.insert("obstacles".into(), "[[1,2],[3]]".into());
        assert!(ScenarioRecord::from_entries(&e)
            .unwrap_err()
            .contains("obstacles"));
        e.remove("obstacles");
        assert!(ScenarioRecord::from_entries(&e)
            .unwrap_err()
            .contains("no `obstacles`"));
    }
}
