//! rcube-service: the R-CUBE device on the network. A live session (`rcube_runtime::live`)
//! exposed on Zenoh under `rcube/<name>/`, with CRTK's names (`measured_cp`, `servo_cf`, ...),
//! ROS 2 message layouts in CDR (`msgs`), one commanding client at a time under a lease
//! (`lease`), every command checked (`checks`) and counted (`stats`), and the device's
//! description and model on queries (`info`). docs/SERVICE.md lists every key.

pub mod checks;
pub mod endpoint;
pub mod identity;
pub mod info;
pub mod keys;
pub mod lease;
pub mod moves;
pub mod msgs;
pub mod publish;
pub mod service;
pub mod stats;
pub mod teleop;

pub use identity::Senders;
pub use service::{
    check_endpoint, check_options, zenoh_message, Service, ServiceError, ServiceOptions, Stopped, DEFAULT_LISTEN,
    DEFAULT_ZENOH_RUNTIME,
};
