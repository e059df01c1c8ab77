//! The evaders' membership vectors as the clustering algorithms see them: `n` points of
//! dimension `dim` in one flat row-major slice. SOFM, k-means and DBSCAN all read this one
//! view, so the three cases cluster exactly the same data (Section 6).

/// A borrowed table of points, one row per evader.
#[derive(Debug, Clone, Copy)]
pub struct Points<'a> {
    data: &'a [f64],
    n: usize,
    dim: usize,
}

impl<'a> Points<'a> {
    /// `None` when `data` is not `n` rows of `dim` values.
    pub fn new(data: &'a [f64], n: usize, dim: usize) -> Option<Self> {
        (n.checked_mul(dim) == Some(data.len())).then_some(Self { data, n, dim })
    }

    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    pub fn row(&self, i: usize) -> &'a [f64] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }
}

/// Squared Euclidean distance. Summed in index order, so `d(a, b) == d(b, a)` bit for bit,
/// which DBSCAN relies on when its radius is one of the data's own distances.
pub fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    squared_distance(a, b).sqrt()
}

/// Turns cluster labels (one per point, any numbering) into groups of point indices. Groups
/// are ordered by their first point and each lists its points in ascending order, so the
/// result does not depend on how an algorithm happened to number its clusters.
pub fn groups_from_labels(labels: &[usize]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut slot_of: Vec<(usize, usize)> = Vec::new();
    for (i, &label) in labels.iter().enumerate() {
        match slot_of.iter().find(|(l, _)| *l == label) {
            Some(&(_, slot)) => groups[slot].push(i),
            None => {
                slot_of.push((label, groups.len()));
                groups.push(vec![i]);
            }
        }
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_and_shape() {
        let data = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let p = Points::new(&data, 3, 2).unwrap();
        assert_eq!(p.len(), 3);
        assert_eq!(p.row(1), &[2.0, 3.0]);
        assert!(Points::new(&data, 4, 2).is_none());
        assert!(Points::new(&[], 0, 5).unwrap().is_empty());
    }

    #[test]
    fn distances() {
        assert_eq!(squared_distance(&[0.0, 0.0], &[3.0, 4.0]), 25.0);
        assert_eq!(distance(&[0.0, 0.0], &[3.0, 4.0]), 5.0);
    }

    #[test]
    fn labels_become_ordered_groups() {
        assert_eq!(
            groups_from_labels(&[7, 3, 7, 0, 3]),
            vec![vec![0, 2], vec![1, 4], vec![3]]
        );
        assert!(groups_from_labels(&[]).is_empty());
    }
}
