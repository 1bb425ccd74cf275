//! Dense matrices and their file convention.
//!
//! Every matrix in a model file or a design artifact is a **row-major nested array**:
//! `[[a11, a12], [a21, a22]]`. This module is the single owner of that convention: use
//! [`Mat`] with `#[serde(with = "crate::matrix::rows")]` (or [`rows_vec`] for a list of
//! matrices) everywhere a matrix crosses a file boundary.

/// Dense `f64` matrix used by the offline tools.
pub type Mat = nalgebra::DMatrix<f64>;

/// Convert nested rows into a matrix. Errors if the rows are ragged or empty.
pub fn from_rows(rows: &[Vec<f64>]) -> Result<Mat, String> {
    let r = rows.len();
    if r == 0 {
        return Err("matrix has no rows".into());
    }
    let c = rows[0].len();
    if c == 0 {
        return Err("matrix has an empty first row".into());
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != c {
            return Err(format!(
                "ragged matrix: row 0 has {c} entries but row {i} has {}",
                row.len()
            ));
        }
    }
    Ok(Mat::from_fn(r, c, |i, j| rows[i][j]))
}

/// Convert a matrix into nested rows.
pub fn to_rows(m: &Mat) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// `serde(with = ...)` adapter: a [`Mat`] as row-major nested arrays.
pub mod rows {
    use super::{from_rows, to_rows, Mat};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(m: &Mat, s: S) -> Result<S::Ok, S::Error> {
        to_rows(m).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Mat, D::Error> {
        let rows = Vec::<Vec<f64>>::deserialize(d)?;
        from_rows(&rows).map_err(serde::de::Error::custom)
    }
}

/// `serde(with = ...)` adapter: a `Vec<Mat>` as a list of row-major nested arrays.
pub mod rows_vec {
    use super::{from_rows, to_rows, Mat};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(ms: &[Mat], s: S) -> Result<S::Ok, S::Error> {
        ms.iter().map(to_rows).collect::<Vec<_>>().serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Mat>, D::Error> {
        let all = Vec::<Vec<Vec<f64>>>::deserialize(d)?;
        all.iter()
            .map(|r| from_rows(r).map_err(serde::de::Error::custom))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_is_row_major() {
        let m = Mat::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        let r = to_rows(&m);
        assert_eq!(r, vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]);
        assert_eq!(from_rows(&r).unwrap(), m);
    }

    #[test]
    fn ragged_rows_are_rejected() {
        let err = from_rows(&[vec![1.0, 2.0], vec![3.0]]).unwrap_err();
        assert!(err.contains("ragged"), "{err}");
    }
}
