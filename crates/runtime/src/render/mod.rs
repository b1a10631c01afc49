//! Haptic rendering (being built): the shapes and their continuous collision (`geometry`)
//! and the god-object proxy (`proxy`). World frame W relative to the workspace centre, SI.

pub mod geometry;
pub mod proxy;
pub mod vec3;

pub use geometry::{Cuboid, Mesh, Plane, Shape, Sphere};
