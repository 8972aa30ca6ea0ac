//! Every rigid-body quantity of HOAP-2 against Pinocchio golden values (committed fixtures from
//! harness/tools/gen_golden.py; the comparison and its tolerance: tests/integration/golden/mod.rs).
use crate::golden;
use dcmwalk::model::{Model, HOAP2_NJ, HOAP2_NV};
use serde_json::Value;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn golden_hoap2_against_pinocchio() {
    check::<HOAP2_NJ, HOAP2_NV>("models/hoap2.urdf", "tests/fixtures/golden_hoap2.json", 20);
}

#[test]
fn golden_hoap2_25_against_pinocchio() {
    check::<25, 31>(
        "models/hoap2_25.urdf",
        "tests/fixtures/golden_hoap2_25.json",
        3,
    );
}

fn check<const NJ: usize, const NV: usize>(urdf: &str, fixture: &str, min_cases: usize) {
    let text = std::fs::read_to_string(root().join(fixture)).expect("fixture");
    let g: Value = serde_json::from_str(&text).expect("json");
    let model = Model::<NJ>::from_urdf_file(root().join(urdf)).expect("model");
    golden::check_fixture::<NJ, NV>(
        urdf,
        &model,
        &g,
        &["r_sole", "l_sole", "r_hand_ee", "l_hand_ee"],
        &["r_sole", "l_sole"],
        min_cases,
    );
}
