#![doc = include_str!("../README.md")]
// Units are written in brackets after a quantity, [kg], [m], [s] (and the header cbindgen writes
// keeps them so): rustdoc would read them as links to items that do not exist.
#![allow(rustdoc::broken_intra_doc_links)]
//!
//! ## For contributors
//!
//! Every function `RolloverMpc::step` runs carries
//! keeps them together (the step's own code on 13 pages, instead of among the other crates'
//! functions), and a call after other work pays fewer page walks. A new
//! function on that path gets the attribute too; `tools/code_lines.py` shows the pages a step
//! touches.

pub mod error;
pub mod schema;
pub mod model;
pub mod params;
pub mod tyre;
pub mod friction;

pub use error::{Result, RollError};
pub use model::{continuous_model, continuous_model_with, prediction_model, ContinuousModel, DiscreteModel, OperatingPoint};
pub use tyre::{AxleTyres, TyreModel};
pub use schema::{Field, FieldValue, Kind, Value};
pub use params::{Actuators, MpcTuning, RiConstraint, RiOutput, SolverKind, VehicleParams, G};
pub mod condense;
pub mod estimator;
pub mod mpc;
pub mod qp;

pub use condense::CondensedQp;
pub use mpc::{condensed_qp, MpcInput, MpcOutput, MpcStatus, RolloverMpc};
pub use estimator::{EstimatorInput, EstimatorTuning, RollEstimator};
