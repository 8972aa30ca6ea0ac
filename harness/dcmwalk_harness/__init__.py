"""Python side of dcmwalk: plant, IPC mirror, oracles, plots."""
