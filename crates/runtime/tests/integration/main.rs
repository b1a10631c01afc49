//! The runtime's integration tests, one binary (each test binary is linked on its own, with
//! LTO, so one binary instead of twenty keeps the suite's build short). Each module is one
//! subject; `common`, `shapes` and `alloc_counter` are shared helpers.

mod alloc_counter;
mod common;
mod shapes;

mod backends;
mod effect;
mod encoder_faults;
mod force_limit;
mod fuzz;
mod hand_inputs;
mod hostile_commands;
mod live;
mod live_moving;
mod mesh_bvh;
mod moving;
mod physics;
mod render;
mod safety;
mod scene_files;
mod scenes;
mod schema;
mod servo_loop;
mod session;
mod startup;
mod teleop;
mod thermal;
mod velocity;
mod virtual_fixtures;
mod zwidth;
