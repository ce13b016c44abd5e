//! The `[model]` defaults are the calibrated coat parameters: the values
//! `pairdrag calibrate` chose (results/reports/calibration/calibration.json, committed,
//! reproducible with scripts/calibrate.sh) and not a private copy of them.

use pairdrag_core::config::ModelConfig;

#[test]
fn model_defaults_are_the_committed_calibration() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("results/reports/calibration/calibration.json");
    let c: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).expect("calibration.json is committed"))
            .unwrap();
    let chosen = &c["chosen"];
    let model = ModelConfig::default();
    let d = model.law.coated().expect("the default law is coated");
    assert_eq!(chosen["spring_k"].as_f64(), Some(d.spring_k.get()));
    assert_eq!(
        chosen["permeability_floor"].as_f64(),
        Some(d.permeability_floor.get())
    );
    assert_eq!(chosen["spring_p"].as_f64(), Some(d.spring_p.get()));
    // and the calibration was made with the other coat parameters of the defaults
    let m = &c["model"];
    assert_eq!(m["coat_thickness"].as_f64(), Some(d.coat_thickness.get()));
    assert_eq!(m["pore_size"].as_f64(), Some(d.pore_size.get()));
    assert_eq!(m["permeability_m"].as_f64(), Some(d.permeability_m.get()));
    assert_eq!(m["cutoff"].as_f64(), Some(model.cutoff.get()));
}
