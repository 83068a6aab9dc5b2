//! Blinn–Phong shading from the field gradient, for shaded DVR and isosurfaces.
//!
//! With unit normal `n` (the normalised gradient, turned to face the viewer), view vector
//! `V = −d`, and for each light the unit vector `L` towards it and `H = normalise(L + V)`:
//! `rgb' = rgb · (k_a + k_d Σ I·max(n·L, 0)) + k_s Σ I·max(n·H, 0)^shininess`
//! (white specular). A zero gradient has no normal: only the ambient term remains.

use glam::DVec3;

/// A light source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// A light at the eye, shining along each ray (`L = V = −d`).
    Headlight {
        /// Intensity (1 = full).
        intensity: f64,
    },
    /// A directional light shining along `direction` (unit, world space).
    Directional {
        /// The direction the light travels.
        direction: DVec3,
        /// Intensity.
        intensity: f64,
    },
}

/// Blinn–Phong parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Shading {
    /// Ambient coefficient k_a.
    pub ambient: f64,
    /// Diffuse coefficient k_d.
    pub diffuse: f64,
    /// Specular coefficient k_s.
    pub specular: f64,
    /// Specular exponent.
    pub shininess: f64,
    /// Lights (default: one headlight).
    pub lights: Vec<Light>,
    /// Interpolate vertex gradients (smooth) instead of the per-tet gradient.
    pub smooth: bool,
    /// Scale extinction by `|∇s| / max |∇s|` (off by default).
    pub gradient_modulation: bool,
}

impl Default for Shading {
    fn default() -> Self {
        Shading {
            ambient: 0.3,
            diffuse: 0.7,
            specular: 0.2,
            shininess: 32.0,
            lights: vec![Light::Headlight { intensity: 1.0 }],
            smooth: false,
            gradient_modulation: false,
        }
    }
}

impl Shading {
    /// `(colour factor, added specular)` for gradient `g` seen along ray direction `d`.
    pub fn factors(&self, g: DVec3, d: DVec3) -> (f64, f64) {
        let len = g.length();
        if len.is_nan() || len <= 0.0 || !len.is_finite() {
            return (self.ambient, 0.0);
        }
        let v = -d;
        let mut n = g / len;
        if n.dot(v) < 0.0 {
            n = -n;
        }
        let mut diff = 0.0;
        let mut spec = 0.0;
        for l in &self.lights {
            let (lv, i) = match *l {
                Light::Headlight { intensity } => (v, intensity),
                Light::Directional {
                    direction,
                    intensity,
                } => (-direction, intensity),
            };
            diff += i * n.dot(lv).max(0.0);
            let h = (lv + v).normalize_or_zero();
            let nh = n.dot(h).max(0.0);
            if nh > 0.0 {
                spec += i * nh.powf(self.shininess);
            }
        }
        (self.ambient + self.diffuse * diff, self.specular * spec)
    }
}
