"""The physics engines of the plant loop (dcmwalk_harness.engine: the contract and the factory)."""
