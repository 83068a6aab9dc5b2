//! The colours of isosurfaces coloured by another field of the mesh
//! ([`crate::integrate::iso::ColorBy`]): the integrators' [`IsoColors`], made from the
//! mesh's fields and the scene's (fitted) transfer function.

use glam::DVec3;

use crate::base::error::{Error, Result};
use crate::base::transfer::TransferFunction;
use crate::integrate::iso::{IsoColors, IsoSurface};
use crate::mesh::gradient::barycentric;
use crate::mesh::{Association, Component, Mesh};

/// One coloured-by surface's source: the field's values and the range spread over the
/// transfer function's colour range.
#[derive(Debug)]
struct Source {
    values: Vec<f64>,
    on_points: bool,
    lo: f64,
    hi: f64,
}

/// The isosurface colours of a frame on a mesh.
#[derive(Debug)]
pub struct MeshIsoColors<'a> {
    mesh: &'a Mesh,
    tf: &'a TransferFunction,
    sources: Vec<Option<Source>>,
}

impl<'a> MeshIsoColors<'a> {
    /// The colours of `isos` on `mesh` through `tf`; `None` when no surface is coloured by
    /// a field. An unknown field is an error naming the surface's `color_by` and listing
    /// the fields.
    pub fn new(
        mesh: &'a Mesh,
        tf: &'a TransferFunction,
        isos: &[IsoSurface],
    ) -> Result<Option<MeshIsoColors<'a>>> {
        if isos.iter().all(|i| i.color_by.is_none()) {
            return Ok(None);
        }
        let mut sources = Vec::with_capacity(isos.len());
        for (i, iso) in isos.iter().enumerate() {
            let Some(by) = &iso.color_by else {
                sources.push(None);
                continue;
            };
            let path = format!("isosurfaces[{i}].color_by");
            let field = mesh
                .field(&by.field)
                .map_err(|e| Error::scene(&path, field_message(&e)))?;
            let values = field
                .scalars(Component::Magnitude)
                .map_err(|e| Error::scene(&path, field_message(&e)))?;
            let (lo, hi) = match by.range {
                Some([lo, hi]) => (lo, hi),
                None => values
                    .iter()
                    .filter(|v| v.is_finite())
                    .fold(None, |r: Option<(f64, f64)>, &v| {
                        Some(r.map_or((v, v), |(a, b)| (a.min(v), b.max(v))))
                    })
                    .unwrap_or((0.0, 1.0)),
            };
            sources.push(Some(Source {
                values,
                on_points: field.association == Association::Point,
                lo,
                hi,
            }));
        }
        Ok(Some(MeshIsoColors { mesh, tf, sources }))
    }
}

/// The text of a field error (without its kind).
fn field_message(e: &Error) -> String {
    match e {
        Error::Field(m) => m.clone(),
        other => other.to_string(),
    }
}

impl IsoColors for MeshIsoColors<'_> {
    fn color(&self, iso: usize, cell: u32, x: DVec3) -> Option<[f64; 3]> {
        let src = self.sources.get(iso)?.as_ref()?;
        let v = if src.on_points {
            let ids = self.mesh.tets().get(cell as usize)?;
            match barycentric(self.mesh.tet_points(cell), x) {
                Some(l) => (0..4)
                    .map(|k| src.values[ids[k] as usize] * l[k])
                    .sum::<f64>(),
                None => ids.iter().map(|&p| src.values[p as usize]).sum::<f64>() / 4.0,
            }
        } else {
            *src.values.get(cell as usize)?
        };
        Some(self.tf.color_opacity(on_tf(self.tf, v, src.lo, src.hi)).0)
    }
}

/// The scalar of the transfer function's colour range at the position `v` has in `[lo,
/// hi]` (on the transfer function's scale; `lo == hi`: the low end; NaN stays NaN).
pub fn on_tf(tf: &TransferFunction, v: f64, lo: f64, hi: f64) -> f64 {
    let scale = tf.scale();
    let (tlo, thi) = tf.range();
    let u = if hi > lo {
        scale.position(v, lo, hi)
    } else if v.is_nan() {
        v
    } else {
        0.0
    };
    if u.is_nan() {
        return u;
    }
    scale.scalar(u.clamp(-1.0, 2.0), tlo, thi)
}
