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

/// The most lights a [`Shading`] may have.
pub const MAX_LIGHTS: usize = 16;

/// Each light's terms at one point, before the coefficients: what [`Shading::factors`]
/// sums, kept per light so that a light's share can be scaled by its shadow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightTerms {
    /// `I·max(n·L, 0)` per light, in the order of [`Shading::lights`] (0 past `count`, and
    /// for every light where the gradient is zero).
    pub diffuse: [f64; MAX_LIGHTS],
    /// `I·max(n·H, 0)^shininess` per light (0 where `n·H ≤ 0`).
    pub specular: [f64; MAX_LIGHTS],
    /// How many lights (at most [`MAX_LIGHTS`]; lights past it are ignored).
    pub count: usize,
}

impl Shading {
    /// Each light's diffuse and specular term for gradient `g` seen along ray direction
    /// `d` (see the module documentation); a zero or non-finite gradient has none.
    pub fn terms(&self, g: DVec3, d: DVec3) -> LightTerms {
        let count = self.lights.len().min(MAX_LIGHTS);
        let mut out = LightTerms {
            diffuse: [0.0; MAX_LIGHTS],
            specular: [0.0; MAX_LIGHTS],
            count,
        };
        self.for_each_light(g, d, |k, diffuse, specular| {
            out.diffuse[k] = diffuse;
            out.specular[k] = specular;
        });
        out
    }

    /// `(colour factor, added specular)` for gradient `g` seen along ray direction `d`:
    /// `(k_a + k_d Σ diffuse, k_s Σ specular)` of [`Shading::terms`].
    pub fn factors(&self, g: DVec3, d: DVec3) -> (f64, f64) {
        let (mut diff, mut spec) = (0.0, 0.0);
        self.for_each_light(g, d, |_, diffuse, specular| {
            diff += diffuse;
            spec += specular;
        });
        (self.ambient + self.diffuse * diff, self.specular * spec)
    }

    /// `f(k, I·max(n·L, 0), I·max(n·H, 0)^shininess)` for each of the first [`MAX_LIGHTS`]
    /// lights, in order; nothing for a zero or non-finite gradient.
    #[inline]
    fn for_each_light(&self, g: DVec3, d: DVec3, mut f: impl FnMut(usize, f64, f64)) {
        let len = g.length();
        if len.is_nan() || len <= 0.0 || !len.is_finite() {
            return;
        }
        let v = -d;
        let mut n = g / len;
        if n.dot(v) < 0.0 {
            n = -n;
        }
        for (k, l) in self.lights.iter().take(MAX_LIGHTS).enumerate() {
            let (lv, i) = match *l {
                Light::Headlight { intensity } => (v, intensity),
                Light::Directional {
                    direction,
                    intensity,
                } => (-direction, intensity),
            };
            let h = (lv + v).normalize_or_zero();
            let nh = n.dot(h).max(0.0);
            let spec = if nh > 0.0 {
                i * nh.powf(self.shininess)
            } else {
                0.0
            };
            f(k, i * n.dot(lv).max(0.0), spec);
        }
    }

    /// `(colour factor, added specular)` from `terms` with light `k`'s diffuse and specular
    /// shares scaled by `shadow(k)` (its transmittance, in [0, 1]; the ambient term is
    /// never scaled).
    #[inline]
    pub fn lit_factors(&self, terms: &LightTerms, shadow: impl Fn(usize) -> f64) -> (f64, f64) {
        let (mut diff, mut spec) = (0.0, 0.0);
        for k in 0..terms.count {
            let s = shadow(k);
            diff += terms.diffuse[k] * s;
            spec += terms.specular[k] * s;
        }
        (self.ambient + self.diffuse * diff, self.specular * spec)
    }
}
