//! Arrow schemas of the three Parquet tables, file names and the key-value metadata
//! (docs/outputs.md, §6). The column lists here are the contract; see the crate docs.

use std::sync::Arc;

use arrow_schema::{DataType, Field, Schema, SchemaRef};

/// Version of the table layout, stored as `pairdrag.schema_version`. "2" added
/// `stress.parquet`'s `shear_rate` and `frames.parquet`'s `radius`; the readers accept
/// version-1 files (see [`LATER_COLUMNS`]).
pub const SCHEMA_VERSION: &str = "2";

pub const STRESS_FILE: &str = "stress.parquet";
pub const BONDS_FILE: &str = "bonds.parquet";
pub const FRAMES_FILE: &str = "frames.parquet";
pub const DONE_FILE: &str = "DONE";

/// Suffix of the temporary name a file carries until it is complete.
pub const TMP_SUFFIX: &str = ".tmp";

/// Rows per row group of `stress.parquet`.
pub const STRESS_ROWS_PER_GROUP: usize = 4096;

/// Column-name prefixes of the stress parts, in file order (the total has no prefix).
pub const STRESS_PART_PREFIXES: [&str; 4] = ["coat_lub_", "outer_lub_", "spring_", "brownian_"];

/// Columns added after the first files were written: a reader accepts files without them
/// (`shear_rate` of stress.parquet is then the run config's rate, `radius` of frames.parquet
/// is 0.5, the monodisperse default).
pub const LATER_COLUMNS: [&str; 2] = ["shear_rate", "radius"];

/// Tensor component suffixes, in file order.
pub const TENSOR_COMPONENTS: [&str; 6] = ["xx", "yy", "zz", "xy", "xz", "yz"];

/// Key of the Arrow field metadata entry that holds a column's unit.
pub const UNIT_KEY: &str = "unit";

/// The units written on the columns (docs/outputs.md, "Parquet metadata"): τ_a = 6πηa³/kT,
/// stress in kT/d³ (also σ/Pe: Pe = γ̇τ_a is a number), a bond's stress × volume in kT; "1"
/// marks dimensionless numbers, counts, indices, flags and labels.
pub mod units {
    pub const LENGTH: &str = "d";
    pub const TIME: &str = "tau_a";
    pub const RATE: &str = "1/tau_a";
    pub const VELOCITY: &str = "d/tau_a";
    pub const FORCE: &str = "kT/d";
    pub const STRESS: &str = "kT/d^3";
    pub const STRESS_VOLUME: &str = "kT";
    pub const DIMENSIONLESS: &str = "1";
}

fn field(name: impl Into<String>, data_type: DataType, unit: &str) -> Field {
    let metadata = std::collections::HashMap::from([(UNIT_KEY.to_string(), unit.to_string())]);
    Field::new(name, data_type, false).with_metadata(metadata)
}

/// `stress.parquet`: one row per sample.
pub fn stress_schema() -> SchemaRef {
    let mut fields = vec![
        field("sample", DataType::UInt64, units::DIMENSIONLESS),
        field("strain", DataType::Float64, units::DIMENSIONLESS),
        field("time", DataType::Float64, units::TIME),
        field("dt", DataType::Float64, units::TIME),
        field("step", DataType::UInt64, units::DIMENSIONLESS),
    ];
    for prefix in std::iter::once("").chain(STRESS_PART_PREFIXES) {
        for c in TENSOR_COMPONENTS {
            fields.push(field(
                format!("{prefix}s{c}"),
                DataType::Float64,
                units::STRESS,
            ));
        }
    }
    fields.extend([
        field("viscosity", DataType::Float64, units::STRESS),
        field("n1_over_pe", DataType::Float64, units::STRESS),
        field("n2_over_pe", DataType::Float64, units::STRESS),
        field("solver_iterations", DataType::Float64, units::DIMENSIONLESS),
        field("rejected_steps", DataType::UInt64, units::DIMENSIONLESS),
        field("shear_rate", DataType::Float64, units::RATE),
    ]);
    Arc::new(Schema::new(fields))
}

/// `bonds.parquet`: one row per bond per sample.
pub fn bonds_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        field("sample", DataType::UInt64, units::DIMENSIONLESS),
        field("strain", DataType::Float64, units::DIMENSIONLESS),
        field("i", DataType::UInt32, units::DIMENSIONLESS),
        field("j", DataType::UInt32, units::DIMENSIONLESS),
        field("gap", DataType::Float64, units::LENGTH),
        field("nx", DataType::Float64, units::DIMENSIONLESS),
        field("ny", DataType::Float64, units::DIMENSIONLESS),
        field("nz", DataType::Float64, units::DIMENSIONLESS),
        field("f_lub", DataType::Float64, units::FORCE),
        field("f_spring", DataType::Float64, units::FORCE),
        field("f_total", DataType::Float64, units::FORCE),
        field("in_contact", DataType::Boolean, units::DIMENSIONLESS),
        field("class", DataType::Utf8, units::DIMENSIONLESS),
        field("sxy", DataType::Float64, units::STRESS_VOLUME),
        field("n1", DataType::Float64, units::STRESS_VOLUME),
    ]))
}

/// `frames.parquet`: one row per particle per frame.
pub fn frames_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        field("sample", DataType::UInt64, units::DIMENSIONLESS),
        field("strain", DataType::Float64, units::DIMENSIONLESS),
        field("lees_edwards_offset", DataType::Float64, units::LENGTH),
        field("particle", DataType::UInt32, units::DIMENSIONLESS),
        field("x", DataType::Float64, units::LENGTH),
        field("y", DataType::Float64, units::LENGTH),
        field("z", DataType::Float64, units::LENGTH),
        field("ux", DataType::Float64, units::VELOCITY),
        field("uy", DataType::Float64, units::VELOCITY),
        field("uz", DataType::Float64, units::VELOCITY),
        field("radius", DataType::Float64, units::LENGTH),
    ]))
}

/// The key-value metadata every Parquet file of a run carries: schema version, units
/// (docs/model.md §1), the Pe convention and the resolved run config as JSON.
pub fn standard_metadata(config_json: &str, pe_convention: &str) -> Vec<(String, String)> {
    [
        ("pairdrag.schema_version", SCHEMA_VERSION),
        ("pairdrag.units.length", "d"),
        ("pairdrag.units.force", "kT/d"),
        ("pairdrag.units.time", "6 pi eta a^3 / kT"),
        ("pairdrag.units.stress", "kT/d^3"),
        ("pairdrag.pe_convention", pe_convention),
        ("pairdrag.run_config", config_json),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stress_schema_has_all_columns_in_order() {
        let s = stress_schema();
        let names: Vec<&str> = s.fields().iter().map(|f| f.name().as_str()).collect();
        assert_eq!(names.len(), 5 + 5 * 6 + 6);
        assert_eq!(
            &names[..6],
            &["sample", "strain", "time", "dt", "step", "sxx"]
        );
        assert!(names.contains(&"coat_lub_sxy"));
        assert!(names.contains(&"brownian_syz"));
        assert_eq!(names[names.len() - 2], "rejected_steps");
        assert_eq!(names.last(), Some(&"shear_rate"));
        assert!(s.fields().iter().all(|f| !f.is_nullable()));
    }

    #[test]
    fn frames_schema_ends_with_the_radius() {
        let s = frames_schema();
        let names: Vec<&str> = s.fields().iter().map(|f| f.name().as_str()).collect();
        assert_eq!(
            names,
            [
                "sample",
                "strain",
                "lees_edwards_offset",
                "particle",
                "x",
                "y",
                "z",
                "ux",
                "uy",
                "uz",
                "radius"
            ]
        );
    }
}
