"""Robustness campaigns: many full co-simulations of perturbed plants, local or on a Dask cluster.

``campaign`` reads a campaign file (the built-in ones in ``campaigns/``), ``sampling`` turns (master seed, run
index) into one run's scenario, which :mod:`cosim.system.scenario_writer` writes as a run file
(``run_files``, with the command that replays it), ``worker`` runs it through the master, ``engines`` spread the
runs over processes (one :class:`~cosim.sweep.engines.EngineChoice`), ``table`` and ``resume`` keep the results
durable, ``runner`` ties these together and ``report`` summarises; :mod:`cosim.bench.sweep` measures the
throughput. Dask is imported only when a Dask engine is chosen.
"""
