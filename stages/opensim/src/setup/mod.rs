//! OpenSim setup XML as plain data: the tool setups (`ScaleTool`, `InverseKinematicsTool`,
//! `InverseDynamicsTool`) through [`ToolSetup`], the sets they hold or name (`IKTaskSet`,
//! `MeasurementSet`, `ScaleSet`, `MarkerSet`), the `ScaleSet` and `MarkerSet` files the scale
//! tool writes, and `ExternalLoads` (the one parser: [`parse_external_loads`]). Paths resolve
//! against the setup file's folder, as OpenSim resolves them. The runners that act on these
//! are in gaitlab-fit (`setup::run_scale_setup`, `run_ik_setup`, `run_id_setup`).

mod loads;
mod scale;
mod tasks;
mod tool;

pub use loads::{external_loads_from_str, parse_external_loads, ExternalForceDef};
pub use scale::{
    format_g6, marker_set_from_str, marker_set_xml, read_marker_set, read_scale_set, read_scale_setup_parts,
    scale_set_from_str, scale_set_xml, ManualScale, Measurement, PlacerParts, ScaleFactors, ScaleSettings,
    ScaleSetupParts, ScalingStep,
};
pub use tasks::{parse_ik_task_set, CoordinateTaskSpec, IkTaskSet, MarkerTaskSpec, ValueType};
pub use tool::ToolSetup;
