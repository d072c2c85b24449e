//! OpenSim `.osim` reading and writing: [`read`] and [`write`] of body's model description,
//! and [`scaled`], a scaled model written by editing the generic model's XML.

pub mod contact;
pub mod read;
pub mod scaled;
pub mod write;

pub use read::{parse_osim, read_osim};
pub use scaled::{axis_factor, physical_frames, scaled_osim_xml};
pub use write::{to_osim_string, write_osim};
