//! Named fields on points (linear inside each tet) or cells (constant per tet).

use crate::error::{Error, Result};

/// Where a field's values live.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Association {
    /// One tuple per vertex; interpolated linearly (barycentrically) inside each tet.
    Point,
    /// One tuple per tet; constant inside it.
    Cell,
}

impl std::fmt::Display for Association {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Association::Point => "point",
            Association::Cell => "cell",
        })
    }
}

/// A named field: `values.len() == count * components`, tuple-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Name, unique per association.
    pub name: String,
    /// Point or cell data.
    pub association: Association,
    /// Components per tuple (1 = scalar, 3 = vector, …).
    pub components: usize,
    /// The values, tuple by tuple.
    pub values: Vec<f64>,
}

/// Which scalar to take from a field with several components.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Component {
    /// The Euclidean norm of the tuple (computed per vertex/cell, then interpolated, as
    /// ParaView does). For a one-component field it is the value itself (sign kept).
    #[default]
    Magnitude,
    /// One component, 0-based.
    Index(usize),
}

impl Field {
    /// Number of tuples.
    pub fn len(&self) -> usize {
        self.values.len() / self.components.max(1)
    }
    /// True when there are no tuples.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
    /// Extract one scalar per tuple.
    pub fn scalars(&self, c: Component) -> Result<Vec<f64>> {
        let k = self.components;
        if k == 1 {
            return match c {
                Component::Magnitude | Component::Index(0) => Ok(self.values.clone()),
                Component::Index(i) => Err(Error::Field(format!(
                    "field '{}' has 1 component; component {i} does not exist",
                    crate::io::text::one_line(&self.name)
                ))),
            };
        }
        match c {
            Component::Magnitude => Ok(self
                .values
                .chunks_exact(k)
                .map(|t| t.iter().map(|x| x * x).sum::<f64>().sqrt())
                .collect()),
            Component::Index(i) if i < k => Ok(self.values.chunks_exact(k).map(|t| t[i]).collect()),
            Component::Index(i) => Err(Error::Field(format!(
                "field '{}' has {k} components (0..{}); component {i} does not exist",
                crate::io::text::one_line(&self.name),
                k - 1
            ))),
        }
    }
    /// Range (min, max) over all values; `None` if empty.
    pub fn range(&self, c: Component) -> Option<(f64, f64)> {
        let s = self.scalars(c).ok()?;
        if s.is_empty() {
            return None;
        }
        Some(
            s.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                }),
        )
    }
}

/// Check that `values` has `count * components` finite entries.
pub(crate) fn check_values(
    name: &str,
    assoc: Association,
    count: usize,
    components: usize,
    values: &[f64],
) -> Result<()> {
    // Names come from files: keep the messages on one printable line.
    let name = crate::io::text::one_line(name);
    if components == 0 {
        return Err(Error::Field(format!(
            "{assoc} field '{name}': 0 components"
        )));
    }
    let want = count.checked_mul(components);
    if want != Some(values.len()) {
        return Err(Error::Field(format!(
            "{assoc} field '{name}': {} values given, expected {count} {assoc}s x {components} components = {}",
            values.len(),
            count.saturating_mul(components)
        )));
    }
    let bad: Vec<usize> = values
        .iter()
        .enumerate()
        .filter(|(_, v)| !v.is_finite())
        .map(|(i, _)| i)
        .collect();
    if let Some(&first) = bad.first() {
        return Err(Error::Field(format!(
            "{assoc} field '{name}': {} non-finite values (NaN or Inf), first at {assoc} {} component {} (value {})",
            bad.len(),
            first / components,
            first % components,
            values[first]
        )));
    }
    Ok(())
}
