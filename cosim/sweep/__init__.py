"""Robustness campaigns: many full co-simulations of perturbed plants, local or on a Dask cluster.

``campaign`` reads a campaign file, ``sampling`` turns (master seed, run index) into one run's scenario,
``scenario_toml`` writes that scenario as a file ``tras-cosim run`` accepts, ``worker`` runs it through the
master, ``engines`` spread the runs over processes, ``table`` and ``resume`` keep the results durable,
``runner`` ties these together, ``report`` summarises and ``bench`` measures the throughput.
Dask is imported only when a Dask engine is chosen.
"""
