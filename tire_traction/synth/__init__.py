"""Synthesisers of the bundled bags (seeded, deterministic): :mod:`.plowing` rebuilds
``bags/plowing_u650`` from the paper's table 2."""
