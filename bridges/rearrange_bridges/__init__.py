"""Mock-robot bridges for the rearrangement stack.

They speak the Zenoh protocol of ``docs/PROTOCOL.md`` exactly as a real Fetch bridge would,
so the executor cannot tell them from hardware:

* :mod:`.world` -- the simulated table: disks, collision-aware placing, the held object,
  the base pose, perception noise; deterministic per seed.
* :mod:`.faults` -- fault scenarios loaded from JSON files (``tests/scenarios/``).
* :mod:`.mock_fetch` -- the mock Fetch: goal and cancel queryables, feedback and result
  publications, perception, a liveliness token, a ground-truth query for tests.
* :mod:`.replay` -- answers the executor from a recorded event log.
* :mod:`.protocol` -- keys, version and JSON codec, shared with the fixtures.
"""
