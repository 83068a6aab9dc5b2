//! Screen-space binning of boundary faces: once per frame, every boundary face is listed in
//! the image tiles its projection covers, so a camera ray finds its candidate entry faces in
//! its tile's list instead of traversing the BVH. The exact crossing test still decides every
//! face; the lists only have to be conservative.
//!
//! - **Clipping.** Each face is clipped against the camera's view frustum widened by
//!   [`FRUSTUM_MARGIN_PX`] pixels on every side (Sutherland–Hodgman in camera coordinates);
//!   the bounding box of the clipped polygon's projection, widened by 0.01 pixel, gives its
//!   tiles: those of the pixel centres it covers. The lists serve only rays through pixel
//!   centres: [`EntryRaster::candidates`] gives no list for any other ray (a sub-pixel
//!   sample), which then uses the BVH. A face outside the frustum, or wholly behind the eye
//!   plane, is in no tile: no ray through a pixel centre can cross it at `t ≥ 0`. The clipped polygon lies in front of the
//!   eye, so its projection is bounded; only a face passing within a relative `1e-12` of the
//!   perspective eye itself goes into every tile (measure zero in practice).
//! - **Bounded work.** Entries are counted in `u64` before anything is allocated. A tile
//!   listing more than [`MAX_TILE_FACES`] faces is not stored: its rays use the BVH, so the
//!   cost per ray stays bounded (a mesh seen edge-on, or far away inside a few pixels). The
//!   tile side grows (up to [`MAX_TILE_SIDE_BUDGET`]) until the tiles number at most
//!   [`MAX_TILES`] and the stored entries fit [`max_entries`]; if they never do, or the
//!   memory budget refuses them, no raster is built and every ray uses the BVH.

use glam::DVec3;

use crate::base::camera::{Camera, Projection};
use crate::base::ray::Ray;
use crate::mesh::{FaceRef, Mesh, FACE_VERTS};

/// Largest tile side in pixels chosen from the face sizes (the side adapts to the projected
/// face size: about the square root of the median face's bounding-box area, so a face spans
/// a few tiles).
pub const MAX_RASTER_TILE: u32 = 16;

/// Largest tile side the entry budget may force (huge images).
pub const MAX_TILE_SIDE_BUDGET: u32 = 1024;

/// Most tiles in one raster (their offsets are 8 bytes each).
pub const MAX_TILES: u64 = 1 << 22;

/// Tiles listing more faces than this leave their rays to the BVH.
pub const MAX_TILE_FACES: u64 = 64;

/// How far (in pixels) a ray may pass from a pixel centre and still use the tile lists
/// (far below the binning margin of 0.01 pixel; rays elsewhere use the BVH).
pub const CENTRE_TOLERANCE: f64 = 1e-6;

/// Pixels by which the clipping frustum exceeds the image on each side.
pub const FRUSTUM_MARGIN_PX: f64 = 2.0;

/// Most stored (face, tile) entries: 16 per boundary face, at least 4 M.
pub fn max_entries(boundary_faces: usize) -> u64 {
    (16 * boundary_faces as u64).max(1 << 22)
}

/// Boundary faces binned by image tile for one camera.
#[derive(Debug, Clone)]
pub struct EntryRaster {
    cam: Camera,
    tile: u32,
    tiles_x: u32,
    tiles_y: u32,
    /// Offsets into `faces` per tile (`start[i]..start[i + 1]`).
    start: Vec<usize>,
    /// Tiles whose list was too long (their rays use the BVH).
    overflow: Vec<bool>,
    faces: Vec<FaceRef>,
}

/// Tile range of one face, inclusive (`x0 > x1`: none).
#[derive(Debug, Clone, Copy)]
struct TileRange {
    x0: u32,
    x1: u32,
    y0: u32,
    y1: u32,
}

impl TileRange {
    const NONE: TileRange = TileRange {
        x0: 1,
        x1: 0,
        y0: 1,
        y1: 0,
    };
    fn tiles(&self) -> u64 {
        if self.x0 > self.x1 || self.y0 > self.y1 {
            0
        } else {
            (self.x1 - self.x0 + 1) as u64 * (self.y1 - self.y0 + 1) as u64
        }
    }
}

/// Where a face projects: pixel box `[x0, x1] × [y0, y1]` (continuous pixel coordinates,
/// pixel centres at `c + ½`), everything, or nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Footprint {
    Nothing,
    Everything,
    Box([f64; 4]),
}

impl EntryRaster {
    /// Bin the boundary faces of `mesh` for `cam`. `None` when binning cannot help (a
    /// perspective eye inside the mesh's bounds: then faces surround the eye) or does not
    /// fit its budgets (see the module documentation).
    pub fn build(mesh: &Mesh, cam: &Camera) -> Option<EntryRaster> {
        let (lo, hi) = mesh.bounds();
        let scale = (hi - lo).length() + lo.abs().max(hi.abs()).max_element();
        if let Projection::Perspective { .. } = cam.projection() {
            let m = 1e-6 * (hi - lo).length();
            if cam.eye().cmpge(lo - DVec3::splat(m)).all()
                && cam.eye().cmple(hi + DVec3::splat(m)).all()
            {
                return None;
            }
        }
        let tets = mesh.tets();
        let pts = mesh.points();
        let boundary = &mesh.adjacency().boundary;
        let prints: Vec<Footprint> = boundary
            .iter()
            .map(|f| {
                let t = &tets[f.tet() as usize];
                let tri = FACE_VERTS[f.face()].map(|k| pts[t[k] as usize]);
                footprint(cam, tri, scale)
            })
            .collect();
        let mut areas: Vec<f64> = prints
            .iter()
            .filter_map(|p| match p {
                Footprint::Box(b) => Some((b[1] - b[0] + 1.0) * (b[3] - b[2] + 1.0)),
                _ => None,
            })
            .collect();
        let mut tile = if areas.is_empty() {
            MAX_RASTER_TILE
        } else {
            let mid = areas.len() / 2;
            areas.select_nth_unstable_by(mid, f64::total_cmp);
            (areas[mid].sqrt().round().min(MAX_RASTER_TILE as f64) as u32).max(1)
        };
        let pixels = cam.width() as u64 * cam.height() as u64;
        while pixels.div_ceil(tile as u64 * tile as u64) > MAX_TILES {
            tile *= 2;
        }
        let limit = max_entries(boundary.len());
        loop {
            if tile > MAX_TILE_SIDE_BUDGET {
                return None;
            }
            let r = Self::bin(cam, tile, &prints, boundary, limit);
            if r.is_some() {
                return r;
            }
            tile *= 2;
        }
    }

    /// Bin with tile side `tile`; `None` when the stored entries would exceed `limit` or the
    /// memory budget.
    fn bin(
        cam: &Camera,
        tile: u32,
        prints: &[Footprint],
        boundary: &[FaceRef],
        limit: u64,
    ) -> Option<EntryRaster> {
        let tiles_x = cam.width().div_ceil(tile);
        let tiles_y = cam.height().div_ceil(tile);
        let nt = tiles_x as usize * tiles_y as usize;
        let ranges: Vec<TileRange> = prints
            .iter()
            .map(|p| tile_range(cam, tile, tiles_x, tiles_y, p))
            .collect();
        // All entries, before dropping overflowing tiles: bounds the counting loop below.
        let total: u64 = ranges.iter().map(TileRange::tiles).sum();
        if total > limit.saturating_mul(4) {
            return None;
        }
        let mut count = vec![0u64; nt];
        for r in &ranges {
            for ty in r.y0..=r.y1.min(tiles_y.saturating_sub(1)) {
                for tx in r.x0..=r.x1.min(tiles_x.saturating_sub(1)) {
                    count[ty as usize * tiles_x as usize + tx as usize] += 1;
                }
            }
        }
        let overflow: Vec<bool> = count.iter().map(|&c| c > MAX_TILE_FACES).collect();
        let stored: u64 = count.iter().filter(|&&c| c <= MAX_TILE_FACES).sum();
        if stored > limit {
            return None;
        }
        let bytes = stored as u128 * 4 + nt as u128 * 9;
        if crate::base::budget::check(|| "the entry raster".into(), bytes).is_err() {
            return None;
        }
        let mut start = vec![0usize; nt + 1];
        for i in 0..nt {
            start[i + 1] = start[i] + if overflow[i] { 0 } else { count[i] as usize };
        }
        drop(count);
        let mut fill = start.clone();
        let mut faces = vec![FaceRef(0); start[nt]];
        for (fi, r) in ranges.iter().enumerate() {
            for ty in r.y0..=r.y1.min(tiles_y.saturating_sub(1)) {
                for tx in r.x0..=r.x1.min(tiles_x.saturating_sub(1)) {
                    let i = ty as usize * tiles_x as usize + tx as usize;
                    if !overflow[i] {
                        faces[fill[i]] = boundary[fi];
                        fill[i] += 1;
                    }
                }
            }
        }
        Some(EntryRaster {
            cam: *cam,
            tile,
            tiles_x,
            tiles_y,
            start,
            overflow,
            faces,
        })
    }

    /// The candidate faces for `ray`, if it is one of this camera's rays through a pixel
    /// centre (within [`CENTRE_TOLERANCE`]), falls in the image and its tile's list was kept
    /// (else `None`: use the BVH).
    pub fn candidates(&self, ray: &Ray) -> Option<&[FaceRef]> {
        let (x, y) = match self.cam.projection() {
            Projection::Perspective { .. } => {
                if ray.origin != self.cam.eye() {
                    return None;
                }
                pixel_of(&self.cam, ray.origin + ray.dir)?
            }
            Projection::Orthographic { .. } => {
                if ray.dir != self.cam.forward() {
                    return None;
                }
                pixel_of(&self.cam, ray.origin)?
            }
        };
        if !(x >= 0.0 && y >= 0.0 && x < self.cam.width() as f64 && y < self.cam.height() as f64) {
            return None;
        }
        // Only rays through a pixel centre (within far less than the binning margin).
        if (x.fract() - 0.5).abs() > CENTRE_TOLERANCE || (y.fract() - 0.5).abs() > CENTRE_TOLERANCE
        {
            return None;
        }
        let (tx, ty) = ((x as u32) / self.tile, (y as u32) / self.tile);
        if tx >= self.tiles_x || ty >= self.tiles_y {
            return None;
        }
        let i = ty as usize * self.tiles_x as usize + tx as usize;
        if self.overflow[i] {
            return None;
        }
        Some(&self.faces[self.start[i]..self.start[i + 1]])
    }

    /// Number of stored (face, tile) entries.
    pub fn entries(&self) -> usize {
        self.faces.len()
    }

    /// Tile side in pixels.
    pub fn tile_side(&self) -> u32 {
        self.tile
    }

    /// Tiles whose rays use the BVH because their list was longer than [`MAX_TILE_FACES`].
    pub fn overflow_tiles(&self) -> usize {
        self.overflow.iter().filter(|&&o| o).count()
    }
}

/// The tiles whose pixel centres the footprint (widened by a margin) may contain.
fn tile_range(cam: &Camera, tile: u32, tiles_x: u32, tiles_y: u32, p: &Footprint) -> TileRange {
    let px = match p {
        Footprint::Nothing => return TileRange::NONE,
        Footprint::Everything => {
            return TileRange {
                x0: 0,
                x1: tiles_x - 1,
                y0: 0,
                y1: tiles_y - 1,
            }
        }
        Footprint::Box(b) => b,
    };
    // Pixels whose centre (c + ½) lies in the box widened by MARGIN pixels: the projection
    // is computed in f64, so its error is far below the margin.
    const MARGIN: f64 = 0.01;
    let (x0, x1) = (px[0] - MARGIN - 0.5, px[1] + MARGIN - 0.5);
    let (y0, y1) = (px[2] - MARGIN - 0.5, px[3] + MARGIN - 0.5);
    let (w, h) = (cam.width() as f64, cam.height() as f64);
    if !(x1 >= 0.0 && y1 >= 0.0 && x0 <= w - 1.0 && y0 <= h - 1.0)
        || x1.floor() < x0.ceil()
        || y1.floor() < y0.ceil()
    {
        return TileRange::NONE; // covers no pixel centre
    }
    let clampi = |v: f64, n: u32| (v.max(0.0).min((n - 1) as f64)) as u32;
    TileRange {
        x0: clampi(x0.ceil(), cam.width()) / tile,
        x1: clampi(x1.floor(), cam.width()) / tile,
        y0: clampi(y0.ceil(), cam.height()) / tile,
        y1: clampi(y1.floor(), cam.height()) / tile,
    }
}

/// Camera coordinates `(x, y, z)`: right, up, forward from the eye.
fn to_camera(cam: &Camera, p: DVec3) -> DVec3 {
    let q = p - cam.eye();
    DVec3::new(q.dot(cam.right()), q.dot(cam.up()), q.dot(cam.forward()))
}

/// Clip a convex polygon (camera coordinates) to `a·p ≥ 0` for each plane normal `a`
/// (planes through the eye). At most 3 + 4 vertices result.
fn clip(poly: &mut Vec<DVec3>, planes: &[DVec3]) {
    let mut out = Vec::with_capacity(8);
    for a in planes {
        out.clear();
        let n = poly.len();
        for i in 0..n {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            let (dp, dq) = (a.dot(p), a.dot(q));
            if dp >= 0.0 {
                out.push(p);
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                let s = dp / (dp - dq);
                out.push(p + (q - p) * s);
            }
        }
        std::mem::swap(poly, &mut out);
        if poly.is_empty() {
            return;
        }
    }
}

/// Where triangle `tri` (world coordinates) projects for `cam` (see the module docs).
/// `scale` is the mesh's size plus its coordinate magnitude (world units).
fn footprint(cam: &Camera, tri: [DVec3; 3], scale: f64) -> Footprint {
    let (w, h) = (cam.width() as f64, cam.height() as f64);
    let aspect = w / h;
    // Normalised device coordinates of the widened image: |x| ≤ ex, |y| ≤ ey.
    let ex = 1.0 + 2.0 * FRUSTUM_MARGIN_PX / w;
    let ey = 1.0 + 2.0 * FRUSTUM_MARGIN_PX / h;
    let to_px = |x: f64, y: f64| ((x + 1.0) * 0.5 * w, (1.0 - y) * 0.5 * h);
    let mut poly: Vec<DVec3> = tri.iter().map(|&p| to_camera(cam, p)).collect();
    match cam.projection() {
        Projection::Perspective { fov_y_deg } => {
            let th = (fov_y_deg.to_radians() * 0.5).tan();
            let (kx, ky) = (th * aspect * ex, th * ey);
            // x ≤ kx z, x ≥ −kx z, y ≤ ky z, y ≥ −ky z (together they imply z ≥ 0).
            let planes = [
                DVec3::new(-1.0, 0.0, kx),
                DVec3::new(1.0, 0.0, kx),
                DVec3::new(0.0, -1.0, ky),
                DVec3::new(0.0, 1.0, ky),
            ];
            clip(&mut poly, &planes);
            if poly.is_empty() {
                return Footprint::Nothing;
            }
            let mut b = [
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ];
            for v in &poly {
                if v.z.is_nan() || v.z <= 1e-12 * scale {
                    return Footprint::Everything; // passes (almost) through the eye
                }
                let (x, y) = to_px(v.x / (v.z * th * aspect), v.y / (v.z * th));
                b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
            }
            if b.iter().all(|v| v.is_finite()) {
                Footprint::Box(b)
            } else {
                Footprint::Everything
            }
        }
        Projection::Orthographic { height } => {
            // Rays start on the image plane (t ≥ 0): a face wholly behind it is never hit.
            if poly.iter().all(|v| v.z < -1e-12 * scale) {
                return Footprint::Nothing;
            }
            let hh = 0.5 * height;
            let mut b = [
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ];
            for v in &poly {
                let (x, y) = to_px(v.x / (hh * aspect), v.y / hh);
                b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
            }
            if b.iter().all(|v| v.is_finite()) {
                Footprint::Box(b)
            } else {
                Footprint::Everything
            }
        }
    }
}

/// Continuous pixel coordinates `(column, row)` of a world point (pixel centres at
/// `c + 0.5`, `r + 0.5`), or `None` for a point at or behind the perspective eye plane.
fn pixel_of(cam: &Camera, p: DVec3) -> Option<(f64, f64)> {
    let q = p - cam.eye();
    let aspect = cam.width() as f64 / cam.height() as f64;
    let (x, y) = match cam.projection() {
        Projection::Perspective { fov_y_deg } => {
            let z = q.dot(cam.forward());
            if z <= 1e-12 * q.length().max(1e-300) {
                return None;
            }
            let th = (fov_y_deg.to_radians() * 0.5).tan();
            (
                q.dot(cam.right()) / z / (th * aspect),
                q.dot(cam.up()) / z / th,
            )
        }
        Projection::Orthographic { height } => {
            let h = 0.5 * height;
            (q.dot(cam.right()) / (h * aspect), q.dot(cam.up()) / h)
        }
    };
    // x = 2(c + ½)/W − 1, y = 1 − 2(r + ½)/H.
    Some((
        (x + 1.0) * 0.5 * cam.width() as f64,
        (1.0 - y) * 0.5 * cam.height() as f64,
    ))
}
