//! Clinical gait report: spatiotemporal, kinematic and kinetic parameters per gait cycle and per
//! trial (METHODS §6.2–6.3), symmetry indices, changes against a reference condition, Gait
//! Profile Score / Movement Analysis Profile (Baker 2009), and one self-contained HTML report
//! with SVG figures, plus the same numbers as CSV and tables.
//!
//! Pure functions on plain data (`gaitlab_mocap` types and `gaitlab_table::Table`); no caching,
//! no pipeline. Entry points: [`parameters`] per trial, [`changes`] across trials,
//! [`render_html`], [`parameters_csv`], [`parameters_table`], [`curves_table`].
//!
//! Computation ([`params`], [`events`], [`geom`], [`si`], the changes and the per-condition
//! pooling) does not depend on the output side: [`output`] (CSV, tables), [`html`] (the report;
//! its static text in the repository's `reports/` folder, compiled in) and [`plots`] (SVG).

mod comparison;
pub mod config;
pub mod events;
pub mod geom;
pub mod html;
mod nanser;
pub mod output;
pub mod params;
pub mod plots;
mod pool;
pub mod si;

pub use config::*;
pub use events::{crutch_events_from_markers, events_from_forces, forces_from_columns, forces_from_plates};
pub use html::{render_html, ContactComparison, ContactFoot, ReportMeta};
pub use output::{changes, changes_csv, curves_table, parameters_csv, parameters_table, ParamChange};
pub use params::*;

#[derive(Clone, Debug, PartialEq)]
pub enum ReportError {
    /// A setting is invalid.
    Config(String),
    /// The data cannot give the requested result.
    Data(String),
}

impl std::fmt::Display for ReportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReportError::Config(m) => write!(f, "report configuration: {m}"),
            ReportError::Data(m) => write!(f, "report data: {m}"),
        }
    }
}

impl std::error::Error for ReportError {}
