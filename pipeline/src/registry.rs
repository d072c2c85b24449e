//! The one place that knows every stage: registers the adapters in dependency order.

use crate::adapters;
use crate::engine::Engine;
use crate::session::Session;

pub fn engine() -> Engine<Session> {
    let mut e = Engine::new();
    e.register(Box::new(adapters::ingest::Ingest));
    e.register(Box::new(adapters::sync::Sync));
    e.register(Box::new(adapters::markers::Markers));
    e.register(Box::new(adapters::crutch::CrutchCalibration));
    e.register(Box::new(adapters::crutch::CrutchForces));
    // events after crutch_forces: on plates a crutch tip stood on, contacts are the feet's
    e.register(Box::new(adapters::events::Events));
    e.register(Box::new(adapters::scale::Scale));
    e.register(Box::new(adapters::register::Register));
    e.register(Box::new(adapters::ik::Ik));
    e.register(Box::new(adapters::weld::CrutchWeld));
    e.register(Box::new(adapters::weld::IkCrutch));
    e.register(Box::new(adapters::id::Id));
    e.register(Box::new(adapters::track::Track));
    e.register(Box::new(adapters::contact_calibration::ContactCalibration));
    e.register(Box::new(adapters::dc_cycle::DcCycle));
    e.register(Box::new(adapters::parameters::Parameters));
    e.register(Box::new(adapters::report::Report));
    // `GAITLAB_CODE_OVERRIDE=stage=tag[,stage=tag]`: as if that stage's code had changed
    if let Ok(v) = std::env::var("GAITLAB_CODE_OVERRIDE") {
        for (stage, tag) in v.split(',').filter_map(|kv| kv.split_once('=')) {
            e.override_code(stage.trim(), tag.trim());
        }
    }
    e
}
