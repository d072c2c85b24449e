//! Code fingerprints of the stages (generated at build time by `pipeline/build.rs`): per
//! adapter module, the hashes of the adapter modules, workspace crates and external crate
//! versions that compute its stages' results. Part of every cache key.

use std::collections::BTreeMap;

include!(concat!(env!("OUT_DIR"), "/code_fingerprints.rs"));

/// The fingerprint of the adapter module `module_path` (`...::adapters::<name>`).
pub fn of(module_path: &str) -> BTreeMap<String, String> {
    let name = module_path.rsplit("::").next().unwrap_or(module_path);
    let (_, comps) = ADAPTERS
        .iter()
        .find(|(m, _)| *m == name)
        .unwrap_or_else(|| panic!("no code fingerprint for adapter module '{name}' (pipeline/build.rs)"));
    comps.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_stage_has_a_fingerprint_of_its_crates() {
        let track = super::of("gaitlab_pipeline::adapters::track");
        for c in [
            "adapters/track.rs",
            "adapters/mod.rs",
            "gaitlab-gait",
            "gaitlab-ocp",
            "gaitlab-body",
            "external crates",
        ] {
            assert!(track.contains_key(c), "{c} missing from {track:?}");
        }
        let sync = super::of("gaitlab_pipeline::adapters::sync");
        assert!(sync.contains_key("gaitlab-mocap"), "{sync:?}");
        // sync's results cannot depend on the optimal-control code
        assert!(
            !sync.contains_key("gaitlab-ocp") && !sync.contains_key("adapters/track.rs"),
            "{sync:?}"
        );
    }

    #[test]
    fn the_opensim_formats_crate_is_in_the_fingerprints() {
        // ingest reads TRC/MOT, scale writes `.osim` and the scale set, ik/id/track read setups
        // and storages: all through gaitlab-opensim
        for m in ["ingest", "scale", "ik", "id", "track"] {
            let fp = super::of(&format!("gaitlab_pipeline::adapters::{m}"));
            assert!(fp.contains_key("gaitlab-opensim"), "{m}: {fp:?}");
        }
    }
}
