//! The model's integration tests, one binary (each test binary is linked on its own, with LTO:
//! one instead of five keeps the suite's build short). Each module is one subject; `common`
//! holds the shared helpers (devices, random states).

mod common;

mod device_file;
mod no_alloc;
mod properties;
mod validation;
mod vectors;
