"""Benchmarks of the paper's Sec. 4.5: PartNet-Mobility ADI and Table-1-like tracking tables.

One job per module:

- :mod:`artreg.bench.partnet` reads PartNet-Mobility objects (URDF + meshes) and samples
  per-link model clouds from their meshes.
- :mod:`artreg.bench.generated` writes PartNet-like objects of the paper's four categories
  (URDF + OBJ) at run time, so the benchmark runs without the dataset.
- :mod:`artreg.bench.metrics` holds the ADI metric and the tracking error.
- :mod:`artreg.bench.methods` holds the compared methods behind one interface.
- :mod:`artreg.bench.scene` renders the benchmark's scenes in :mod:`artreg.sim`.
- :mod:`artreg.bench.runner` runs the protocols as independent trials on an executor.
- :mod:`artreg.bench.report` writes ``results.json``, ``report.md`` and the plots.
- :mod:`artreg.bench.cli` is ``artreg bench ...``.

Nothing heavy is imported here: ``artreg --help`` must stay fast.
"""
