//! Golden layout: the table built with `offset_of!` equals `ipc/layout.txt` (the file the
//! Python mirror is checked against too), the fields tile each block with no padding, and the
//! type names carry the layout version.
use dcmwalk_ipc::layout::{blocks, layout_table};
use dcmwalk_ipc::*;
use std::path::PathBuf;

fn golden_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("layout.txt")
}

#[test]
fn layout_matches_golden_file() {
    let table = layout_table();
    let path = golden_path();
    if std::env::var_os("DCMWALK_BLESS").is_some() {
        std::fs::write(&path, &table).expect("write ipc/layout.txt");
    }
    let golden = std::fs::read_to_string(&path).expect("read ipc/layout.txt");
    assert_eq!(
        table, golden,
        "block layout differs from ipc/layout.txt: bump LAYOUT_VERSION, update the Python mirror, \
         regenerate with DCMWALK_BLESS=1"
    );
}

#[test]
fn fields_tile_blocks_without_padding() {
    for b in blocks() {
        let mut end = 0;
        for f in &b.fields {
            assert_eq!(
                f.offset, end,
                "{}.{}: gap or overlap before it",
                b.name, f.name
            );
            assert_eq!(
                f.offset % 8.min(f.size),
                0,
                "{}.{} misaligned",
                b.name,
                f.name
            );
            end = f.offset + f.size;
        }
        assert_eq!(end, b.size, "{}: fields do not cover the block", b.name);
        assert_eq!(b.align, 8);
    }
}

#[test]
fn type_names_are_versioned_and_match_constants() {
    let v = format!("::v{LAYOUT_VERSION}");
    let bs = blocks();
    assert_eq!(bs[0].type_name, SENSOR_TYPE_NAME);
    assert_eq!(bs[1].type_name, COMMAND_TYPE_NAME);
    assert_eq!(bs[2].type_name, TELEMETRY_TYPE_NAME);
    assert_eq!(bs[3].type_name, STEP_COMMAND_TYPE_NAME);
    for b in &bs {
        assert!(b.type_name.ends_with(&v), "{} lacks {v}", b.type_name);
    }
    assert_eq!(core::mem::size_of::<JointVector>(), 8 * NJ_MAX);
    use dcmwalk_ipc::layout::LayoutType;
    assert_eq!(JointVector::NAME, format!("f64[{NJ_MAX}]"));
}

#[test]
fn service_names_are_per_instance() {
    let a = ServiceNames::new("a");
    let b = ServiceNames::new("b");
    assert_ne!(a.sensor, b.sensor);
    let all = [&a.sensor, &a.command, &a.sensor_event, &a.command_event];
    for (i, x) in all.iter().enumerate() {
        for y in &all[i + 1..] {
            assert_ne!(x, y);
        }
    }
}

#[test]
fn joint_vectors_carry_the_valid_head_and_zeros_after() {
    let head: [f64; 25] = core::array::from_fn(|j| j as f64 + 0.5);
    let v = JointVector::from_head(&head);
    assert_eq!(v.head::<25>(), head);
    assert!(v.v[25..].iter().all(|&x| x == 0.0));
    assert_eq!(v.head::<NJ_MAX>()[24], 24.5);
    assert_eq!(SensorBlock::default().n_joints, 0);
}
