//! The project's Python venv for the Rust tests that start Python (the pybullet plant,
//! Pinocchio's golden values, example-robot-data).
//!
//! Such a test is `#[ignore = "venv: …"]`: a bare `cargo test` lists it as ignored with that
//! reason (it needs `harness/requirements.txt` installed), and `harness/check`, which creates the
//! venv first, runs every test file holding a `#[ignore = "venv:` test with `-- --ignored`. Run
//! by hand: `cargo test --test NAME -- --ignored` with the venv in place (a file of the
//! integration binary: `cargo test --test integration NAME:: -- --ignored`). Without the venv the
//! test fails and says why; it never passes as skipped.
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The venv's Python: `$DCMWALK_PYTHON` if set, else `$DCMWALK_VENV/bin/python`, else
/// `<repo>/.venv/bin/python`. Panics (the calling test fails) with the reason when it is not
/// there.
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("DCMWALK_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = std::env::var_os("DCMWALK_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join(".venv"));
    let py = venv.join("bin").join("python");
    assert!(
        py.is_file(),
        "this test needs the project's Python venv and there is none at {} (set DCMWALK_VENV or \
         DCMWALK_PYTHON, or run harness/check once: it creates .venv from \
         harness/requirements.txt)",
        venv.display()
    );
    py
}
