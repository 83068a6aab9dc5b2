//! Meshes: building from arrays or files, fields, counts, freeing.

use std::ffi::{c_char, c_int};

use tetcast::io::RawMesh;
use tetcast::mesh::{Association, Real};
use tetcast::Mesh;

use crate::{check_ptr, checked_len, guard, slice_of, str_of, Failure, Outcome};

/// A validated tetrahedral mesh with its fields (opaque).
///
/// Made by `tetcast_mesh_new`, `tetcast_mesh_new_f32` or `tetcast_mesh_read`; owned by the
/// caller, who releases it with `tetcast_mesh_free`. Points and cells keep the caller's
/// numbering in every function (internally the mesh is stored in a Morton order, and cells
/// that are not tets are split; fields are mapped).
///
/// Thread safety: functions that take a `const tetcast_mesh *` (`tetcast_render`, the
/// counts) may run at the same time on the same mesh from several threads; functions that
/// take a `tetcast_mesh *` (adding or setting fields, freeing) need the caller to make sure
/// no other call uses that mesh meanwhile. Different meshes are independent.
#[allow(non_camel_case_types)]
pub struct tetcast_mesh {
    mesh: Mesh,
}

/// Bytes needed at the peak while a mesh of `points` and `tets` is built from arrays: the
/// library's own estimate (about 120 B per tet, 64 per point) plus the copies made here.
fn check_mesh_budget(points: usize, tets: usize) -> Outcome {
    tetcast::budget::check(
        || format!("a mesh of {tets} tets and {points} points"),
        tets as u128 * (120 + 16) + points as u128 * (64 + 24),
    )
    .map_err(Failure::from)
}

/// Shared body of the two array builders.
unsafe fn mesh_new<R: Real>(
    points: *const R,
    n_points: usize,
    tets: *const u32,
    n_tets: usize,
    out: *mut *mut tetcast_mesh,
) -> Outcome {
    check_ptr(out, "out")?;
    unsafe { *out = std::ptr::null_mut() };
    if n_points >= u32::MAX as usize {
        return Err(Failure::invalid(format!(
            "{n_points} points: at most {} are supported (ids are 32-bit)",
            u32::MAX - 1
        )));
    }
    let np3 = checked_len::<R>(n_points, 3, "points")?;
    let nt4 = checked_len::<u32>(n_tets, 4, "tets")?;
    check_mesh_budget(n_points, n_tets)?;
    let p = unsafe { slice_of(points, np3, "points")? };
    let t = unsafe { slice_of(tets, nt4, "tets")? };
    let pts: Vec<[f64; 3]> = p
        .chunks_exact(3)
        .map(|c| [c[0].to_f64(), c[1].to_f64(), c[2].to_f64()])
        .collect();
    let tts: Vec<[u32; 4]> = t
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect();
    let (mesh, _) = Mesh::from_raw_reordered(RawMesh::from_tets(pts, tts))?;
    unsafe { *out = Box::into_raw(Box::new(tetcast_mesh { mesh })) };
    Ok(())
}

/// Build a mesh from arrays: `points` holds `n_points` × 3 coordinates (x, y, z of point 0,
/// then point 1, …; any unit, the scene's camera uses the same), `tets` holds `n_tets` × 4
/// 0-based point ids. Both are copied; the caller keeps ownership of its arrays.
///
/// The mesh is validated: ids out of range, repeated ids in a tet, NaN or infinite
/// coordinates and faces shared by three or more tets are errors naming the first offending
/// ids (`TETCAST_ERR_INVALID`); inverted tets are re-oriented; degenerate tets are kept. It
/// has no fields yet (add them with `tetcast_mesh_add_point_field` and friends).
///
/// On success `*out` is a new mesh to release with `tetcast_mesh_free`; on failure `*out`
/// is NULL. Safe to call from several threads at once.
///
/// # Safety
/// `points` must point to `3 * n_points` doubles and `tets` to `4 * n_tets` ids; `out` must
/// be writable.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_new(
    points: *const f64,
    n_points: usize,
    tets: *const u32,
    n_tets: usize,
    out: *mut *mut tetcast_mesh,
) -> c_int {
    guard(|| unsafe { mesh_new(points, n_points, tets, n_tets, out) })
}

/// `tetcast_mesh_new` with single-precision coordinates (widened to double, exactly).
///
/// # Safety
/// As `tetcast_mesh_new`, with `3 * n_points` floats.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_new_f32(
    points: *const f32,
    n_points: usize,
    tets: *const u32,
    n_tets: usize,
    out: *mut *mut tetcast_mesh,
) -> c_int {
    guard(|| unsafe { mesh_new(points, n_points, tets, n_tets, out) })
}

/// Read a mesh file in any format the `tetcast` command reads (.vtu, .pvtu, .vtk, TetGen
/// .node/.ele, Gmsh .msh, Medit .mesh/.meshb, Exodus .e/.exo; for files with time steps,
/// the last step), with its fields. Cells that are not tets (hexahedra, wedges, …) are split
/// into tets; lower-dimensional cells are skipped. Points and cells keep the file's
/// numbering: `tetcast_mesh_num_points` / `tetcast_mesh_num_cells` give the counts that
/// fields need.
///
/// On success `*out` is a new mesh to release with `tetcast_mesh_free`; on failure `*out`
/// is NULL and the message names the file and the place in it (`TETCAST_ERR_IO` when the
/// file cannot be opened, `TETCAST_ERR_INVALID` when it is malformed,
/// `TETCAST_ERR_TOO_LARGE` when it claims more data than memory holds).
///
/// # Safety
/// `path` must be a NUL-terminated string; `out` must be writable.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_read(
    path: *const c_char,
    out: *mut *mut tetcast_mesh,
) -> c_int {
    guard(|| {
        check_ptr(out, "out")?;
        unsafe { *out = std::ptr::null_mut() };
        let path = std::path::Path::new(unsafe { str_of(path, "path")? });
        // The command line's load (errors name the file).
        let mesh = match tetcast::io::load_mesh(path, &tetcast::io::LoadOptions::default()) {
            Ok(m) => m,
            Err(tetcast::Error::Mesh(m)) => {
                return Err(Failure::invalid(format!("invalid mesh: {m}")))
            }
            Err(tetcast::Error::Field(m)) => return Err(Failure::invalid(m)),
            Err(e) => return Err(e.into()),
        };
        unsafe { *out = Box::into_raw(Box::new(tetcast_mesh { mesh })) };
        Ok(())
    })
}

/// Release a mesh. NULL is allowed (nothing happens). The pointer must not be used again.
///
/// # Safety
/// `m` must be NULL or a mesh from `tetcast_mesh_new*` / `tetcast_mesh_read` not yet freed,
/// and no other call may be using it.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_free(m: *mut tetcast_mesh) {
    // Like every other call it clears the thread's message; a panic while dropping (none is
    // known) would be recorded there instead of crossing the boundary.
    let _ = guard(|| {
        if !m.is_null() {
            drop(unsafe { Box::from_raw(m) });
        }
        Ok(())
    });
}

/// The mesh behind a `const tetcast_mesh *`.
///
/// # Safety
/// `m` must be NULL or a live mesh.
pub(crate) unsafe fn mesh_ref<'a>(m: *const tetcast_mesh) -> Result<&'a Mesh, Failure> {
    check_ptr(m, "mesh")?;
    Ok(unsafe { &(*m).mesh })
}

unsafe fn mesh_mut<'a>(m: *mut tetcast_mesh) -> Result<&'a mut Mesh, Failure> {
    check_ptr(m, "mesh")?;
    Ok(unsafe { &mut (*m).mesh })
}

unsafe fn write_count(out: *mut usize, value: usize) -> Outcome {
    check_ptr(out, "out")?;
    unsafe { *out = value };
    Ok(())
}

/// The number of points the mesh was built from (`n_points`, or the file's points): a point
/// field has this many tuples. Written to `*out`.
///
/// # Safety
/// `m` must be a live mesh, `out` writable.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_num_points(m: *const tetcast_mesh, out: *mut usize) -> c_int {
    guard(|| unsafe { write_count(out, mesh_ref(m)?.input_counts().points) })
}

/// The number of cells the mesh was built from (`n_tets`, or the file's 3-D cells): a cell
/// field has this many tuples. Written to `*out`.
///
/// # Safety
/// `m` must be a live mesh, `out` writable.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_num_cells(m: *const tetcast_mesh, out: *mut usize) -> c_int {
    guard(|| unsafe { write_count(out, mesh_ref(m)?.input_counts().cells) })
}

/// The number of tets of the mesh: `n_tets` for a mesh built from arrays; for a file, its
/// cells after splitting hexahedra, wedges, … into tets (fields are still given per cell:
/// see `tetcast_mesh_num_cells`). Written to `*out`.
///
/// # Safety
/// `m` must be a live mesh, `out` writable.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_num_tets(m: *const tetcast_mesh, out: *mut usize) -> c_int {
    guard(|| unsafe { write_count(out, mesh_ref(m)?.num_tets()) })
}

/// Copy the mesh's point coordinates, in the caller's numbering (the order given to
/// `tetcast_mesh_new`, or the file's), to `xyz`: x, y, z of point 0, then point 1, …
/// (3 × `tetcast_mesh_num_points` doubles; fewer is `TETCAST_ERR_TOO_SMALL` and nothing is
/// written). For computing fields on a mesh read from a file. Points that splitting cells
/// added inside them are not included.
///
/// # Safety
/// `m` must be a live mesh, `xyz` must point to `len` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_points(
    m: *const tetcast_mesh,
    xyz: *mut f64,
    len: usize,
) -> c_int {
    guard(|| {
        let mesh = unsafe { mesh_ref(m)? };
        check_ptr(xyz, "xyz")?;
        let n = mesh.input_counts().points;
        let need = checked_len::<f64>(n, 3, "points")?;
        if len < need {
            return Err(Failure::new(
                crate::TETCAST_ERR_TOO_SMALL,
                format!(
                    "the buffer holds {len} doubles; the mesh's {n} points need {need} ({n} x 3)"
                ),
            ));
        }
        let out = unsafe { std::slice::from_raw_parts_mut(xyz, need) };
        for (p, x) in mesh.points().iter().enumerate() {
            let id = mesh.input_point(p as u32) as usize;
            if id < n {
                out[3 * id..3 * id + 3].copy_from_slice(&x.to_array());
            }
        }
        Ok(())
    })
}

/// The axis-aligned bounds of the mesh's points, in the mesh's units: `lo[0..3]` the
/// smallest x, y, z, `hi[0..3]` the largest (what the automatic scene's camera frames).
///
/// # Safety
/// `m` must be a live mesh; `lo` and `hi` must each point to 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_bounds(
    m: *const tetcast_mesh,
    lo: *mut f64,
    hi: *mut f64,
) -> c_int {
    guard(|| {
        let mesh = unsafe { mesh_ref(m)? };
        check_ptr(lo, "lo")?;
        check_ptr(hi, "hi")?;
        let (a, b) = mesh.bounds();
        unsafe {
            std::slice::from_raw_parts_mut(lo, 3).copy_from_slice(&a.to_array());
            std::slice::from_raw_parts_mut(hi, 3).copy_from_slice(&b.to_array());
        }
        Ok(())
    })
}

/// The mesh's automatic scene as JSON text (what `tetcast scene` writes for the same data):
/// a perspective camera framing the bounds, the field `field` (NULL: the default field,
/// the active scalars of a file that declares them, else the first varying point field;
/// `"constant"` for a mesh without fields), a colour map over its range, the image
/// `width` × `height` pixels (both 0: 512 × 512; else each 1 to 32768). Edit it and give it
/// to `tetcast_render`, or give `tetcast_render` only the keys to change (a partial scene).
///
/// The text (UTF-8, NUL-terminated) is written to `json`, which holds `json_len` bytes;
/// the bytes it needs, the NUL included, are written to `*json_needed` (when not NULL)
/// in every case the scene could be made. A buffer with fewer bytes (NULL with
/// `json_len` 0 included: the way to ask for the size) is `TETCAST_ERR_TOO_SMALL` and
/// nothing is written to it. An unknown field is `TETCAST_ERR_INVALID` listing the fields.
///
/// # Safety
/// `m` must be a live mesh; `field` NULL or a NUL-terminated string; `json` NULL (with
/// `json_len` 0) or pointing to `json_len` writable bytes; `json_needed` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn tetcast_default_scene(
    m: *const tetcast_mesh,
    width: u32,
    height: u32,
    field: *const c_char,
    json: *mut c_char,
    json_len: usize,
    json_needed: *mut usize,
) -> c_int {
    guard(|| {
        let mesh = unsafe { mesh_ref(m)? };
        if !json_needed.is_null() {
            check_ptr(json_needed, "json_needed")?;
        }
        if json.is_null() && json_len > 0 {
            return Err(Failure::new(crate::TETCAST_ERR_NULL, "json is NULL"));
        }
        let max = tetcast::camera::MAX_IMAGE_SIDE;
        let size = match (width, height) {
            (0, 0) => None,
            (w, h) if (1..=max).contains(&w) && (1..=max).contains(&h) => Some((w, h)),
            (w, h) => {
                return Err(Failure::invalid(format!(
                    "image {w}x{h}: give 1 to {max} pixels per side (0 x 0: the default 512 x 512)"
                )))
            }
        };
        let field = if field.is_null() {
            None
        } else {
            Some(unsafe { str_of(field, "field")? }.to_string())
        };
        let opts = tetcast::scene::auto::AutoOptions {
            field,
            size,
            ..Default::default()
        };
        let text = tetcast::scene::auto::default_scene_json(
            &tetcast::scene::auto::DataSummary::of_mesh(mesh),
            &opts,
        )?;
        let need = text.len() + 1;
        if !json_needed.is_null() {
            unsafe { *json_needed = need };
        }
        if json_len < need {
            return Err(Failure::new(
                crate::TETCAST_ERR_TOO_SMALL,
                format!("the buffer holds {json_len} bytes; the scene needs {need} bytes (its JSON and the NUL)"),
            ));
        }
        let out = unsafe { std::slice::from_raw_parts_mut(json.cast::<u8>(), need) };
        out[..text.len()].copy_from_slice(text.as_bytes());
        out[text.len()] = 0;
        Ok(())
    })
}

/// The tuples a field of `association` has on `mesh` (input points or cells).
fn tuples(mesh: &Mesh, association: Association) -> usize {
    let c = mesh.input_counts();
    match association {
        Association::Point => c.points,
        Association::Cell => c.cells,
    }
}

/// A field name argument: UTF-8, not empty.
unsafe fn name_of<'a>(name: *const c_char) -> Result<&'a str, Failure> {
    let n = unsafe { str_of(name, "field name")? };
    if n.is_empty() {
        return Err(Failure::invalid("the field name is empty"));
    }
    Ok(n)
}

/// Check `n_values` against the mesh for a field of `association` × `components` and return
/// the caller's values.
unsafe fn field_values<'a, R>(
    mesh: &Mesh,
    name: &str,
    association: Association,
    components: usize,
    values: *const R,
    n_values: usize,
) -> Result<&'a [R], Failure> {
    if components == 0 {
        return Err(Failure::invalid(format!(
            "{association} field '{}': components must be at least 1",
            tetcast::text::short(name)
        )));
    }
    let count = tuples(mesh, association);
    let need = count.checked_mul(components);
    if need != Some(n_values) {
        return Err(Failure::invalid(format!(
            "{association} field '{}': {n_values} values given, the mesh's {count} {association}s x {components} component{} need {}",
            tetcast::text::short(name),
            if components == 1 { "" } else { "s" },
            need.map_or_else(|| "more than memory holds".to_string(), |n| n.to_string()),
        )));
    }
    unsafe { slice_of(values, n_values, "values") }
}

/// Add or replace a field (shared body).
unsafe fn add_field<R: Real>(
    m: *mut tetcast_mesh,
    name: *const c_char,
    association: Association,
    values: *const R,
    n_values: usize,
    components: usize,
) -> Outcome {
    let mesh = unsafe { mesh_mut(m)? };
    let name = unsafe { name_of(name)? };
    let v = unsafe { field_values(mesh, name, association, components, values, n_values)? };
    mesh.set_input_field(name, association, components, v)?;
    Ok(())
}

/// Replace the values of an existing field (shared body).
unsafe fn set_field<R: Real>(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const R,
    n_values: usize,
) -> Outcome {
    let mesh = unsafe { mesh_mut(m)? };
    let name = unsafe { name_of(name)? };
    let f = mesh.field(name)?;
    let (association, components) = (f.association, f.components);
    let v = unsafe { field_values(mesh, name, association, components, values, n_values)? };
    mesh.set_input_field(name, association, components, v)?;
    Ok(())
}

/// Add a scalar point field named `name`, or replace the point field of that name:
/// `n_values` must equal the mesh's points (`tetcast_mesh_num_points`), values in the
/// caller's point order. The values are copied. NaN or infinite values are stored (rendering
/// the field is then an error unless the scene's transfer function has a `nan_color`).
///
/// # Safety
/// `m` must be a live mesh used by no other call meanwhile; `name` a NUL-terminated string;
/// `values` must point to `n_values` doubles.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_add_point_field(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const f64,
    n_values: usize,
) -> c_int {
    guard(|| unsafe { add_field(m, name, Association::Point, values, n_values, 1) })
}

/// `tetcast_mesh_add_point_field` with `components` values per point, tuple by tuple (x, y,
/// z of point 0, then point 1, …): `n_values` = points × `components`. A scene renders one
/// component or the magnitude (its `"component"` key).
///
/// # Safety
/// As `tetcast_mesh_add_point_field`.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_add_point_field_components(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const f64,
    n_values: usize,
    components: usize,
) -> c_int {
    guard(|| unsafe { add_field(m, name, Association::Point, values, n_values, components) })
}

/// Add a scalar cell field (constant per cell), or replace the cell field of that name:
/// `n_values` must equal the mesh's cells (`tetcast_mesh_num_cells`), in the caller's cell
/// order. The values are copied.
///
/// # Safety
/// As `tetcast_mesh_add_point_field`.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_add_cell_field(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const f64,
    n_values: usize,
) -> c_int {
    guard(|| unsafe { add_field(m, name, Association::Cell, values, n_values, 1) })
}

/// `tetcast_mesh_add_cell_field` with `components` values per cell: `n_values` = cells ×
/// `components`.
///
/// # Safety
/// As `tetcast_mesh_add_point_field`.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_add_cell_field_components(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const f64,
    n_values: usize,
    components: usize,
) -> c_int {
    guard(|| unsafe { add_field(m, name, Association::Cell, values, n_values, components) })
}

/// Replace the values of the existing field `name` (a point field when there are both a
/// point and a cell field of that name), keeping its association and components:
/// `n_values` must equal its tuples × components. The call of a solver's time loop: the
/// mesh's topology and the structures derived from it are kept, so the next render costs
/// only the render. The values are copied.
///
/// # Safety
/// As `tetcast_mesh_add_point_field`.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_set_field(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const f64,
    n_values: usize,
) -> c_int {
    guard(|| unsafe { set_field(m, name, values, n_values) })
}

/// `tetcast_mesh_add_point_field_components` with single-precision values (widened to
/// double, exactly).
///
/// # Safety
/// As `tetcast_mesh_add_point_field`, with `n_values` floats.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_add_point_field_f32(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const f32,
    n_values: usize,
    components: usize,
) -> c_int {
    guard(|| unsafe { add_field(m, name, Association::Point, values, n_values, components) })
}

/// `tetcast_mesh_add_cell_field_components` with single-precision values (widened to
/// double, exactly).
///
/// # Safety
/// As `tetcast_mesh_add_point_field`, with `n_values` floats.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_add_cell_field_f32(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const f32,
    n_values: usize,
    components: usize,
) -> c_int {
    guard(|| unsafe { add_field(m, name, Association::Cell, values, n_values, components) })
}

/// `tetcast_mesh_set_field` with single-precision values (widened to double, exactly).
///
/// # Safety
/// As `tetcast_mesh_add_point_field`, with `n_values` floats.
#[no_mangle]
pub unsafe extern "C" fn tetcast_mesh_set_field_f32(
    m: *mut tetcast_mesh,
    name: *const c_char,
    values: *const f32,
    n_values: usize,
) -> c_int {
    guard(|| unsafe { set_field(m, name, values, n_values) })
}
