//! What every benchmark file shares: the workload (also compiled into `cogstereo bench`) and the
//! floor with its ratio table. Each bench file uses part of it.
#![allow(dead_code)]

pub mod floor_ratio;
pub mod workload;
