//! Screen-space binning of boundary faces: once per frame, every boundary face is listed in
//! the image tiles its projected bounding box covers (plus a one-pixel margin), so a
//! camera ray finds its candidate entry faces in its tile's list instead of traversing the
//! BVH. The exact crossing test still decides every face; the lists only have to be
//! conservative: a face whose projection is not bounded (a vertex at or behind the eye plane)
//! is put in every tile.

use glam::DVec3;

use super::ray::Ray;
use crate::camera::{Camera, Projection};
use crate::mesh::{FaceRef, Mesh, FACE_VERTS};

/// Largest tile side in pixels (the side adapts to the projected face size: about the
/// square root of the median face's bounding-box area, so a face spans a few tiles).
pub const MAX_RASTER_TILE: u32 = 16;

/// Boundary faces binned by image tile for one camera.
#[derive(Debug, Clone)]
pub struct EntryRaster {
    cam: Camera,
    tile: u32,
    tiles_x: u32,
    tiles_y: u32,
    start: Vec<u32>,
    faces: Vec<FaceRef>,
}

impl EntryRaster {
    /// Bin the boundary faces of `mesh` for `cam`. `None` when binning cannot help (a
    /// perspective eye inside the mesh's bounds: then faces surround the eye).
    pub fn build(mesh: &Mesh, cam: &Camera) -> Option<EntryRaster> {
        let (lo, hi) = mesh.bounds();
        if let Projection::Perspective { .. } = cam.projection {
            let m = 1e-6 * (hi - lo).length();
            if cam.eye.cmpge(lo - DVec3::splat(m)).all()
                && cam.eye.cmple(hi + DVec3::splat(m)).all()
            {
                return None;
            }
        }
        let tets = mesh.tets();
        let pts = mesh.points();
        // Pixel bounding box of each face (None: unbounded).
        let boxes: Vec<Option<[f64; 4]>> = mesh
            .adjacency()
            .boundary
            .iter()
            .map(|f| {
                let t = &tets[f.tet() as usize];
                let mut px = [
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ];
                for &k in &FACE_VERTS[f.face()] {
                    let (x, y) = pixel_of(cam, pts[t[k] as usize])?;
                    px = [px[0].min(x), px[1].max(x), px[2].min(y), px[3].max(y)];
                }
                Some(px)
            })
            .collect();
        let mut areas: Vec<f64> = boxes
            .iter()
            .flatten()
            .map(|b| (b[1] - b[0] + 1.0) * (b[3] - b[2] + 1.0))
            .collect();
        let tile = if areas.is_empty() {
            MAX_RASTER_TILE
        } else {
            let mid = areas.len() / 2;
            areas.select_nth_unstable_by(mid, f64::total_cmp);
            (areas[mid].sqrt().round() as u32).clamp(1, MAX_RASTER_TILE)
        };
        let tiles_x = cam.width.div_ceil(tile);
        let tiles_y = cam.height.div_ceil(tile);
        let nt = (tiles_x * tiles_y) as usize;
        // Tile range of each face: (tx0, tx1, ty0, ty1) inclusive, or everything.
        let ranges: Vec<(u32, u32, u32, u32)> = boxes
            .iter()
            .map(|b| {
                let Some(px) = b else {
                    return (0, tiles_x - 1, 0, tiles_y - 1);
                };
                // Pixels whose centre (c + ½) lies in the box widened by MARGIN pixels: the
                // projection is computed in f64, so its error is far below the margin.
                const MARGIN: f64 = 0.01;
                let (x0, x1) = (px[0] - MARGIN - 0.5, px[1] + MARGIN - 0.5);
                let (y0, y1) = (px[2] - MARGIN - 0.5, px[3] + MARGIN - 0.5);
                if x1 < 0.0
                    || y1 < 0.0
                    || x0 > cam.width as f64 - 1.0
                    || y0 > cam.height as f64 - 1.0
                    || x1.floor() < x0.ceil()
                    || y1.floor() < y0.ceil()
                {
                    return (1, 0, 1, 0); // covers no pixel centre: no tile
                }
                let cx0 = (x0.ceil().max(0.0) as u64).min(cam.width as u64 - 1) as u32;
                let cx1 = (x1.floor().max(0.0) as u64).min(cam.width as u64 - 1) as u32;
                let cy0 = (y0.ceil().max(0.0) as u64).min(cam.height as u64 - 1) as u32;
                let cy1 = (y1.floor().max(0.0) as u64).min(cam.height as u64 - 1) as u32;
                (cx0 / tile, cx1 / tile, cy0 / tile, cy1 / tile)
            })
            .collect();
        let mut start = vec![0u32; nt + 1];
        for &(x0, x1, y0, y1) in &ranges {
            for ty in y0..=y1.min(tiles_y.saturating_sub(1)) {
                for tx in x0..=x1.min(tiles_x.saturating_sub(1)) {
                    start[(ty * tiles_x + tx) as usize + 1] += 1;
                }
            }
        }
        for i in 0..nt {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut faces = vec![FaceRef(0); start[nt] as usize];
        for (fi, &(x0, x1, y0, y1)) in ranges.iter().enumerate() {
            for ty in y0..=y1.min(tiles_y.saturating_sub(1)) {
                for tx in x0..=x1.min(tiles_x.saturating_sub(1)) {
                    let slot = &mut fill[(ty * tiles_x + tx) as usize];
                    faces[*slot as usize] = mesh.adjacency().boundary[fi];
                    *slot += 1;
                }
            }
        }
        Some(EntryRaster {
            cam: *cam,
            tile,
            tiles_x,
            tiles_y,
            start,
            faces,
        })
    }

    /// The candidate faces for `ray`, if it is one of this camera's rays and falls in the
    /// image (else `None`: use the BVH).
    pub fn candidates(&self, ray: &Ray) -> Option<&[FaceRef]> {
        let (x, y) = match self.cam.projection {
            Projection::Perspective { .. } => {
                if ray.origin != self.cam.eye {
                    return None;
                }
                pixel_of(&self.cam, ray.origin + ray.dir)?
            }
            Projection::Orthographic { .. } => {
                if ray.dir != self.cam.forward {
                    return None;
                }
                pixel_of(&self.cam, ray.origin)?
            }
        };
        if !(x >= 0.0 && y >= 0.0 && x < self.cam.width as f64 && y < self.cam.height as f64) {
            return None;
        }
        let (tx, ty) = ((x as u32) / self.tile, (y as u32) / self.tile);
        if tx >= self.tiles_x || ty >= self.tiles_y {
            return None;
        }
        let i = (ty * self.tiles_x + tx) as usize;
        Some(&self.faces[self.start[i] as usize..self.start[i + 1] as usize])
    }

    /// Number of (face, tile) entries.
    pub fn entries(&self) -> usize {
        self.faces.len()
    }
}

/// Continuous pixel coordinates `(column, row)` of a world point (pixel centres at
/// `c + 0.5`, `r + 0.5`), or `None` for a point at or behind the perspective eye plane.
fn pixel_of(cam: &Camera, p: DVec3) -> Option<(f64, f64)> {
    let q = p - cam.eye;
    let aspect = cam.width as f64 / cam.height as f64;
    let (x, y) = match cam.projection {
        Projection::Perspective { fov_y_deg } => {
            let z = q.dot(cam.forward);
            if z <= 1e-12 * q.length().max(1e-300) {
                return None;
            }
            let th = (fov_y_deg.to_radians() * 0.5).tan();
            (q.dot(cam.right) / z / (th * aspect), q.dot(cam.up) / z / th)
        }
        Projection::Orthographic { height } => {
            let h = 0.5 * height;
            (q.dot(cam.right) / (h * aspect), q.dot(cam.up) / h)
        }
    };
    // x = 2(c + ½)/W − 1, y = 1 − 2(r + ½)/H.
    Some((
        (x + 1.0) * 0.5 * cam.width as f64,
        (1.0 - y) * 0.5 * cam.height as f64,
    ))
}
