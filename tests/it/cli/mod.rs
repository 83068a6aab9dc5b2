//! The real `tetcast` binary, run as a child process (`common::bin`): commands on the
//! committed meshes, camera options and animations, first pictures and series, outputs,
//! hostile input, figures, the error catalogue of scenes and paths, `.exr` channels,
//! 16-bit PNG, the browser viewer's HTTP contract.

mod camera;
mod catalogue;
mod commands;
mod exr_channels;
mod figures;
mod first_picture;
mod hostile;
mod outputs;
mod png16;
mod scene_flags;
mod view;
