//! The base every other module builds on, depending on nothing else in the crate: errors
//! and message text, the memory budget, rays, cameras, transfer functions and images.
//!
//! - [`error`]: the error type; every failure from input data is one line naming the place;
//! - [`text`]: quoting tokens, paths and numbers in messages;
//! - [`budget`]: the memory budget that sizes from inputs are checked against;
//! - [`ray`]: rays (origin, unit direction, far limit) and the supported coordinate range;
//! - [`camera`]: cameras make rays, nothing else;
//! - [`orbit`]: moving a camera (azimuth, elevation, zoom about its target);
//! - [`transfer`]: transfer functions, scalar → colour and extinction;
//! - [`colormap`]: colour maps (ParaView's presets and colour-map JSON) → transfer-function points;
//! - [`context`]: the boundary surface and plane slices drawn with the volume;
//! - [`image`]: float images and their encodings;
//! - [`palette`]: 256-colour palettes of 8-bit images with a bound on every pixel's error.

pub mod budget;
pub mod camera;
pub mod clip;
pub mod colormap;
pub mod context;
pub mod error;
pub mod image;
pub mod orbit;
pub mod palette;
pub mod ray;
pub mod text;
pub mod transfer;
