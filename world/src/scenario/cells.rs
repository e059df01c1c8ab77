//! Reading `[x, y]` cells from a scenario file. A fixed-size array lets the TOML reader stop
//! after two elements and drop the rest, so `[1, 2, 3, 4, 5]` became the cell (1, 2) without a
//! word; these read each cell as a list and refuse any other length.

use serde::de::Error;
use serde::{Deserialize, Deserializer};

fn cell<E: Error>(values: Vec<i32>) -> Result<[i32; 2], E> {
    match values[..] {
        [x, y] => Ok([x, y]),
        _ => Err(E::custom(format!(
            "a cell is [x, y], two whole numbers (got {} values: {values:?})",
            values.len()
        ))),
    }
}

/// `Vec<[i32; 2]>`, each cell exactly two numbers.
pub fn list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[i32; 2]>, D::Error> {
    Vec::<Vec<i32>>::deserialize(d)?
        .into_iter()
        .map(cell)
        .collect()
}

/// `Option<Vec<[i32; 2]>>`, each cell exactly two numbers.
pub fn optional_list<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<[i32; 2]>>, D::Error> {
    Option::<Vec<Vec<i32>>>::deserialize(d)?
        .map(|cells| cells.into_iter().map(cell).collect())
        .transpose()
}
