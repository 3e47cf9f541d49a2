"""Seed ensembles and calibration on Dask.

- :func:`~mcsflow.calibrate.ensemble.run_ensemble`: K realisations of a study (specimen seed
  varied), each a complete, analysed run store, collected in one dataset (``member`` dimension);
- :func:`~mcsflow.calibrate.calibration.calibrate_study`: the micro-parameters searched until
  the ensemble means meet lab targets (:mod:`mcsflow.calibrate.search` holds the method);
- :func:`~mcsflow.calibrate.cluster.dask_client`: the LocalCluster (or an existing scheduler).

This package composes the run layer (:mod:`mcsflow.runner`), so only the CLI and workflows import
it.
"""
