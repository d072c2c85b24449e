//! # gaitlab-opensim — OpenSim file formats
//!
//! Every reader and writer of an OpenSim file lives here, on the types of the crates below
//! (body's `ModelDef`/`Model`, mocap's `MarkerData`, table's `Table`); the science crates hold
//! no parser.
//!
//! * [`osim`] — `.osim` model import/export (OpenSim/Simbody joint semantics);
//!   [`load_model`] resolves a model spec (`.osim` path or builtin, optional variant).
//! * [`trc`] — marker trajectories (`.trc`); [`storage`] — storage files (`.mot`, `.sto`);
//!   [`grf`] — plate wrenches as a ground-reaction storage. Their errors are mocap's
//!   [`IoError`].
//! * [`setup`] — setup XML of the Scale/IK/ID tools, their task, measurement, scale and marker
//!   sets, `ExternalLoads`, as plain data (the runners are gaitlab-fit's); [`xml`] — the XML
//!   helpers and [`xml::XmlError`], the error of these readers.

pub mod grf;
pub mod load;
pub mod osim;
pub mod setup;
pub mod storage;
pub mod trc;
pub mod xml;

pub use gaitlab_mocap::text::IoError;
pub use load::load_model;
