//! Building meshes: cells other than tets and their splits, the quality report and welding,
//! Morton reordering, fields in input order, validation of bad meshes and scenes.

mod cells;
mod input_fields;
mod quality;
mod reorder;
mod validation;
